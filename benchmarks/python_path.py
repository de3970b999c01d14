"""Per-control-period overhead of the Python-controller path: a do-nothing
``PythonController`` (it returns the hover wrench) at N = 1 and N = 100, 1 kHz control,
flown by ``simulate`` and by ``Simulation.step()`` called once a period (as a
hardware-in-the-loop bridge or a gym loop drives it), against the compiled ``fl-pd`` flight
of the same length (medians of several runs). Only the public API: run it with another
tree's ``src`` on ``PYTHONPATH`` to compare revisions.

    python benchmarks/python_path.py [--periods 2000] [--repeats 5] [--json]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np

import quadlaw


class Hover(quadlaw.PythonController):
    """Returns the hover wrench: the cost measured is the path's, not the controller's."""

    def reset(self, n_vehicles, params):
        self.u = np.array([params.hover_thrust, 0.0, 0.0, 0.0])

    def compute(self, t, state, reference):
        return np.broadcast_to(self.u, (state.shape[0], 4))


def per_period_us(controller, n: int, periods: int, repeats: int) -> float:
    vehicle = quadlaw.preset("paper")
    kw = dict(duration=periods * 1e-3, n_vehicles=n, save_every=0)
    quadlaw.simulate(vehicle, controller, "hover", duration=0.01, n_vehicles=n, save_every=0)  # warm
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        quadlaw.simulate(vehicle, controller, "hover", **kw)
        times.append(time.perf_counter() - t0)
    return 1e6 * statistics.median(times) / periods


def per_step_us(controller, n: int, periods: int, repeats: int) -> float:
    """us per ``Simulation.step()`` of one period (the loop in Python, one call a period)."""
    vehicle = quadlaw.preset("paper")
    kw = dict(duration=periods * 1e-3, n_vehicles=n, save_every=0)
    times = []
    for _ in range(repeats + 1):  # the first one warms
        sim = quadlaw.Simulation(vehicle, controller, "hover", **kw)
        t0 = time.perf_counter()
        for _ in range(periods):
            sim.step()
        times.append(time.perf_counter() - t0)
    return 1e6 * statistics.median(times[1:]) / periods


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--periods", type=int, default=2000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    rows = {}
    for n in (1, 100):
        rows[f"python do-nothing, N = {n} (us/period)"] = per_period_us(Hover(), n, a.periods, a.repeats)
        rows[f"python do-nothing, step() a period, N = {n} (us)"] = per_step_us(Hover(), n, a.periods, a.repeats)
        rows[f"compiled fl-pd, N = {n} (us/period)"] = per_period_us("fl-pd", n, a.periods, a.repeats)
    for k, v in rows.items():
        print(f"{k:44s} {v:10.2f}")
    if a.json:
        print(json.dumps(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
