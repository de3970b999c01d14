"""The single 10 s flight of two or more source trees alternated flight by flight inside one
process: each tree's ``src/quadlaw`` is imported as a package of its own name.

    python benchmarks/ab_inprocess.py TREE_A TREE_B [TREE_C ...] [--procs 4] [--rounds 15] [--flights 5]
        [--controller fl-pd] [--save-every 1]

``ab_trees.py`` alternates processes; on a machine shared with other work the speed drifts
between two processes a second apart, and the ratio of two process medians carries that drift.
Here one process flies every tree: round after round, each tree flies ``--flights`` flights
(the order rotating from round to round) and the round's ratio is the median of B's CPU times
over the median of A's, so the two sides of a ratio are a few milliseconds apart. A process can
fly in a slow mode throughout (docs/simulator.md, "Trig"); ``--procs`` fresh processes, each
importing the trees in another order, and the median over every process's rounds.

How a tree becomes a package: ``src/quadlaw`` is copied to ``<tmp>/ab_<i>/qlab<i>`` (quadlaw
imports itself by relative imports only), each with its own compile cache
(``<tree>/.cache-inprocess``, warmed first by one process per tree). Flights are CPU time of the
calling thread (``time.thread_time_ns``) of ``simulate(...)``, as ``ab_trees.py`` times them.
The machine may be shared: print the load beside the numbers (this script does).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from ab import source_trees  # benchmarks/ is on sys.path when this runs as a script

CHILD = r"""
import importlib, json, os, statistics, sys, time
names, order = sys.argv[1].split(","), [int(k) for k in sys.argv[2].split(",")]
rounds, flights, controller, save_every = int(sys.argv[3]), int(sys.argv[4]), sys.argv[5], int(sys.argv[6])
caches = sys.argv[7].split(",")
mods = {}
for k in order:  # import order rotates between processes (memory placement)
    os.environ["QUADLAW_CACHE_DIR"] = caches[k]
    mods[k] = importlib.import_module(names[k])
    importlib.import_module(names[k] + ".references")
cases = {}
for k, q in mods.items():
    p, ref = q.preset("paper"), q.references.Step(end=(1.0, 0.0, 0.0))
    c = q.make_controller(controller)
    cases[k] = (q, p, c, ref)
    for _ in range(3):
        q.simulate(p, c, ref, duration=10.0, save_every=save_every)
def fly(k):
    q, p, c, ref = cases[k]
    t0 = time.thread_time_ns()
    q.simulate(p, c, ref, duration=10.0, save_every=save_every)
    return time.thread_time_ns() - t0
out = {k: [] for k in mods}
for r in range(rounds):
    ks = order[r % len(order):] + order[:r % len(order)]
    for k in ks:
        out[k].append(statistics.median(fly(k) for _ in range(flights)) / 1e6)
print(json.dumps({"ms": {str(k): v for k, v in out.items()}, "load": os.getloadavg()[0],
                  "files": {str(k): m.__file__ for k, m in mods.items()}}))
"""


def stage(trees: list[Path], tmp: Path) -> tuple[list[str], list[str], str]:
    """Copy each tree's package under a name of its own; returns (names, caches, PYTHONPATH)."""
    names, caches, paths = [], [], []
    for i, tree in enumerate(trees):
        name = f"qlab{i}"
        root = tmp / f"ab_{i}"
        shutil.copytree(tree / "src" / "quadlaw", root / name, ignore=shutil.ignore_patterns("__pycache__"))
        names.append(name)
        caches.append(str(tree / ".cache-inprocess"))
        paths.append(str(root))
    return names, caches, os.pathsep.join(paths)


def run(names, caches, pythonpath, order, rounds, flights, controller, save_every) -> dict:
    env = dict(os.environ, PYTHONPATH=pythonpath, QUADLAW_QUIET="1", QUADLAW_COMPILE_WORKERS="1")
    env.pop("NUMBA_DISABLE_JIT", None)
    out = subprocess.run([sys.executable, "-c", CHILD, ",".join(names), ",".join(map(str, order)), str(rounds),
                          str(flights), controller, str(save_every), ",".join(caches)],
                         env=env, capture_output=True, text=True, check=False)
    if out.returncode != 0:
        raise SystemExit(out.stderr[-3000:])
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("trees", nargs="+", type=Path)
    ap.add_argument("--procs", type=int, default=4)
    ap.add_argument("--rounds", type=int, default=15)
    ap.add_argument("--flights", type=int, default=5)
    ap.add_argument("--controller", default="fl-pd")
    ap.add_argument("--save-every", type=int, default=1, help="the log's period in steps (0: no log)")
    args = ap.parse_args(argv)
    trees = source_trees(args.trees)
    if min(args.procs, args.rounds, args.flights) < 1:
        raise SystemExit("--procs, --rounds and --flights must be >= 1")
    with tempfile.TemporaryDirectory(prefix="quadlaw-ab-inprocess-") as tmp:
        names, caches, pythonpath = stage(trees, Path(tmp))
        for k in range(len(trees)):  # warm each tree's cache alone (one compile per process)
            run(names, caches, pythonpath, [k], 1, 1, args.controller, args.save_every)
        n = len(trees)
        ratios: dict[int, list[float]] = {k: [] for k in range(1, n)}
        times: dict[int, list[float]] = {k: [] for k in range(n)}
        for pr in range(args.procs):
            order = [(pr + k) % n for k in range(n)]
            got = run(names, caches, pythonpath, order, args.rounds, args.flights, args.controller, args.save_every)
            ms = {int(k): v for k, v in got["ms"].items()}
            for k in range(n):
                times[k] += ms[k]
            line = []
            for k in range(1, n):
                rr = [b / a for a, b in zip(ms[0], ms[k])]
                ratios[k] += rr
                line.append(f"{trees[k].name}/{trees[0].name} median {statistics.median(rr):.3f}")
            print(f"process {pr + 1}/{args.procs} (import order {order}): "
                  + ", ".join(f"{trees[k].name} {statistics.median(ms[k]):.3f} ms" for k in range(n))
                  + "; " + ", ".join(line) + f" (load {got['load']:.1f})", flush=True)
        print(f"{args.controller}, 10 s, save_every={args.save_every}; {args.procs} processes x {args.rounds} rounds "
              f"x {args.flights} flights; CPU ms of simulate(); load now {os.getloadavg()[0]:.1f} (shared machine)")
        for k in range(n):
            v = sorted(times[k])
            q1, q3 = v[len(v) // 4], v[(3 * len(v)) // 4]
            row = f"  {trees[k].name:20s} median {statistics.median(v):7.3f} ms (quartiles {q1:.3f}-{q3:.3f}, min {v[0]:.3f})"
            if k:
                r = sorted(ratios[k])
                row += (f"; per round / {trees[0].name}: median {statistics.median(r):.3f} "
                        f"(quartiles {r[len(r) // 4]:.3f}-{r[(3 * len(r)) // 4]:.3f})")
            print(row)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
