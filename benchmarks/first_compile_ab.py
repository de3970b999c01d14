"""A/B of the first compile: two revisions, each in fresh processes with an empty compile cache,
alternating A, B, A, B; medians of the CPU time (user + system of the process and its
children) and of the wall time.

    python benchmarks/first_compile_ab.py REV_A REV_B [--runs N] [--workers W] [--code CODE]

CODE (default: the first plain flight, as ``first_run.py``) runs as ``python -c CODE`` with
each revision's export on ``PYTHONPATH``. ``--workers`` sets ``QUADLAW_COMPILE_WORKERS``
(1: CPU time and wall time are the same compile, one process; default: the revision's own
rule). E.g. the fl step alone::

    --code "import quadlaw; from quadlaw.control.families import FAMILIES; FAMILIES.by_name('fl').step_function().prepare()"

On a shared machine CPU time also drifts (identical runs differed by up to a fifth here):
compare medians of several alternating runs, not single runs.

Each run also reports the CPU time of the process itself ("main"), of it when it starts its
first compile worker ("start": its import and the flight's set-up), and of its compile workers
("workers"): on a loaded machine the wall time of a compile split over two processes is
noise, and on an idle one it is about ``path = max(main, start + workers)``, the split's
critical path in CPU seconds.
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
FLIGHT = (
    "import quadlaw; "
    "quadlaw.simulate(quadlaw.preset('paper'), 'fl-pd', 'hover', duration=0.01, save_every=0)"
)


def export(rev: str, root: Path) -> Path:
    tree = root / rev.replace("/", "_")
    tree.mkdir()
    archive = subprocess.run(["git", "-C", str(REPO), "archive", rev], capture_output=True, check=True).stdout
    subprocess.run(["tar", "-x", "-C", str(tree)], input=archive, check=True)
    return tree


# around CODE: the process's own CPU time when it starts its first compile worker (after CODE:
# its own if it started none), and after CODE its own and its reaped children's, on stderr
START = ("import resource as _r\nimport quadlaw._compile as _qc\n_s0 = [None]\n_w0 = _qc.Worker.__init__\n"
         "def _w(self, *a, **k):\n"
         "    if _s0[0] is None:\n"
         "        _s0[0] = _r.getrusage(_r.RUSAGE_SELF)\n"
         "    _w0(self, *a, **k)\n"
         "_qc.Worker.__init__ = _w\n")
REPORT = ("\nimport sys as _s\n"
          "_m, _c = _r.getrusage(_r.RUSAGE_SELF), _r.getrusage(_r.RUSAGE_CHILDREN)\n"
          "_s0 = _s0[0] or _m\n"
          "_s.stderr.write(f'\\nfirst-compile-cpu {_m.ru_utime + _m.ru_stime} {_c.ru_utime + _c.ru_stime} '\n"
          "                f'{_s0.ru_utime + _s0.ru_stime}\\n')\n")


def run_once(tree: Path, code: str, workers: str | None) -> tuple[float, float, float, float, float]:
    """(CPU s, wall s, the main process's CPU s, its compile workers' CPU s, its CPU s when it
    started the first worker) of one fresh process on an empty compile cache."""
    cache = tempfile.mkdtemp(prefix="quadlaw-first-compile-")
    env = dict(os.environ, PYTHONPATH=f"{tree / 'src'}", QUADLAW_CACHE_DIR=cache)
    env.pop("QUADLAW_COMPILE_WORKERS", None)
    if workers is not None:
        env["QUADLAW_COMPILE_WORKERS"] = workers
    try:
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        out = subprocess.run([sys.executable, "-c", START + code + REPORT], env=env, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
    finally:
        shutil.rmtree(cache, ignore_errors=True)
    if out.returncode != 0:
        sys.stderr.write(out.stderr[-2000:])
        raise SystemExit(f"failed in {tree}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    main, workers, start = (float(v) for v in out.stderr.rsplit("first-compile-cpu ", 1)[1].split()[:3])
    return cpu, wall, main, workers, start


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("rev_a")
    ap.add_argument("rev_b")
    ap.add_argument("--runs", type=int, default=4)
    ap.add_argument("--workers", default=None, help="QUADLAW_COMPILE_WORKERS for both (default: unset)")
    ap.add_argument("--code", default=FLIGHT, help="what each process runs (default: the first plain flight)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="quadlaw-first-compile-ab-") as tmp:
        trees = {"A": export(args.rev_a, Path(tmp)), "B": export(args.rev_b, Path(tmp))}
        cpu: dict[str, list[float]] = {k: [] for k in trees}
        wall: dict[str, list[float]] = {k: [] for k in trees}
        path: dict[str, list[float]] = {k: [] for k in trees}
        for r in range(args.runs):
            for k, tree in trees.items():
                c, w, m, x, s0 = run_once(tree, args.code, args.workers)
                cpu[k].append(c)
                wall[k].append(w)
                path[k].append(max(m, s0 + x))
                print(f"run {r + 1}/{args.runs} {k}: CPU {c:.2f} s, wall {w:.2f} s (main {m:.2f} s, start {s0:.2f} s, "
                      f"workers {x:.2f} s), load average {os.getloadavg()[0]:.1f}", flush=True)
        for name, d in (("CPU", cpu), ("wall", wall), ("path", path)):
            a, b = statistics.median(d["A"]), statistics.median(d["B"])
            print(f"{name:4s} median  A {a:6.2f} s  B {b:6.2f} s  B/A {b / a:.3f}  (medians of {args.runs})")


if __name__ == "__main__":
    main()
