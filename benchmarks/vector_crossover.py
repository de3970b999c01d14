"""Where the struct-of-arrays kernel starts to pay: N vehicles on the crazyflie preset's 1 m
circle, flown by the vector kernel and by the scalar kernel, interleaved round by round in
this process (medians of ``--rounds``), with the full log and without. The routing rule of
``quadlaw.sim.vector.routing`` (``MIN_VEHICLES_BY_WIDTH``) is read off this table (docs/simulator.md).

    python benchmarks/vector_crossover.py [--controller se3] [--rounds 5] [--sizes 1,2,4] [--json]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import quadlaw
from quadlaw.sim.vector import routing

SIZES = (1, 2, 4, 8, 16, 32, 64, 128)


def _seconds(params, controller: str, circle, n: int, duration: float, save_every: int, on: bool) -> float:
    kept_enabled, kept_min = routing.ENABLED, routing.MIN_VEHICLES
    routing.ENABLED, routing.MIN_VEHICLES = on, 1
    try:
        t0 = time.perf_counter()
        quadlaw.simulate(params, controller, circle, duration=duration, n_vehicles=n, save_every=save_every)
        return time.perf_counter() - t0
    finally:
        routing.ENABLED, routing.MIN_VEHICLES = kept_enabled, kept_min


def crossover(controller: str, rounds: int, sizes=SIZES) -> list[dict]:
    params = quadlaw.preset("crazyflie")
    circle = quadlaw.references.Circle(radius=1.0, frequency=0.2)
    for on in (True, False):
        _seconds(params, controller, circle, 8, 0.05, 1, on)  # warm: both kernels compiled or loaded
    rows = []
    for n in sizes:
        duration = 10.0 if n <= 16 else 160.0 / n
        for save_every, log in ((1, "full log"), (0, "no log")):
            samples = {"vector": [], "scalar": []}
            for _ in range(rounds):
                for label, times in samples.items():
                    times.append(_seconds(params, controller, circle, n, duration, save_every, label == "vector"))
            med = {k: statistics.median(v) for k, v in samples.items()}
            rows.append({"n": n, "duration_s": duration, "log": log, "vector_ms": 1e3 * med["vector"],
                         "scalar_ms": 1e3 * med["scalar"], "scalar/vector": med["scalar"] / med["vector"]})
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--controller", default="se3")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--sizes", default=",".join(map(str, SIZES)), help="the batch sizes N, comma-separated")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    try:
        sizes = tuple(int(v) for v in args.sizes.split(","))
    except ValueError:
        raise SystemExit(f"vector_crossover.py: error: --sizes must be integers >= 1, got {args.sizes!r}") from None
    if args.rounds < 1 or min(sizes) < 1:
        raise SystemExit("vector_crossover.py: error: --rounds and every --sizes entry must be >= 1")
    rows = crossover(args.controller, args.rounds, sizes)
    if args.json:
        print(json.dumps(rows))
        return
    print(f"{args.controller}, crazyflie, 1 m circle, medians of {args.rounds} interleaved rounds")
    print(f"{'N':>5} {'flown':>7} {'log':>9} {'vector ms':>10} {'scalar ms':>10} {'vector speed-up':>16}")
    for r in rows:
        print(f"{r['n']:>5} {r['duration_s']:>6.1f}s {r['log']:>9} {r['vector_ms']:>10.2f} {r['scalar_ms']:>10.2f}"
              f" {r['scalar/vector']:>15.2f}x")


if __name__ == "__main__":
    main()
