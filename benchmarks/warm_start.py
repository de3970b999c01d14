"""Warm start of two revisions: a fresh process importing quadlaw and flying 0.01 s of fl-pd
(the compile cache warm), alternating A and B, medians; then the same after ``compileall`` of
both trees, to tell source compilation (no ``.pyc`` files, e.g. under
``PYTHONDONTWRITEBYTECODE=1`` or from a ``git archive`` export) from the rest.

    python benchmarks/warm_start.py REV_A REV_B [--runs 7]
"""

from __future__ import annotations

import argparse
import os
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


def flight(src: Path, cache: Path) -> float:
    env = dict(os.environ, PYTHONPATH=str(src), QUADLAW_CACHE_DIR=str(cache))
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", FLIGHT], env=env, check=True, capture_output=True)
    return time.perf_counter() - t0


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
        for k in trees:
            flight(trees[k], caches[k])  # fill the compile cache
        for phase in ("no bytecode", "bytecode (compileall)"):
            if phase != "no bytecode":
                for src in trees.values():
                    subprocess.run([sys.executable, "-m", "compileall", "-q", str(src)], check=True)
            times: dict[str, list[float]] = {k: [] for k in trees}
            for _ in range(args.runs):
                for k in trees:
                    times[k].append(flight(trees[k], caches[k]))
            a, b = (statistics.median(times[k]) for k in ("A", "B"))
            print(f"{phase:22s} A {a:.3f} s  B {b:.3f} s  B/A {b / a:.3f}  (medians of {args.runs})")


if __name__ == "__main__":
    main()
