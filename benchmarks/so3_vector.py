"""The SO(3) plant against the Euler plant, in one process, cases interleaved round by round:
bench.py's plant rows (fl-pd on the paper preset's 1 m step, 1 s at 1 kHz, no log) at
N = 10 000 and N = 100, and the SO(3) plant on the scalar kernel (``QUADLAW_VECTOR``'s switch,
``vector.routing.ENABLED`` off) for the ratio the vector kernel gives it.

    python benchmarks/so3_vector.py [--rounds 5] [--n 10000] [--controller fl-pd] [--cpu] [--vector-only]

Prints vehicle-steps/s per case (median of the rounds) and the ratios: of wall time, or with
``--cpu`` of the process's CPU time (every thread's; what other processes' load moves least).
On a shared machine only the ratios of one run mean anything.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import quadlaw  # noqa: E402
from alternate import alternate, rate  # noqa: E402
from quadlaw.references import Step  # noqa: E402
from quadlaw.sim.vector import routing  # noqa: E402

REFERENCE = Step(end=(1.0, 0.0, 0.0))
DT = 1e-3


def case(params, controller, n: int, duration: float, plant: str, vector: bool = True):
    def fly():
        routing.ENABLED = vector
        try:
            quadlaw.simulate(params, controller, REFERENCE, duration=duration, n_vehicles=n, save_every=0, plant=plant)
        finally:
            routing.ENABLED = True

    return fly, n * round(duration / DT)


def cpu_rate(run, work: float):
    """:func:`alternate.rate` in the process's CPU time: work per CPU second of ``run``."""

    def timed() -> float:
        t0 = time.process_time()
        run()
        return work / (time.process_time() - t0)

    return timed


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--n", type=int, nargs="+", default=[10_000, 100])
    ap.add_argument("--controller", default="fl-pd")
    ap.add_argument("--cpu", action="store_true", help="rates of CPU time instead of wall time")
    ap.add_argument("--vector-only", action="store_true",
                    help="leave out the scalar kernel's SO(3) case (most of a round's time)")
    ap.add_argument("--duration", type=float, default=1.0, help="s per flight at N = 10 000 (10x that at N <= 100)")
    args = ap.parse_args(argv)
    params = quadlaw.preset("paper")
    for n in args.n:
        duration = args.duration * (10.0 if n <= 100 else 1.0)
        flights = {
            "Euler plant": case(params, args.controller, n, duration, "euler"),
            "SO(3) plant": case(params, args.controller, n, duration, "so3"),
            "SO(3) plant, scalar kernel": case(params, args.controller, n, duration, "so3", vector=False),
        }
        kinds = [("e", ("euler",)), ("s", ("so3",)), ("q", ("so3", False))]
        if args.vector_only:
            del flights["SO(3) plant, scalar kernel"]
            kinds.pop()
        warm = {label: (lambda f=f: case(params, args.controller, n, 0.01, *f)[0]()) for label, f in kinds}
        timer = cpu_rate if args.cpu else rate
        rates = alternate({label: timer(fly, work) for label, (fly, work) in flights.items()}, args.rounds, warm=warm)
        print(f"N = {n:,}, {args.controller}, {duration:g} s at 1 kHz, {args.rounds} rounds, "
              f"{'CPU' if args.cpu else 'wall'} time "
              f"(load average {os.getloadavg()[0]:.1f} at the end; the machine may be shared)")
        for label, r in rates.items():
            print(f"  {label:28s} {r / 1e6:8.2f} M vehicle-steps/s{' of CPU' if args.cpu else ''}   "
                  f"x{r / rates['Euler plant']:.2f} the Euler plant")
        if not args.vector_only:
            print(f"  SO(3): vector / scalar kernel x{rates['SO(3) plant'] / rates['SO(3) plant, scalar kernel']:.2f}")


if __name__ == "__main__":
    main()
