"""When each process of a first batch's split compile compiles what, and when the flight's
process waits: a fresh process on an empty compile cache flies a first batch with the worker
forced (``QUADLAW_COMPILE_WORKERS=2``), and both it and its compile worker record each
top-level compile (numba's ``numba:compile`` event, outermost only) with its wall-clock start
and end and its CPU seconds.

    python benchmarks/split_timeline.py [FLIGHT] [--runs N]

FLIGHT as ``compile_phases.py`` (``fl-pd``, ``se3``, ``so3``; default ``fl-pd``). Per run: the
timeline of both processes in seconds since the flight's process started, the worker's start
("started": when its recorder runs, after the interpreter's start and numba's import; then its
first compile), and the flight's process's waits (the gaps in its compiles between its first
and its last). On a shared machine the wall times move with the
load: read the order and the waits, and print the load average beside them.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from compile_phases import FLIGHTS

# recorder of the outermost compiles, written to $QUADLAW_TIMELINE_OUT.<pid> at exit
RECORDER = r"""
import atexit as _ax, json as _js, os as _os, time as _tm
from numba.core import event as _ev
_rec = {"pid": _os.getpid(), "t_import": _tm.time(), "compiles": []}
class _L(_ev.Listener):
    depth = 0
    def on_start(self, ev):
        if self.depth == 0:
            d = ev.data["dispatcher"]
            self.cur = [d.py_func.__qualname__, _tm.time(), _tm.process_time()]
        self.depth += 1
    def on_end(self, ev):
        self.depth -= 1
        if self.depth == 0:
            name, t0, c0 = self.cur
            _rec["compiles"].append([name, t0, _tm.time(), _tm.process_time() - c0])
_ev.register("numba:compile", _L())
def _dump():
    _rec["t_end"] = _tm.time()
    _rec["cpu"] = _tm.process_time()
    with open(_os.environ["QUADLAW_TIMELINE_OUT"] + "." + str(_os.getpid()), "w") as _f:
        _js.dump(_rec, _f)
_ax.register(_dump)
"""

CHILD = r"""
import time as _tm0
T_START = _tm0.time()
RECORDER
import quadlaw._compile as _qc
_qc.WORKER = RECORDER_ESCAPED + _qc.WORKER
import quadlaw
from quadlaw.references import Circle
FLIGHT
_rec["t_start"] = T_START
"""


def run_once(flight: str) -> tuple[dict, list[dict]]:
    with tempfile.TemporaryDirectory(prefix="quadlaw-timeline-") as tmp:
        out = os.path.join(tmp, "tl")
        env = dict(os.environ, QUADLAW_CACHE_DIR=os.path.join(tmp, "cache"), QUADLAW_COMPILE_WORKERS="2",
                   QUADLAW_QUIET="1", QUADLAW_TIMELINE_OUT=out)
        code = (CHILD.replace("RECORDER_ESCAPED", repr(RECORDER))
                .replace("RECORDER", RECORDER).replace("FLIGHT", FLIGHTS[flight]))
        res = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=False)
        if res.returncode != 0:
            sys.stderr.write(res.stderr[-3000:])
            raise SystemExit(f"{flight}: failed")
        recs = []
        for name in os.listdir(tmp):
            if name.startswith("tl."):
                with open(os.path.join(tmp, name)) as f:
                    recs.append(json.load(f))
    main = next(r for r in recs if "t_start" in r)
    return main, [r for r in recs if r is not main]


def show(main: dict, workers: list[dict]) -> None:
    t0 = main["t_start"]
    print(f"  flight's process: CPU {main['cpu']:.2f} s, ends at {main['t_end'] - t0:.2f} s; load average "
          f"{' '.join(f'{v:.1f}' for v in os.getloadavg())}")
    for w in workers:
        first = w["compiles"][0][1] if w["compiles"] else w["t_end"]
        print(f"  worker: started {w['t_import'] - t0:.2f} s, first compile {first - t0:.2f} s, CPU {w['cpu']:.2f} s, "
              f"ends at {w['t_end'] - t0:.2f} s")
    rows = [("main", *c) for c in main["compiles"]] + [("worker", *c) for w in workers for c in w["compiles"]]
    for who, name, a, b, cpu in sorted(rows, key=lambda r: r[2]):
        print(f"    {who:6s} {a - t0:6.2f} -> {b - t0:6.2f} s  ({cpu:5.2f} s CPU)  {name}")
    comp = main["compiles"]
    waits = [(comp[k][2] - t0, comp[k + 1][1] - comp[k][2]) for k in range(len(comp) - 1)
             if comp[k + 1][1] - comp[k][2] > 0.05]
    for at, gap in waits:
        print(f"  the flight's process waits {gap:.2f} s from {at:.2f} s")
    print(f"  after its last compile: {main['t_end'] - comp[-1][2]:.2f} s" if comp else "  (no compile here)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("flight", nargs="?", default="fl-pd", choices=[f for f in FLIGHTS if f != "lone"])
    ap.add_argument("--runs", type=int, default=1)
    args = ap.parse_args()
    for r in range(args.runs):
        print(f"{args.flight} run {r + 1}/{args.runs}")
        show(*run_once(args.flight))


if __name__ == "__main__":
    main()
