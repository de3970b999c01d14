"""The cost of scalar trig in compiled code: libm (``math.sin``, ``math.cos``, ``math.atan2``)
against the branch-free forms of ``quadlaw._trig`` that the scalar kernel's plant and
controllers call (so that a vehicle alone and a vector lane do the same operations), as
throughput (independent arguments) and as latency (each argument depends on the last result).

    python benchmarks/scalar_trig.py [--n N] [--rounds R]

Each loop body does the same operations in both modes: the trig of x, then
``y = a[i] + EPS * (sin * 0.5 + cos)``. In the independent mode the next argument is
``a[i + 1]`` and y goes to a sum (an add chain LLVM does not reorder, the trig of successive
iterations overlaps); in the dependent mode the next argument is y itself, so every call
waits for the one before: one long chain, as an RK4 stage's trig waits for the stage's state.
The "x3" rows do three pairs per link (the Euler angles' trig: three independent pairs, then
a combination all three next arguments depend on), as the scalar kernel's ``_euler_trig``.

Arguments: "small" is |x| < 0.785 rad (attitude angles: the scalar form's path without the
reduction), "wide" is |x| < 3.5 rad (the reduction's path). Alternating rounds in one
process, medians; the machine may be shared: compare the ratios, not the times.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import numba
import numpy as np

from quadlaw._trig import atan2_call, sincos_call, sincos_scalar

EPS = 1e-3  # small: a dependent argument stays in its range


def _jit(fn):
    return numba.njit(error_model="numpy")(fn)


# ------------------------------------------------------------------ one (sin, cos) pair
def _pair_loops(pair):
    def independent(a: np.ndarray) -> float:
        acc = 0.0
        for i in range(a.shape[0]):
            s, c = pair(a[i])
            acc += a[i] + EPS * (s * 0.5 + c)
        return acc

    def dependent(a: np.ndarray) -> float:
        x = a[0]
        for i in range(a.shape[0]):
            s, c = pair(x)
            x = a[i] + EPS * (s * 0.5 + c)
        return x

    def dependent3(a: np.ndarray) -> float:
        x0, x1, x2 = a[0], a[1], a[2]
        for i in range(a.shape[0] - 2):
            s0, c0 = pair(x0)
            s1, c1 = pair(x1)
            s2, c2 = pair(x2)
            m = EPS * ((s0 * 0.5 + c0) + (s1 * 0.5 + c1) + (s2 * 0.5 + c2))
            x0, x1, x2 = a[i] + m, a[i + 1] + m, a[i + 2] + m
        return x0 + x1 + x2

    def independent3(a: np.ndarray) -> float:
        acc = 0.0
        for i in range(a.shape[0] - 2):
            s0, c0 = pair(a[i])
            s1, c1 = pair(a[i + 1])
            s2, c2 = pair(a[i + 2])
            m = EPS * ((s0 * 0.5 + c0) + (s1 * 0.5 + c1) + (s2 * 0.5 + c2))
            acc += (a[i] + m) + (a[i + 1] + m) + (a[i + 2] + m)
        return acc

    return {k: _jit(f) for k, f in (("independent", independent), ("dependent", dependent),
                                    ("independent x3", independent3), ("dependent x3", dependent3))}


@_jit
def _libm_pair(x: float) -> tuple[float, float]:
    return math.sin(x), math.cos(x)


@_jit
def _inlined_pair(x: float) -> tuple[float, float]:
    return sincos_scalar(x)


PAIRS = {
    "libm": _pair_loops(_libm_pair),
    "sincos_call": _pair_loops(sincos_call),  # the controllers' and kinematics' call
    "sincos_scalar": _pair_loops(_inlined_pair),  # the form _euler_trig inlines
}


# ------------------------------------------------------------------ atan2
def _atan2_loops(fn):
    def independent(a: np.ndarray, b: np.ndarray) -> float:
        acc = 0.0
        for i in range(a.shape[0]):
            acc += a[i] + EPS * fn(a[i], b[i])
        return acc

    def dependent(a: np.ndarray, b: np.ndarray) -> float:
        x = a[0]
        for i in range(a.shape[0]):
            x = a[i] + EPS * fn(x, b[i])
        return x

    return {"independent": _jit(independent), "dependent": _jit(dependent)}


@_jit
def _libm_atan2(y: float, x: float) -> float:
    return math.atan2(y, x)


ATAN2 = {"libm": _atan2_loops(_libm_atan2), "atan2_call": _atan2_loops(atan2_call)}


def _time(fn, args, n: int) -> float:
    t0 = time.perf_counter()
    fn(*args)
    return (time.perf_counter() - t0) / n * 1e9


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1_000_000)
    ap.add_argument("--rounds", type=int, default=7)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    inputs = {"small": rng.uniform(-0.78, 0.78, args.n), "wide": rng.uniform(-3.5, 3.5, args.n)}
    # atan2 as eq. (10) sees it: |y| small against a positive x near g
    at_y, at_x = rng.uniform(-3.0, 3.0, args.n), rng.uniform(5.0, 15.0, args.n)

    cases = []  # (label, function, arguments, n calls of the measured kind per element)
    for rng_name, a in inputs.items():
        for mode in ("independent", "dependent", "independent x3", "dependent x3"):
            for impl, loops in PAIRS.items():
                cases.append((f"(sin, cos) {rng_name:5s} {mode:14s} {impl}", loops[mode], (a,),
                              3 if "x3" in mode else 1))
    for mode in ("independent", "dependent"):
        for impl, loops in ATAN2.items():
            cases.append((f"atan2            {mode:14s} {impl}", loops[mode], (at_y, at_x), 1))
    for _, fn, a, _ in cases:
        fn(*a)
    times: dict[str, list[float]] = {label: [] for label, *_ in cases}
    for _ in range(args.rounds):
        for label, fn, a, k in cases:
            times[label].append(_time(fn, a, args.n) / k)
    med = {label: statistics.median(v) for label, v in times.items()}
    print(f"ns per call (per pair for sin, cos), medians of {args.rounds} alternating rounds of {args.n} elements")
    base = {}
    for label, *_ in cases:
        key = label.rsplit(" ", 1)[0]
        impl = label.rsplit(" ", 1)[1]
        if impl == "libm":
            base[key] = med[label]
        print(f"  {label:58s} {med[label]:7.1f} ns   {med[label] / base[key]:5.2f}x libm")


if __name__ == "__main__":
    main()
