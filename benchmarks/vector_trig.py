"""Accuracy and speed of quadlaw's vectorizable trig (``quadlaw._trig``) against libm.

For each of sin, cos, asin and atan2: the largest distance in ulps from ``math.*`` (the scalar
libm numba calls) over 10^7 random arguments (``quadlaw.sim.vector.ulp.arguments``: sin/cos
including the large ones up to SINCOS_MAX), and ns per element of both, medians of 5 runs in
this process (the machine may be shared: compare the ratio, not the times).

    python benchmarks/vector_trig.py [--n N]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from quadlaw import _trig as trig
from quadlaw.sim.vector.ulp import arguments, libm_into, ulp_distance

KINDS = ("sin", "cos", "asin", "atan2")


def ours(kind: str, y: np.ndarray, x: np.ndarray, out: np.ndarray) -> None:
    if kind == "sin":
        trig.sin_into(x, out)
    elif kind == "cos":
        trig.cos_into(x, out)
    elif kind == "asin":
        trig.asin_into(x, out)
    else:
        trig.atan2_into(y, x, out)


def _ns(fn, n: int) -> float:
    times = []
    for _ in range(5):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1e9 * statistics.median(times) / n


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=10**7)
    n = ap.parse_args().n
    rng = np.random.default_rng(2026)
    print(f"{'function':8} {'max ulps':>8} {'ours ns':>8} {'libm ns':>8} {'speed-up':>8}   ({n:.0e} arguments)")
    worst = 0
    for code, kind in enumerate(KINDS):
        y, x = arguments(kind, n, rng)
        a, b = np.empty(n), np.empty(n)
        ours(kind, y, x, a)
        libm_into(code, y, x, b)
        d = int(ulp_distance(a, b).max())
        worst = max(worst, d)
        t_ours = _ns(lambda kind=kind, y=y, x=x, a=a: ours(kind, y, x, a), n)
        t_libm = _ns(lambda code=code, y=y, x=x, b=b: libm_into(code, y, x, b), n)
        print(f"{kind:8} {d:8d} {t_ours:8.2f} {t_libm:8.2f} {t_libm / t_ours:7.1f}x")
    print("within 2 ulps" if worst <= 2 else f"NOT within 2 ulps: {worst}")


if __name__ == "__main__":
    main()
