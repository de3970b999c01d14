"""Where a first flight's compile goes, per compiled function and per phase: numba's untyped
passes, its IR inlining of ``inline="always"`` functions, typing, lowering to LLVM IR, LLVM's
function passes, LLVM's module passes (-O3 with the loop vectorizer, on the function and
every callee linked into it) and the machine code (MCJIT), in CPU seconds, each flight in a
fresh process on an empty compile cache, every compile in that one process
(``QUADLAW_COMPILE_WORKERS=1``).

    python benchmarks/compile_phases.py [FLIGHT ...] [--top N] [--passes]

FLIGHT: ``fl-pd`` (a first batch of 16 vehicles, crazyflie, 1 m circle, 10 ms: one block,
above every CPU's routing threshold), ``se3`` (the same with se3), ``so3`` (fl-pd on the SO(3) plant), ``lone`` (one fl-pd vehicle: the scalar
kernel); default all four. Per flight: the process's CPU time and the compile's wall time,
the phases' sums, then the N functions of the largest own time with their phases
(own: the function's compile minus the compiles of its callees it started), and how many
libraries were optimized and code-generated (each compiled function is one: its callees'
IR is linked into it and optimized again). ``--passes``: numba's passes by total time.

The phases are exclusive (a phase started inside another is charged to itself only): numba's
compile events (``numba.core.event``: ``numba:compile`` per function, ``numba:run_pass`` per
pass) and timers around ``CPUCodeLibrary._optimize_functions``,
``CPUCodeLibrary._optimize_final_module`` and ``JITCodeLibrary._finalize_specific``. The
machine may be shared: the phases' shares are what to compare, or two trees alternating.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile

FLIGHTS = {
    "fl-pd": "quadlaw.simulate(quadlaw.preset('crazyflie'), 'fl-pd', Circle(radius=1.0), duration=0.01, n_vehicles=16)",
    "se3": "quadlaw.simulate(quadlaw.preset('crazyflie'), 'se3', Circle(radius=1.0), duration=0.01, n_vehicles=16)",
    "so3": ("quadlaw.simulate(quadlaw.preset('crazyflie'), 'fl-pd', Circle(radius=1.0), duration=0.01, n_vehicles=16, "
            "plant='so3')"),
    "lone": "quadlaw.simulate(quadlaw.preset('crazyflie'), 'fl-pd', Circle(radius=1.0), duration=0.01, n_vehicles=1)",
}

CHILD = r"""
import json, os, sys, time
c0 = os.times()
t_start = time.perf_counter()
from numba.core import event, codegen

TYPING = ("nopython_type_inference", "partial_type_inference", "inline_overloads", "nopython_rewrites",
          "annotate_types", "strip_phis", "ir_legalization", "nopython_backend", "nopython_supported_feature_validation")
INLINING = ("inline_inlinables", "inline_closure_likes")

own = {}      # (function, phase) -> s
count = {}    # phase -> calls
passes = {}   # numba pass -> s (inclusive)
stack = []    # [function, phase, start, child seconds]
funcs = ["(outside)"]

def push(phase):
    stack.append([funcs[-1], phase, time.process_time(), 0.0])

def pop():
    fn, phase, t0, child = stack.pop()[:4]
    dt = time.process_time() - t0
    own[(fn, phase)] = own.get((fn, phase), 0.0) + dt - child
    count[phase] = count.get(phase, 0) + 1
    if stack:
        stack[-1][3] += dt
    return dt

class Compiles(event.Listener):
    def on_start(self, ev):
        d = ev.data["dispatcher"]
        funcs.append(f"{d.py_func.__module__.replace('quadlaw.', '')}.{d.py_func.__qualname__}")
        push("numba (other)")

    def on_end(self, ev):
        pop()
        funcs.pop()

class Passes(event.Listener):
    def on_start(self, ev):
        name = ev.data["name"].split(" [")[0]
        phase = ("typing" if name in TYPING else "IR inlining" if name in INLINING else
                 "lowering" if name == "native_lowering" else "untyped passes")
        push(phase)
        stack[-1].append(name)

    def on_end(self, ev):
        name = stack[-1][4]
        passes[name] = passes.get(name, 0.0) + pop()

def timed(cls, meth, phase):
    orig = getattr(cls, meth)
    def wrapper(self, *a, **k):
        push(phase)
        try:
            return orig(self, *a, **k)
        finally:
            pop()
    setattr(cls, meth, wrapper)

