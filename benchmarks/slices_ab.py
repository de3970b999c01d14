"""The vector kernel's time slices of a call with few blocks (``sim.vector.kernel.SLICE_FEW_BLOCKS``)
against one chunk a block, alternated in one process: fl-pd and se3 on the crazyflie's 1 m
circle, 10 s at 1 kHz, no log, at vehicle counts whose blocks the threads do not divide
(N = 100: 13 blocks on 2 threads). Prints each case's median vehicle-steps/s in wall and CPU
time (all threads) and the sliced over the unsliced ratio, with the load average.

    python benchmarks/slices_ab.py [--rounds 7] [--n 100 40]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import quadlaw
from quadlaw.sim.vector import kernel

DT = 1e-3


def rate(controller: str, n: int, duration: float, sliced: bool) -> tuple[float, float]:
    """(wall, CPU) vehicle-steps/s of one flight with the slices on or off."""
    kept = kernel.SLICE_FEW_BLOCKS
    kernel.SLICE_FEW_BLOCKS = sliced
    try:
        params = quadlaw.preset("crazyflie")
        circle = quadlaw.references.Circle(radius=1.0, frequency=0.2)
        w0, c0 = time.perf_counter(), time.process_time()
        quadlaw.simulate(params, controller, circle, duration=duration, n_vehicles=n, save_every=0)
        w, c = time.perf_counter() - w0, time.process_time() - c0
    finally:
        kernel.SLICE_FEW_BLOCKS = kept
    steps = n * round(duration / DT)
    return steps / w, steps / c


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--n", type=int, nargs="+", default=[100])
    ap.add_argument("--duration", type=float, default=10.0)
    args = ap.parse_args(argv)
    if args.rounds < 1 or min(args.n) < 3 or args.duration <= 0:
        raise SystemExit("slices_ab.py: error: --rounds >= 1, --n >= 3 and --duration > 0")
    print(f"load average at start {os.getloadavg()[0]:.2f}")
    for controller in ("fl-pd", "se3"):
        for n in args.n:
            for sliced in (True, False):
                rate(controller, n, 0.1, sliced)  # compile and warm
            got: dict[bool, list[tuple[float, float]]] = {True: [], False: []}
            for r in range(args.rounds):
                for sliced in ((True, False) if r % 2 == 0 else (False, True)):
                    got[sliced].append(rate(controller, n, args.duration, sliced))
            wall = {s: statistics.median(g[0] for g in got[s]) for s in got}
            cpu = {s: statistics.median(g[1] for g in got[s]) for s in got}
            print(f"{controller:6s} N = {n:5d}: sliced {wall[True] / 1e6:6.2f} M/s wall, {cpu[True] / 1e6:6.2f} CPU; "
                  f"one chunk a block {wall[False] / 1e6:6.2f} wall, {cpu[False] / 1e6:6.2f} CPU; "
                  f"sliced/unsliced {wall[True] / wall[False]:.3f} wall, {cpu[True] / cpu[False]:.3f} CPU")
    print(f"load average at end {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
