"""Where a single 10 s flight's time goes, phase by phase: the flight of ``ab_gate.py`` and
``bench.py``'s single-flight row (fl-pd, the paper preset, the 1 m step, full log).

    python benchmarks/single_flight.py [--flights 200] [--controller fl-pd] [--warmup short|full] [--parts] [--profile]

Each flight is ``quadlaw.simulate``'s own sequence run by hand, every phase timed in CPU time
of the calling thread (``time.thread_time_ns``: on a shared machine a process waiting for a
core is not charged for the wait) and its minor page faults counted
(``resource.getrusage(RUSAGE_SELF).ru_minflt`` before and after):

* ``flight``: ``Flight(...)``, the validation (``sim/plan.py``);
* ``simulation``: ``Simulation(flight)``, packing and ``reset()`` (the log's arrays made);
* ``kernel``: ``Simulation.run()``, the compiled loop (``sim/_kernel.py``) and its Python entry;
* ``result``: ``Simulation.result()``, ``sim/assemble.py`` and ``SimResult``;
* ``simulate``: the whole ``quadlaw.simulate(...)`` call, timed on its own flights.

Printed per phase: the minimum and the median over ``--flights`` flights, and the median of
minor page faults a flight. What ran before in the process decides whether the flight's large
arrays come from pages already mapped (glibc raises its mapping threshold when a large array
is freed): ``--warmup short`` (the default) flies one 0.1 s flight first, as ``bench.py`` and
``ab_trees.py`` do, ``--warmup full`` three 10 s flights. ``--profile`` adds cProfile's top
entries of the Python phases (the kernel's compiled time shows as one call); ``--parts`` times
each Python part alone, called again and again (hot caches, no faults). The machine may
be shared: print ``os.getloadavg()`` beside the numbers, and compare revisions with
``ab_gate.py`` or ``ab_trees.py`` (alternating processes), not across runs of this script.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import sys
import time

import quadlaw
from quadlaw.references import Step
from quadlaw.sim.flight import Flight
from quadlaw.sim.stepping import Simulation

PHASES = ("flight", "simulation", "kernel", "result")


def faults() -> int:
    return resource.getrusage(resource.RUSAGE_SELF).ru_minflt


def one_flight(params, controller, reference, duration: float) -> tuple[dict[str, int], dict[str, int], object]:
    """One flight by phases: (CPU ns per phase, minor faults per phase, the result)."""
    clock = time.thread_time_ns
    ns, flt = {}, {}
    f0, t0 = faults(), clock()
    flight = Flight(params, controller, reference, duration=duration)
    t1, f1 = clock(), faults()
    sim = Simulation(flight)
    t2, f2 = clock(), faults()
    sim.run()
    t3, f3 = clock(), faults()
    result = sim.result()
    t4, f4 = clock(), faults()
    for name, a, b, fa, fb in zip(PHASES, (t0, t1, t2, t3), (t1, t2, t3, t4), (f0, f1, f2, f3), (f1, f2, f3, f4)):
        ns[name], flt[name] = b - a, fb - fa
    return ns, flt, result


def measure(controller_name: str, flights: int, warmup: str = "short", duration: float = 10.0) -> dict:
    params, reference = quadlaw.preset("paper"), Step(end=(1.0, 0.0, 0.0))
    controller = quadlaw.make_controller(controller_name)
    for _ in range(1 if warmup == "short" else 3):  # compile or load (and, full, warm the allocator)
        quadlaw.simulate(params, controller, reference, duration=0.1 if warmup == "short" else duration)
    ns = {p: [] for p in PHASES}
    flt = {p: [] for p in PHASES}
    total, total_flt = [], []
    for _ in range(flights):
        a, b, result = one_flight(params, controller, reference, duration)
        del result  # as a caller that drops each result before the next flight
        for p in PHASES:
            ns[p].append(a[p])
            flt[p].append(b[p])
        f0, t0 = faults(), time.thread_time_ns()
        result = quadlaw.simulate(params, controller, reference, duration=duration)
        total.append(time.thread_time_ns() - t0)
        total_flt.append(faults() - f0)
        del result
    out = {p: {"min_ms": min(ns[p]) / 1e6, "median_ms": statistics.median(ns[p]) / 1e6,
               "median_faults": statistics.median(flt[p])} for p in PHASES}
    out["sum of phases"] = {"min_ms": min(map(sum, zip(*ns.values()))) / 1e6,
                            "median_ms": statistics.median(map(sum, zip(*ns.values()))) / 1e6,
                            "median_faults": statistics.median(map(sum, zip(*flt.values())))}
    out["simulate"] = {"min_ms": min(total) / 1e6, "median_ms": statistics.median(total) / 1e6,
                       "median_faults": statistics.median(total_flt)}
    return out


def parts(controller_name: str, calls: int = 100) -> dict[str, float]:
    """Each Python part of the flight called alone, again and again (hot caches, no faults):
    the minimum CPU time of ``calls`` calls, ms."""
    import numpy as np

    from quadlaw.sim import _kernel as K
    from quadlaw.sim import plan as P

    params, reference = quadlaw.preset("paper"), Step(end=(1.0, 0.0, 0.0))
    controller = quadlaw.make_controller(controller_name)
    for _ in range(3):
        quadlaw.simulate(params, controller, reference, duration=10.0)
    flight = Flight(params, controller, reference, duration=10.0)
    plan = flight.plan
    times = np.append(np.arange(plan.n_samples) * plan.control_period, plan.n_steps * plan.dt)
    table = P.reference_table(plan)[1]
    sim = Simulation(flight)
    sim.run()
    idle = Simulation(flight)
    args = idle._kernel_args(0, 0, K.SOURCE_CONTROLLER)  # no steps: the Python entry alone

    def best(fn) -> float:
        out = []
        for _ in range(calls):
            t0 = time.thread_time_ns()
            fn()
            out.append(time.thread_time_ns() - t0)
        return min(out) / 1e6

    return {
        "Flight(...)": best(lambda: Flight(params, controller, reference, duration=10.0)),
        "reference evaluate": best(lambda: reference.evaluate(times)),
        "reference table check": best(lambda: P.check_reference_table(table, times, plan)),
        "Simulation packing": best(sim._pack_model),
        "Simulation reset()": best(idle.reset),
        "kernel entry, no steps": best(lambda: K.run_batch(*args, work=10_000)),
        "result()": best(sim.result),
    }


def profile(controller_name: str, flights: int = 50) -> None:
    import cProfile
    import pstats

    params, reference = quadlaw.preset("paper"), Step(end=(1.0, 0.0, 0.0))
    controller = quadlaw.make_controller(controller_name)
    quadlaw.simulate(params, controller, reference, duration=10.0)
    prof = cProfile.Profile()
    prof.enable()
    for _ in range(flights):
        quadlaw.simulate(params, controller, reference, duration=10.0)
    prof.disable()
    pstats.Stats(prof, stream=sys.stdout).sort_stats("tottime").print_stats(25)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--flights", type=int, default=200)
    ap.add_argument("--controller", default="fl-pd", help="a built-in controller's name")
    ap.add_argument("--warmup", choices=("short", "full"), default="short",
                    help="before timing: one 0.1 s flight (short) or three 10 s flights (full)")
    ap.add_argument("--profile", action="store_true", help="cProfile's top entries of 50 flights too")
    ap.add_argument("--parts", action="store_true", help="each Python part alone, hot, too (minima of 100 calls)")
    ap.add_argument("--json", action="store_true", help="print one JSON object on the last line")
    args = ap.parse_args(argv)
    if args.flights < 1:
        raise SystemExit("--flights must be >= 1")
    load0 = os.getloadavg()[0]
    got = measure(args.controller, args.flights, args.warmup)
    load1 = os.getloadavg()[0]
    print(f"{args.controller}, paper preset, 1 m step, 10 s, full log; {args.flights} flights, {args.warmup} warm-up; "
          f"CPU time of the thread; load {load0:.1f} -> {load1:.1f} (shared machine)")
    print(f"{'phase':16s} {'min ms':>8s} {'median ms':>10s} {'minor faults':>13s}")
    for name, row in got.items():
        print(f"{name:16s} {row['min_ms']:8.3f} {row['median_ms']:10.3f} {row['median_faults']:13.0f}")
    hot = parts(args.controller) if args.parts else None
    if hot is not None:
        print("each Python part alone, hot (minimum of 100 calls, ms):")
        for name, ms in hot.items():
            print(f"  {name:24s} {ms:8.3f}")
    if args.profile:
        profile(args.controller)
    if args.json:
        print(json.dumps({"phases": got, "parts": hot, "warmup": args.warmup, "load": [load0, load1],
                          "file": quadlaw.__file__}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
