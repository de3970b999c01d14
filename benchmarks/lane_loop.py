"""The forward lane loop of quadlaw.gradient alone (symbolic/lanes.py), and what its sincos
pairing buys: the same step compiled with and without it, alternating in one process.

    python benchmarks/lane_loop.py [--runs 7] [--controller fl-pd] [--fields 3]

One group of 8 vehicles, a 10 s flight at 1 kHz (10 000 periods), the design fields' tangents;
per vehicle and period, medians of ``--runs``. The machine is shared: say so beside the
numbers, and read the ratio.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from unittest import mock

import numpy as np

import quadlaw
from quadlaw import gradient as G
from quadlaw.control.families import cascade as C
from quadlaw.references import Step
from quadlaw.symbolic import control as SC
from quadlaw.symbolic import lanes


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=7)
    ap.add_argument("--controller", default="fl-pd")
    ap.add_argument("--fields", type=int, default=3)
    a = ap.parse_args()
    p = quadlaw.preset("paper")
    gains = quadlaw.make_controller(a.controller).spec(p, 1e-3)
    S, nd = 10000, a.fields
    key = G._Key(SC.cascade_shape(gains), S, 1, 1e-3, False, False)
    step = G._forward_step(key, C.GAINS.size, nd)
    peaks = (lanes.Peak(0), lanes.Peak(3), lanes.Peak(4))
    paired = lanes.lane_loop(step, (1, 2), peaks)
    with mock.patch.object(lanes, "_sincos_pairs", lambda f: {}):
        apart = lanes.lane_loop(step, (1, 2), peaks)
    ref = Step(end=(1.0, 0.0, 0.0))
    table = np.ascontiguousarray(ref.evaluate(np.arange(S) * 1e-3).reshape(-1, 20))
    n = lanes.LANES
    x0 = np.zeros((n, G.XA_SIZE * (1 + nd)))
    seeds = np.random.default_rng(1).normal(size=C.GAINS.size * nd)
    fixed = [np.tile(p.packed, (n, 1)), np.tile(p.packed, (n, 1)), np.tile(gains, (n, 1)), np.tile(seeds, (n, 1))]
    seqs = [[table] * n, [np.zeros((S, 1))] * n]
    one, two = paired.run(x0, fixed, seqs), apart.run(x0, fixed, seqs)
    assert np.array_equal(one.state, two.state) and np.array_equal(one.total, two.total)
    t: dict[str, list[float]] = {"sin and cos apart": [], "sincos pairs": []}
    for _ in range(a.runs):
        for name, loop in (("sin and cos apart", apart), ("sincos pairs", paired)):
            t0 = time.perf_counter()
            loop.run(x0, fixed, seqs)
            t[name].append((time.perf_counter() - t0) / (n * S))
    print(f"load average {Path('/proc/loadavg').read_text().split()[0]} (shared 2-core machine); {a.controller}, "
          f"{nd} directions, {step.n_instructions()} instructions a period; medians of {a.runs}, alternating")
    base = float(np.median(t["sin and cos apart"]))
    for name, v in t.items():
        print(f"| {name} | {1e6 * np.median(v):.3f} us a vehicle-period | {np.median(v) / base:.2f}x |")


if __name__ == "__main__":
    main()