timed(codegen.CPUCodeLibrary, "_optimize_functions", "llvm function passes")
timed(codegen.CPUCodeLibrary, "_optimize_final_module", "llvm module passes")
timed(codegen.JITCodeLibrary, "_finalize_specific", "machine code")
event.register("numba:compile", Compiles())
event.register("numba:run_pass", Passes())
push("import and Python")
import quadlaw
from quadlaw.references import Circle
t0 = time.perf_counter()
FLIGHT
wall = time.perf_counter() - t0
pop()
c1 = os.times()
cpu = c1.user + c1.system - c0.user - c0.system
json.dump({"cpu": cpu, "wall": wall, "own": [[f, p, s] for (f, p), s in own.items()], "count": count,
           "passes": passes, "total": time.perf_counter() - t_start}, sys.stdout)
"""

PHASES = ("untyped passes", "IR inlining", "typing", "lowering", "llvm function passes", "llvm module passes",
          "machine code", "numba (other)",
          "import and Python")


def profile(flight: str) -> dict:
    with tempfile.TemporaryDirectory(prefix="quadlaw-phases-") as cache:
        env = dict(os.environ, QUADLAW_CACHE_DIR=cache, QUADLAW_COMPILE_WORKERS="1", QUADLAW_QUIET="1")
        out = subprocess.run([sys.executable, "-c", CHILD.replace("FLIGHT", FLIGHTS[flight])], env=env,
                             capture_output=True, text=True)
    if out.returncode != 0:
        sys.stderr.write(out.stderr[-3000:])
        raise SystemExit(f"{flight}: failed")
    return json.loads(out.stdout)


def report(flight: str, r: dict, top: int, show_passes: bool) -> None:
    phase_sum: dict[str, float] = {}
    per_fn: dict[str, dict[str, float]] = {}
    for fn, phase, s in r["own"]:
        phase_sum[phase] = phase_sum.get(phase, 0.0) + s
        per_fn.setdefault(fn, {})[phase] = per_fn.get(fn, {}).get(phase, 0.0) + s
    print(f"\n{flight}: process CPU {r['cpu']:.2f} s, the flight's wall time {r['wall']:.2f} s, load average "
          f"{' '.join(f'{v:.1f}' for v in os.getloadavg())}")
    total = sum(phase_sum.values())
    for p in PHASES:
        s = phase_sum.get(p, 0.0)
        print(f"  {p:22s} {s:6.2f} s  {100 * s / total:5.1f} %   ({r['count'].get(p, 0)} calls)")
    compiled = {fn for fn in per_fn if fn != "(outside)"}
    print(f"  {len(compiled)} functions compiled, {r['count'].get('llvm module passes', 0)} libraries optimized, "
          f"{r['count'].get('machine code', 0)} given machine code")
    short = {"untyped passes": "untyp", "IR inlining": "inlin", "typing": "type", "lowering": "lower", "llvm function passes": "fpass", "llvm module passes": "O3",
             "machine code": "code", "numba (other)": "other"}
    rows = sorted(((sum(v for k, v in d.items() if k != "import and Python"), fn, d) for fn, d in per_fn.items()
                   if fn != "(outside)"), reverse=True)
    print(f"  {'own s':>6s}  " + " ".join(f"{v:>5s}" for v in short.values()) + "  function")
    for s, fn, d in rows[:top]:
        print(f"  {s:6.2f}  " + " ".join(f"{d.get(k, 0.0):5.2f}" for k in short) + f"  {fn}")
    if show_passes:
        for name, s in sorted(r["passes"].items(), key=lambda kv: -kv[1])[:15]:
            print(f"    pass {name:32s} {s:6.2f} s (inclusive)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("flights", nargs="*", help=f"any of {', '.join(FLIGHTS)} (default: all)")
    ap.add_argument("--top", type=int, default=15)
    ap.add_argument("--passes", action="store_true")
    args = ap.parse_args()
    unknown = [f for f in args.flights if f not in FLIGHTS]
    if unknown:
        ap.error(f"unknown flight {unknown[0]!r}: choose from {', '.join(FLIGHTS)}")
    for flight in args.flights or list(FLIGHTS):
        report(flight, profile(flight), args.top, args.passes)


if __name__ == "__main__":
    main()
