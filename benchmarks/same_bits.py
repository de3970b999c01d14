"""Whether two git revisions fly the vector kernel's batches to the same bits: each revision's
tree, in a process of its own, flies the same batches (fl-pd, fl-smc, se3 and pid on both
plants, with and without the paper's disturbances, 37 vehicles on the crazyflie circle: a
block whose angles start small and pass 0.785 rad in flight, blocks with one lane's yaw or
roll beyond 0.785 rad, lanes that tip over and stop mid-block) and saves every
result array; then the arrays are compared byte for byte (nan where nan).

    python benchmarks/same_bits.py REV_A REV_B

Prints the number of arrays compared and every one that differs; exits 1 if any does.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from ab import Revision

CHILD = r"""
import dataclasses, sys
import numpy as np
import quadlaw
from quadlaw.disturbances import SinusoidDelta, StateSineDelta
from quadlaw.references import Circle

n = 37
x0 = np.zeros((n, 12))
x0[:, 0] = 1.0
x0[:, 2] = np.linspace(0.0, 0.3, n)
rng = np.random.default_rng(26)
x0[:, 3:6] = rng.uniform(-0.2, 0.2, (n, 3))
x0[8:16, 5] += np.linspace(-0.3, 0.3, 8)       # block 1: small angles throughout
x0[12, 8] = 50.0 - 1e-7                         # in it, a climb whose attitude passes 0.785 rad later
x0[19, 5] = 1.2                                 # block 2: one lane's yaw beyond the reduction
x0[27, 3] = 0.9                                 # block 3: one lane's roll beyond it
x0[[0, 36], 3], x0[[0, 36], 9] = np.radians(84.0), 20.0  # blocks 0 and 4: one tips over, stops mid-block
out = {}
circle = Circle(radius=1.0, frequency=0.2)
for plant in ("euler", "so3"):
    for name in ("fl-pd", "fl-smc", "se3", "pid"):
        for label, dist in (("none", None), ("sinx", StateSineDelta()),
                            ("both", [StateSineDelta(), SinusoidDelta(channel="x", t_on=0.5)])):
            r = quadlaw.simulate(quadlaw.preset("crazyflie"), name, circle, dist, duration=2.0,
                                 initial_state=x0, plant=plant)
            key = f"{plant}/{name}/{label}/"
            for f in dataclasses.fields(r):
                v = getattr(r, f.name)
                if isinstance(v, np.ndarray) and v.dtype != object:
                    out[key + f.name] = v
            for k, v in r.metrics.items():
                out[key + "metric_" + k] = np.asarray(v)
np.savez(sys.argv[1], **out)
print(quadlaw.__file__)
"""


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("rev_a")
    ap.add_argument("rev_b")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="quadlaw-same-bits-") as tmp:
        got = []
        for label, rev in (("a", args.rev_a), ("b", args.rev_b)):
            r = Revision(label, rev, Path(tmp), sys.executable)
            path = Path(tmp) / f"{label}.npz"
            out = subprocess.run([r.python, "-c", CHILD, str(path)], env=r.env, capture_output=True, text=True,
                                 cwd=r.tree, check=False)
            if out.returncode != 0:
                raise SystemExit(f"{rev}: {out.stderr[-2000:]}")
            if not Path(out.stdout.strip().splitlines()[-1]).resolve().is_relative_to(r.tree.resolve()):
                raise SystemExit(f"{rev} imported quadlaw from elsewhere")
            got.append(dict(np.load(path)))
        a, b = got
        differ = sorted(k for k in a.keys() | b.keys()
                        if k not in a or k not in b or a[k].shape != b[k].shape or a[k].dtype != b[k].dtype
                        or a[k].tobytes() != b[k].tobytes())
        print(f"{args.rev_a} against {args.rev_b}: {len(a)} arrays, {len(differ)} differ byte for byte")
        for k in differ:
            print("  ", k)
    return 1 if differ else 0


if __name__ == "__main__":
    raise SystemExit(main())
