"""The lean-ratio rows of ``bench.py`` (``bench.lean_ratios``) of two git revisions, in pairs of
short processes, A then B (then B then A: the order alternates), as ``ab_gate.py`` pairs its
rows: each process measures the lean scalar kernel and quadlaw's flights interleaved round by
round, so each revision's ratio to the lean kernel comes from one process, and each pair sees
nearly the same machine. Printed per row: each revision's median ratio to the lean kernel
over the pairs, and B/A of that ratio per pair (median, min, max); the lean kernel's own
vehicle-steps/s beside them (the same code on both sides: what the machine did).

    python benchmarks/lean_ab.py REV_A REV_B [--pairs 3] [--rounds 3]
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
import json, sys
sys.path.insert(0, "benchmarks")
import bench, quadlaw
out = bench.lean_ratios({rounds})
out["file"] = quadlaw.__file__
print(json.dumps(out))
"""


def run(rev: Revision, rounds: int) -> dict:
    """``bench.lean_ratios(rounds)`` of the revision's own tree, in a fresh process."""
    out = subprocess.run([rev.python, "-c", CHILD.format(rounds=rounds)], env=rev.env, capture_output=True, text=True,
                         check=False,
                         cwd=rev.tree)
    if out.returncode != 0:
        raise SystemExit(f"{rev.label}: {out.stderr[-2000:]}")
    got = json.loads(out.stdout.strip().splitlines()[-1])
    if not Path(got.pop("file")).resolve().is_relative_to(rev.tree.resolve()):
        raise SystemExit(f"{rev.label} imported quadlaw from elsewhere")
    return got


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("rev_a")
    ap.add_argument("rev_b")
    ap.add_argument("--pairs", type=int, default=3)
    ap.add_argument("--rounds", type=int, default=3, help="interleaved rounds in each process")
    args = ap.parse_args(argv)
    if args.pairs < 1 or args.rounds < 1:
        raise SystemExit("lean_ab.py: error: --pairs and --rounds must be >= 1")
    with tempfile.TemporaryDirectory(prefix="quadlaw-lean-ab-") as tmp:
        a = Revision("a", args.rev_a, Path(tmp), sys.executable)
        b = Revision("b", args.rev_b, Path(tmp), sys.executable)
        a.warm()
        b.warm()
        got: dict[str, list[dict]] = {"a": [], "b": []}
        for k in range(args.pairs):
            order = (a, b) if k % 2 == 0 else (b, a)
            for rev in order:
                got[rev.label].append(run(rev, args.rounds))
            print(f"pair {k + 1}/{args.pairs} done (load {os.getloadavg()[0]:.1f})", flush=True)
        print(f"A = {args.rev_a} {a.commit[:10]}, B = {args.rev_b} {b.commit[:10]}, {args.pairs} pairs x "
              f"{args.rounds} rounds; shared machine, load average now {os.getloadavg()[0]:.1f}")
        for n in got["a"][0]:
            ra, rb = [g[n] for g in got["a"]], [g[n] for g in got["b"]]
            print(f"N = {n}: lean kernel A {statistics.median(r['lean'] for r in ra) / 1e6:.2f} M, "
                  f"B {statistics.median(r['lean'] for r in rb) / 1e6:.2f} M vehicle-steps/s")
            for row in (k for k in ra[0] if k.endswith("/lean")):
                if row not in rb[0]:
                    print(f"  {row:32s} missing in B")
                    continue
                va, vb = [r[row] for r in ra], [r[row] for r in rb]
                ratio = [y / x for x, y in zip(va, vb)]
                print(f"  {row:32s} A {statistics.median(va):6.2f}x  B {statistics.median(vb):6.2f}x  "
                      f"B/A per pair: median {statistics.median(ratio):.3f} (min {min(ratio):.3f}, max {max(ratio):.3f})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
