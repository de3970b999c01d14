"""Model-based design: nmpc's solve time, nmpc against the built-ins, and the gradient's cost.

    python benchmarks/model_based.py solve     [--runs 3]   # sqp vs ipopt, alternating, 1 m step
    python benchmarks/model_based.py table                  # nmpc, fl-pd, pid, se3 on three flights
    python benchmarks/model_based.py gradient  [--runs 5]   # d rmse / d gains of a 10 s flight vs the flight
    python benchmarks/model_based.py roc                    # a coarse step region map: nmpc, fl-pd, pid

Timings are medians of several runs on whatever machine runs this; the numbers quoted in
docs/model_based.md and CHANGELOG.md came from a 2-core machine shared with other jobs, and
the script prints them with that caveat. Comparisons alternate the contenders in one process.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

import quadlaw
from quadlaw.control import state_on_reference
from quadlaw.control.nmpc import NMPC
from quadlaw.metrics import step_info
from quadlaw.references import Circle, Sinusoid, Step

G = 9.81
CIRCLE_09G = Circle(radius=5.0, frequency=math.sqrt(0.9 * G / 5.0) / (2 * math.pi))
FIG7 = Sinusoid(amplitude=(1.0, 0.0, 0.0), frequency=(0.2, 0.2, 0.2))


def solve(runs: int) -> None:
    p = quadlaw.preset("paper")
    rows: dict[str, list] = {"sqp": [], "ipopt": []}
    for _ in range(runs):
        for solver in rows:  # alternating, one process
            c = NMPC(solver=solver)
            quadlaw.simulate(p, c, Step(end=(1.0, 0.0, 0.0)), duration=6.0, control_rate=50.0, save_every=0)
            rows[solver].append(c.stats())
    print("nmpc, horizon 20 x 0.05 s, 50 Hz, 1 m step, 6 s (300 solves per run); shared 2-core machine")
    print("| solver | median solve (ms) | p99 (ms) | max (ms) | failures | at max_iter | iterations |")
    print("|---|---|---|---|---|---|---|")
    for solver, st in rows.items():
        print(f"| {solver} | {np.median([s.median_ms for s in st]):.2f} | {np.median([s.p99_ms for s in st]):.2f} | "
              f"{np.median([s.max_ms for s in st]):.2f} | {sum(s.failures for s in st)}/{sum(s.n_solves for s in st)} | "
              f"{sum(s.capped for s in st)} | {np.mean([s.mean_iterations for s in st]):.2f} |")


def _controllers():
    return {"nmpc": lambda: NMPC(), "fl-pd": lambda: "fl-pd", "pid": lambda: "pid", "se3": lambda: "se3"}


def table(only: list[str] | None = None) -> None:
    p = quadlaw.preset("paper")
    from quadlaw.registry import DISTURBANCES

    dist = DISTURBANCES.create("state-sine", channel="z", variable="x", amplitude=1.0, wavenumber=1.0)
    print("paper preset, ideal actuators, dt = 1 ms; nmpc at 50 Hz (N = 20 x 0.05 s), the others at 1 kHz")
    print("| controller | 1 m step: RMSE (m) | overshoot (%) | settling (s) | |e| at 5 s (m) | "
          "0.9 g circle from rest: RMSE t >= 5 s (m) | from on the reference: RMSE (m) | fig. 7 z'' += sin(x): RMSE (m) | nmpc median / p99 solve (ms) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name, make in _controllers().items():
        if only and name not in only:
            continue
        c = make()
        rate = 50.0 if name == "nmpc" else None
        step = quadlaw.simulate(p, c, Step(end=(1.0, 0.0, 0.0)), duration=8.0, control_rate=rate, save_every=10)
        info = step_info(step.t, step.state[0, :, 0], y_final=1.0, y_initial=0.0)
        e = np.linalg.norm(step.position_error(0), axis=1)
        e5 = e[np.searchsorted(step.t, 5.0)]
        stats_step = c.stats() if name == "nmpc" else None
        circ = quadlaw.simulate(p, make(), CIRCLE_09G, duration=15.0, control_rate=rate, save_every=10)
        ec = np.linalg.norm(circ.position_error(0), axis=1)
        circ_rmse = float(np.sqrt(np.mean(ec[circ.t >= 5.0] ** 2))) if circ.success[0] else math.nan
        on = quadlaw.simulate(p, make(), CIRCLE_09G, duration=15.0, control_rate=rate, save_every=0,
                              initial_state=state_on_reference(CIRCLE_09G, p))
        f7 = quadlaw.simulate(p, make(), FIG7, dist, duration=10.0, control_rate=rate, save_every=0)
        solve = f"{stats_step.median_ms:.2f} / {stats_step.p99_ms:.2f}" if stats_step else "-"
        print(f"| {name} | {step.metrics['rmse'][0]:.4f} | {info.overshoot:.2f} | {info.settling_time:.2f} | {e5:.2e} | "
              f"{circ_rmse:.4f}{'' if circ.success[0] else ' (' + str(circ.status[0]) + ')'} | "
              f"{on.metrics['rmse'][0]:.4f} | "
              f"{f7.metrics['rmse'][0]:.4f} | {solve} |")


def gradient(runs: int) -> None:
    import shutil

    from quadlaw.gradient import GAIN_FIELDS, flight_gradient, rmse_gradient
    from quadlaw.sim.flight import Flight

    p = quadlaw.preset("paper")
    ref = Step(end=(1.0, 0.0, 0.0))
    jit = shutil.which("gcc") is not None or shutil.which("cc") is not None
    t0 = time.perf_counter()
    rmse_gradient(p, reference=ref, duration=10.0, check=False)
    build = time.perf_counter() - t0
    t0 = time.perf_counter()
    if jit:
        rmse_gradient(p, reference=ref, duration=10.0, check=False, jit=True)
    build_jit = time.perf_counter() - t0
    quadlaw.simulate(p, "fl-pd", ref, duration=10.0, save_every=0)
    one = Flight(p, "fl-pd", ref, duration=10.0, save_every=0)
    flight_gradient(one, "rmse", GAIN_FIELDS, check=False, wrt="fields")  # the forward lane loop, compiled once
    batch = [p] * 16
    quadlaw.simulate(batch, "fl-pd", ref, duration=10.0, save_every=0)
    t = {"flight": [], "flight x16 / 16": [], "gradient (VM)": [], "gradient (JIT)": [],
         "fields only (forward lanes, one vehicle)": []}
    for _ in range(runs):  # alternating, one process
        t0 = time.perf_counter()
        quadlaw.simulate(p, "fl-pd", ref, duration=10.0, save_every=0)
        t["flight"].append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        quadlaw.simulate(batch, "fl-pd", ref, duration=10.0, save_every=0)
        t["flight x16 / 16"].append((time.perf_counter() - t0) / 16)
        t0 = time.perf_counter()
        rmse_gradient(p, reference=ref, duration=10.0, check=False)
        t["gradient (VM)"].append(time.perf_counter() - t0)
        if jit:
            t0 = time.perf_counter()
            rmse_gradient(p, reference=ref, duration=10.0, check=False, jit=True)
            t["gradient (JIT)"].append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        flight_gradient(one, "rmse", GAIN_FIELDS, check=False, wrt="fields")
        t["fields only (forward lanes, one vehicle)"].append(time.perf_counter() - t0)
    base = np.median(t["flight"])
    print(f"fl-pd, 1 m step, 10 s at dt = 1 ms (10 000 steps), paper preset; medians of {runs} alternating runs; "
          "shared 2-core machine")
    print(f"build of the differentiated flight: {build:.2f} s (VM), {build_jit:.2f} s more for the C JIT")
    print("| what | time (ms) | / one flight |")
    print("|---|---|---|")
    for k, v in t.items():
        if v:
            print(f"| {k} | {1e3 * np.median(v):.1f} | {np.median(v) / base:.1f}x |")


def roc(only: list[str] | None = None) -> None:
    from quadlaw.studies.roc import step_map

    p = quadlaw.preset("paper")
    sizes = np.array([1.0, 2.5, 5.0, 10.0, 30.0])
    elevations = np.array([-90.0, -60.0, 0.0, 60.0, 75.0, 90.0])
    print("step map (paper preset, azimuth 0, 8 s, survive = not diverged and within 5 cm at the end); "
          "nmpc at 50 Hz is not in the paper")
    print("| controller | survived | " + " | ".join(f"{e:g} deg" for e in elevations) + " |")
    print("|---|---|" + "---|" * len(elevations))
    for name, ctrl, rate in (("nmpc", NMPC(), 50.0), ("nmpc-ungoverned", NMPC(reach=math.inf), 50.0),
                             ("fl-pd", "fl-pd", None), ("pid", "pid", None)):
        if only and name not in only:
            continue
        m = step_map(p, ctrl, name, sizes=sizes, elevations=elevations, duration=8.0, control_rate=rate)
        cols = []
        for j in range(len(elevations)):  # the largest size that survived in each direction
            ok = np.flatnonzero(m.survived[:, j])
            cols.append(f"<= {sizes[ok[-1]]:g} m" if ok.size == len(sizes) else
                        ("none" if not ok.size else f"{', '.join(f'{sizes[k]:g}' for k in ok)} m"))
        print(f"| {name} | {int(m.survived.sum())}/{m.survived.size} | " + " | ".join(cols) + " |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", choices=("solve", "table", "gradient", "roc"))
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--only", nargs="+", help="table, roc: only these rows (nmpc, nmpc-ungoverned, fl-pd, pid, se3)")
    a = ap.parse_args()
    {"solve": lambda: solve(a.runs), "table": lambda: table(a.only), "gradient": lambda: gradient(a.runs),
     "roc": lambda: roc(a.only)}[a.what]()


if __name__ == "__main__":
    main()
