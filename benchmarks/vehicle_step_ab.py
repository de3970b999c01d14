"""ns of CPU per vehicle-step of whole vector-kernel flights (fl-pd and se3, crazyflie, 1 m
circle at 0.2 Hz, N = 10 000 for 1 s at 1 kHz, no log, one thread) of two git revisions, in
pairs of fresh processes, the order alternating from pair to pair: the kernel's whole
vehicle-step, with no lean kernel in between (whose own drift moves ``lean_ab.py``'s ratios).

    python benchmarks/vehicle_step_ab.py REV_A REV_B [--pairs 4] [--flights 3] [--plant euler|so3] [--reference circle|yaw-step]

Printed per controller: each revision's median over the pairs (each process: the median of
its flights' CPU time, ``time.process_time``: the pool's thread flies, not the caller's) and
B/A per pair, with the load average.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from ab import Revision

CHILD = r"""
import json, statistics, sys, time
import quadlaw
from quadlaw.references import Circle, Step
p, n, k = quadlaw.preset("crazyflie"), 10_000, int(sys.argv[1])
ref = (Circle(radius=1.0, frequency=0.2) if sys.argv[3] == "circle"
       else Step(end=(1.0, 0.0, 0.5), yaw=1.0, yaw_end=1.2))  # yaw-step: every stage's sincos reduced
kw = {} if sys.argv[2] == "euler" else {"plant": sys.argv[2]}
out = {}
for name in ("fl-pd", "se3"):
    quadlaw.simulate(p, name, ref, duration=0.01, n_vehicles=n, save_every=0, **kw)
    ts = []
    for _ in range(k):
        t0 = time.process_time()
        quadlaw.simulate(p, name, ref, duration=1.0, n_vehicles=n, save_every=0, **kw)
        ts.append((time.process_time() - t0) / (n * 1000) * 1e9)
    out[name] = statistics.median(ts)
print(json.dumps({"ns": out, "file": quadlaw.__file__}))
"""


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("rev_a")
    ap.add_argument("rev_b")
    ap.add_argument("--pairs", type=int, default=4)
    ap.add_argument("--flights", type=int, default=3)
    ap.add_argument("--plant", choices=("euler", "so3"), default="euler", help="the plant both revisions fly")
    ap.add_argument("--reference", choices=("circle", "yaw-step"), default="circle",
                    help="the 1 m circle, or a step with yaw 1.0 -> 1.2 rad (beyond sincos's reduction-free range)")
    args = ap.parse_args(argv)
    if args.pairs < 1 or args.flights < 1:
        raise SystemExit("vehicle_step_ab.py: error: --pairs and --flights must be >= 1")
    with tempfile.TemporaryDirectory(prefix="quadlaw-step-ab-") as tmp:
        revs = [Revision(label, rev, Path(tmp), sys.executable) for label, rev in (("a", args.rev_a), ("b", args.rev_b))]
        got: dict[str, list[dict[str, float]]] = {"a": [], "b": []}
        loads = []
        for k in range(args.pairs + 1):  # the first pair fills the compile caches and is not counted
            for rev in (revs if k % 2 == 0 else revs[::-1]):
                env = dict(rev.env, NUMBA_NUM_THREADS="1")
                out = subprocess.run([rev.python, "-c", CHILD, str(args.flights), args.plant, args.reference], env=env, capture_output=True,
                                     text=True, cwd=rev.tree, check=False)
                if out.returncode != 0:
                    raise SystemExit(f"{rev.label}: {out.stderr[-2000:]}")
                res = json.loads(out.stdout.strip().splitlines()[-1])
                if not Path(res["file"]).resolve().is_relative_to(rev.tree.resolve()):
                    raise SystemExit(f"{rev.label} imported quadlaw from {res['file']}")
                if k > 0:
                    got[rev.label].append(res["ns"])
            loads.append(os.getloadavg()[0])
            print(f"pair {k}/{args.pairs} done (load {loads[-1]:.1f})", flush=True)
        print(f"A = {args.rev_a} {revs[0].commit[:10]}, B = {args.rev_b} {revs[1].commit[:10]}; N = 10 000, 1 s, "
              f"{args.plant} plant, {args.reference}, 1 thread, CPU time, {args.pairs} pairs x {args.flights} flights; load average "
              f"{min(loads):.1f}-{max(loads):.1f} (shared machine)")
        for name in got["a"][0]:
            va, vb = [g[name] for g in got["a"]], [g[name] for g in got["b"]]
            ratio = [y / x for x, y in zip(va, vb)]
            print(f"  {name:6s} A {statistics.median(va):6.2f}  B {statistics.median(vb):6.2f} ns a vehicle-step;  "
                  f"B/A per pair: median {statistics.median(ratio):.3f} (min {min(ratio):.3f}, max {max(ratio):.3f})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
