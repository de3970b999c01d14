"""The single flight of ``ab_gate.py`` (fl-pd, 10 s, full log) across several source trees,
alternated process by process: for experiments that are not commits (a tree with one file
changed by hand), two or more at once.

    python benchmarks/ab_trees.py TREE_A TREE_B [TREE_C ...] [--rounds 6] [--flights 7] [--controller fl-pd]

A tree is a directory with ``src/quadlaw`` (a copy of this repository's ``src``, edited);
each tree gets its own compile cache (``<tree>/.cache-ab``, warmed first). Each round runs one
process per tree, in an order that rotates from round to round; a process times the flight
``--flights`` times (after a warm-up flight) and reports the median wall time and the median
CPU time of its thread (``time.thread_time``: a process waiting for a core is not charged for
the wait), and its fastest flight's CPU time. Printed: each tree's median over the rounds and
its ratio to TREE_A, the median of the per-round ratios, and the fastest round against
TREE_A's fastest (on a loaded machine the fastest flight is the least disturbed). The machine
may be shared: read the ratios.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

from ab import source_trees  # benchmarks/ is on sys.path when this runs as a script

CHILD = r"""
import json, statistics, sys, time
import quadlaw
from quadlaw.references import Step
p, ref = quadlaw.preset("paper"), Step(end=(1.0, 0.0, 0.0))
c = quadlaw.make_controller(sys.argv[2])
quadlaw.simulate(p, c, ref, duration=0.1)
k = int(sys.argv[1])
def times(clock):
    ts = []
    for _ in range(k):
        t0 = clock(); quadlaw.simulate(p, c, ref, duration=10.0); ts.append(1e3 * (clock() - t0))
    return ts
wall, cpu = times(time.perf_counter), times(time.thread_time)
print(json.dumps({"wall_ms": statistics.median(wall), "cpu_ms": statistics.median(cpu), "min_cpu_ms": min(cpu),
                  "file": quadlaw.__file__}))
"""


def run(tree: Path, flights: int, controller: str) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree / "src"), QUADLAW_CACHE_DIR=str(tree / ".cache-ab"),
               QUADLAW_QUIET="1")
    env.pop("NUMBA_DISABLE_JIT", None)
    out = subprocess.run([sys.executable, "-c", CHILD, str(flights), controller], env=env, capture_output=True,
                         text=True, cwd=tree, check=False)
    if out.returncode != 0:
        raise SystemExit(f"{tree}: {out.stderr[-2000:]}")
    got = json.loads(out.stdout.strip().splitlines()[-1])
    if not Path(got["file"]).resolve().is_relative_to(tree.resolve()):
        raise SystemExit(f"{tree} imported quadlaw from {got['file']}")
    return got


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("trees", nargs="+", type=Path)
    ap.add_argument("--rounds", type=int, default=6)
    ap.add_argument("--flights", type=int, default=7)
    ap.add_argument("--controller", default="fl-pd", help="a built-in controller's name")
    args = ap.parse_args(argv)
    trees = source_trees(args.trees)
    for t in trees:
        run(t, 1, args.controller)  # warm its compile cache
    got: dict[Path, list[dict]] = {t: [] for t in trees}
    for r in range(args.rounds):
        order = trees[r % len(trees):] + trees[:r % len(trees)]
        for t in order:
            got[t].append(run(t, args.flights, args.controller))
        print(f"round {r + 1}/{args.rounds}: " + ", ".join(
            f"{t.name} {got[t][-1]['cpu_ms']:.2f} (fastest {got[t][-1]['min_cpu_ms']:.2f})" for t in trees)
            + f" ms CPU (load {os.getloadavg()[0]:.1f})",
            flush=True)
    a = trees[0]
    for key in ("wall_ms", "cpu_ms", "min_cpu_ms"):
        print(f"{key} (a process's median; min_cpu_ms: its fastest flight)")
        for t in trees:
            vals = [g[key] for g in got[t]]
            ratios = [g[key] / ga[key] for g, ga in zip(got[t], got[a])]
            print(f"  {t.name:24s} {statistics.median(vals):7.3f} ms   per round / {a.name}: median "
                  f"{statistics.median(ratios):.3f} (min {min(ratios):.3f}, max {max(ratios):.3f}); "
                  f"fastest round {min(vals):7.3f} ms, {min(vals) / min(g[key] for g in got[a]):.3f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
