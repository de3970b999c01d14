"""The cost of one (sin, cos) pair in scalar compiled code: libm (``math.sin`` and ``math.cos``)
against the branch-free ``quadlaw._trig.sincos_call`` that the scalar kernel's plant and
controllers call (so that a vehicle alone and a vector lane do the same operations).

    python benchmarks/scalar_trig.py [--n N] [--rounds R]

Each loop sums the results in order (a floating-point reduction LLVM does not reorder), so
both stay scalar, one argument at a time, as in the kernel. Alternating rounds in one
process, medians; the machine may be shared: compare the ratio, not the times.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import numba
import numpy as np

from quadlaw._trig import sincos_call


@numba.njit(error_model="numpy")
def libm(x: np.ndarray) -> float:
    s = 0.0
    for i in range(x.shape[0]):
        s += math.sin(x[i]) * 0.5 + math.cos(x[i])
    return s


@numba.njit(error_model="numpy")
def branch_free(x: np.ndarray) -> float:
    s = 0.0
    for i in range(x.shape[0]):
        a, b = sincos_call(x[i])
        s += a * 0.5 + b
    return s


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1_000_000)
    ap.add_argument("--rounds", type=int, default=7)
    args = ap.parse_args()
    x = np.random.default_rng(0).uniform(-3.5, 3.5, args.n)  # rad: the angles a flight sees
    libm(x), branch_free(x)
    times: dict[str, list[float]] = {"libm": [], "branch-free": []}
    for _ in range(args.rounds):
        for name, fn in (("libm", libm), ("branch-free", branch_free)):
            t0 = time.perf_counter()
            fn(x)
            times[name].append(time.perf_counter() - t0)
    a, b = (statistics.median(times[k]) / args.n * 1e9 for k in ("libm", "branch-free"))
    print(f"(sin, cos) per argument: libm {a:.1f} ns, branch-free sincos_call {b:.1f} ns, ratio {b / a:.2f} "
          f"(medians of {args.rounds} alternating rounds of {args.n})")


if __name__ == "__main__":
    main()
