"""Warm start of two revisions: a fresh process importing quadlaw and flying 0.01 s of fl-pd
(the compile cache warm), alternating A and B (the order turning each pair), medians of the
wall time and of the child's CPU time, and the per-pair ratios; then the same after ``compileall`` of
both trees, to tell source compilation (no ``.pyc`` files, e.g. under
``PYTHONDONTWRITEBYTECODE=1`` or from a ``git archive`` export) from the rest.

    python benchmarks/warm_start.py REV_A REV_B [--runs 7]
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
FLIGHT = "import quadlaw; quadlaw.simulate(quadlaw.preset('paper'), 'fl-pd', 'hover', duration=0.01, save_every=0)"


def export(rev: str, root: Path) -> Path:
    tree = root / rev.replace("/", "_")
    tree.mkdir()
    archive = subprocess.run(["git", "-C", str(REPO), "archive", rev], capture_output=True, check=True).stdout
    subprocess.run(["tar", "-x", "-C", str(tree)], input=archive, check=True)
    return tree / "src"


def flight(src: Path, cache: Path) -> tuple[float, float]:
    """(wall s, CPU s) of one fresh process's import and flight; its CPU time is the child's
    user + system time (``resource.RUSAGE_CHILDREN``): a wait for a core is not charged."""
    env = dict(os.environ, PYTHONPATH=str(src), QUADLAW_CACHE_DIR=str(cache))
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", FLIGHT], env=env, check=True, capture_output=True)
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (r1.ru_utime + r1.ru_stime) - (r0.ru_utime + r0.ru_stime)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("rev_a")
    ap.add_argument("rev_b")
    ap.add_argument("--runs", type=int, default=7)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="quadlaw-warm-") as tmp:
        root = Path(tmp)
        trees = {"A": export(args.rev_a, root), "B": export(args.rev_b, root)}
        caches = {k: root / f"cache-{k}" for k in trees}
        for k, src in trees.items():
            flight(src, caches[k])  # fill the compile cache
        for phase in ("no bytecode", "bytecode (compileall)"):
            if phase != "no bytecode":
                for src in trees.values():
                    subprocess.run([sys.executable, "-m", "compileall", "-q", str(src)], check=True)
            times: dict[str, list[tuple[float, float]]] = {k: [] for k in trees}
            loads = []
            for r in range(args.runs):
                for k in (("A", "B") if r % 2 == 0 else ("B", "A")):
                    loads.append(os.getloadavg()[0])
                    times[k].append(flight(trees[k], caches[k]))
            for col, name in ((0, "wall"), (1, "CPU")):
                a, b = (statistics.median(t[col] for t in times[k]) for k in ("A", "B"))
                pairs = sorted(tb[col] / ta[col] for ta, tb in zip(times["A"], times["B"]))
                print(f"{phase:22s} {name:4s} A {a:.3f} s  B {b:.3f} s  B/A {b / a:.3f}  (medians of {args.runs}; "
                      f"per pair {statistics.median(pairs):.3f} [{pairs[0]:.3f}, {pairs[-1]:.3f}])")
            print(f"{'':22s} load {min(loads):.1f}-{max(loads):.1f}")


if __name__ == "__main__":
    main()
