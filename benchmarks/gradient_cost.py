"""Where the time of a flight's exact gradient goes (quadlaw.gradient), against the flight itself.

    python benchmarks/gradient_cost.py [--runs 5] [--vehicles 16] [--controllers fl-pd pid]

For each controller, a 10 s flight of the 1 m step at dt = 1 ms (10 000 steps, control at 1 kHz),
N vehicles in one batch; alternating in one process, medians of ``--runs``:

* ``flight (vector kernel)``: the compiled simulator's batch as ``simulate`` flies it (the
  struct-of-arrays kernel for these flights), per vehicle: the baseline of the ratios;
* ``flight (scalar kernel)``: the same batch on the scalar kernel (``vector.routing.ENABLED`` off);
* ``symbolic flight``: one vehicle's flight through the CasADi loop (C JIT), no derivative;
* ``reverse call``: one vehicle's differentiated loop (value and reverse sweep, C JIT);
* ``flight_gradient reverse``: the whole batched call, every derivative (``method="reverse"``,
  ``jit=True``), per vehicle;
* ``flight_gradient forward``: the whole batched call for the design fields only
  (``wrt="fields"``: the forward lane loops, symbolic/lanes.py), per vehicle.

``--threads 1`` compares one core with one core. The machine is shared: say so beside the
numbers, and read the ratios (same process, alternating).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

import quadlaw
from quadlaw import gradient as G
from quadlaw.control.families import cascade as C
from quadlaw.references import Step
from quadlaw.sim.flight import Flight


def _eval_only(key: G._Key) -> object:
    """The symbolic flight without its derivative (same period function, same JIT)."""
    import casadi as ca

    period = G._period_function(key, C.GAINS.size)
    S = key.n_samples
    loop = period.mapaccum("flight", S)
    gains, x0 = ca.MX.sym("gains", C.GAINS.size), ca.MX.sym("x0", 12)
    phys, nom = ca.MX.sym("plant", G.N_PHYS), ca.MX.sym("nominal", G.N_PHYS)
    table, dist = ca.MX.sym("table", 20, S + 1), ca.MX.sym("d", period.size1_in(2), S)
    xas, outs = loop(ca.vertcat(x0, ca.DM.zeros(G.XA_SIZE - 12)), table[:, 0:S], dist, G._packed_of(ca, phys),
                     G._packed_of(ca, nom), gains)
    opts = {"jit": True, "compiler": "shell", "jit_cleanup": True,
            "jit_options": {"flags": list(G._JIT_FLAGS), "verbose": False}}
    return ca.Function("eval", [gains, x0, phys, nom, table, dist], [ca.sum2(outs[0, :]), xas[0:12, S - 1]], opts)


def bench(name: str, n: int, runs: int, threads: int) -> None:
    from quadlaw.symbolic import control as SC

    p = quadlaw.preset("paper")
    ctrl = quadlaw.make_controller(name)
    ref = Step(end=(1.0, 0.0, 0.0))
    fl = Flight([p] * n, ctrl, ref, duration=10.0, save_every=0)
    gains = ctrl.spec(p, 1e-3)
    key = G._Key(SC.cascade_shape(gains), 10000, 1, 1e-3, False, True)
    t0 = time.perf_counter()
    G.flight_gradient(fl, check=False, jit=True, threads=threads, method="reverse")
    build = time.perf_counter() - t0
    F = G._loop_function(key, C.GAINS.size)
    E = _eval_only(key)
    table = np.ascontiguousarray(ref.evaluate(np.arange(10001) * 1e-3).reshape(-1, 20).T)
    args = (gains, ref.initial_state(), G._phys(p), G._phys(p), table, np.zeros((1, 10000)))
    w = np.array([1.0 if m == "rmse" else 0.0 for m in G.METRICS])
    from quadlaw.sim.vector import routing

    def flight(vector: bool) -> None:
        routing.ENABLED = vector
        try:
            quadlaw.simulate(fl)
        finally:
            routing.ENABLED = True

    flight(True)
    flight(False)
    G.flight_gradient(fl, check=False, threads=threads, wrt="fields")  # compile the lane loop
    t: dict[str, list[float]] = {k: [] for k in ("flight (vector kernel)", "flight (scalar kernel)", "symbolic flight",
                                                 "reverse call", "flight_gradient reverse", "flight_gradient forward")}
    for _ in range(runs):
        for k, call, per in (
            ("flight (vector kernel)", lambda: flight(True), n),
            ("flight (scalar kernel)", lambda: flight(False), n),
            ("symbolic flight", lambda: E(*args), 1),
            ("reverse call", lambda: F(*args, w), 1),
            ("flight_gradient reverse", lambda: G.flight_gradient(fl, check=False, jit=True, threads=threads,
                                                                  method="reverse"), n),
            ("flight_gradient forward", lambda: G.flight_gradient(fl, check=False, threads=threads, wrt="fields"), n),
        ):
            t0 = time.perf_counter()
            call()
            t[k].append((time.perf_counter() - t0) / per)
    base = float(np.median(t["flight (vector kernel)"]))
    scalar = float(np.median(t["flight (scalar kernel)"]))
    period = G._period_function(key, C.GAINS.size)
    forward = G._forward_step(key, C.GAINS.size, len(G.GAIN_FIELDS))
    print(f"\n{name} ({SC.cascade_shape(gains).mode} derivatives), {n} vehicles, {threads} thread(s), 10 s at 1 kHz; medians of "
          f"{runs} alternating runs; first reverse call (build and C compile) {build:.1f} s; period: "
          f"{period.n_instructions()} instructions, its reverse {period.reverse(1).n_instructions()}, forward with "
          f"{len(G.GAIN_FIELDS)} directions {forward.n_instructions()}")
    print("| what | per vehicle (ms) | / flight (vector kernel) | / flight (scalar kernel) |")
    print("|---|---|---|---|")
    for k, v in t.items():
        print(f"| {k} | {1e3 * np.median(v):.2f} | {np.median(v) / base:.1f}x | {np.median(v) / scalar:.1f}x |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--vehicles", type=int, default=16)
    ap.add_argument("--controllers", nargs="+", default=["fl-pd", "pid"])
    ap.add_argument("--threads", type=int, default=1)
    a = ap.parse_args()
    import numba

    numba.set_num_threads(a.threads)
    print(f"load average {Path('/proc/loadavg').read_text().split()[0]} (shared 2-core machine)")
    for name in a.controllers:
        bench(name, a.vehicles, a.runs, a.threads)


if __name__ == "__main__":
    main()
