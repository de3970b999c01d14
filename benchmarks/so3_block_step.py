"""The vector kernel's block step alone: the SO(3) plant's (``sim/vector/so3_plant.step_block``)
against the Euler plant's (``sim/vector/kernel._step_block``), each with its monitor, on one
block of 8 vehicles of the crazyflie preset (random small attitudes and velocities, no body
rates, hover thrust: no lane stops; the arithmetic is the same whatever the numbers, branch-free),
alternating in one process on one thread.

    python benchmarks/so3_block_step.py [--rounds 7] [--steps 200000]

Prints ns of CPU time per vehicle-step (median of the rounds) and the ratio; no control
sample, no reference, no log: the plant's share of a flight. On a shared machine only the
ratio of one run means anything.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numba
import numpy as np

import quadlaw
from quadlaw.plant.so3 import so3_state
from quadlaw.sim.vector import kernel as VK
from quadlaw.sim.vector import so3_plant
from quadlaw.sim.vector.block import F_ALIVE, F_P, F_U, F_Y, F_Z, F_ZA, F_ZT, LANES, new_block

L = LANES
DT = 1e-3


@numba.njit(error_model="numpy")
def _fly(step, w, steps):
    """steps block steps of step (either plant's) from t = 0; returns the lanes stopped."""
    stopped = 0
    for k in range(steps):
        stopped += step(w, k * DT, 0.5 * DT, DT / 6.0, DT, None, -1.0, 0.0, 1e30, 1e30)
    return stopped


def block() -> np.ndarray:
    """One block of 8 flying vehicles (each lane's Euler state y and its SO(3) state z)."""
    p = quadlaw.preset("crazyflie")
    rng = np.random.default_rng(1)
    w = new_block()
    for l in range(L):
        y = np.zeros(12)
        y[3:6] = rng.normal(scale=0.1, size=3)
        y[6:9] = rng.normal(scale=0.5, size=3)
        z = so3_state(y)
        w[F_Y * L + l : (F_Y + 12) * L : L] = y
        for f in (F_Z, F_ZT, F_ZA):  # as so3_plant.load_block leaves them
            w[f * L + l : (f + 13) * L : L] = z
        w[F_P * L + l : (F_P + p.packed.size) * L : L] = p.packed
        w[F_U * L + l] = p.hover_thrust
        w[F_ALIVE * L + l] = 1.0
    VK._trig_block(w)
    return w


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--steps", type=int, default=200_000)
    args = ap.parse_args(argv)
    w0 = block()
    cases = {"SO(3) plant": so3_plant.step_block, "Euler plant": VK._step_block}
    for step in cases.values():  # compile (or load) before timing
        _fly(step, w0.copy(), 10)
    ns: dict[str, list[float]] = {label: [] for label in cases}
    for _ in range(args.rounds):
        for label, step in cases.items():
            w = w0.copy()
            t0 = time.process_time()
            if _fly(step, w, args.steps) != 0:
                raise SystemExit(f"{label}: a lane stopped; the benchmark's block is not a hovering one")
            ns[label].append((time.process_time() - t0) / (args.steps * L) * 1e9)
    med = {label: statistics.median(v) for label, v in ns.items()}
    print(f"block step alone, 1 thread, {args.steps} steps, medians of {args.rounds} alternating rounds "
          f"(load average {os.getloadavg()[0]:.1f}; the machine may be shared)")
    for label, v in med.items():
        print(f"  {label:12s} {v:6.2f} ns CPU a vehicle-step   x{med['Euler plant'] / v:.2f} the Euler plant's speed")


if __name__ == "__main__":
    main()
