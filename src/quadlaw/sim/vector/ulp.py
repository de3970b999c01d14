"""Distances in units in the last place, and libm references, for checking :mod:`.trig`."""

from __future__ import annotations

import math

import numpy as np

from ..._jit import njit


def ulp_distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """|a - b| in ulps of float64 (the number of doubles between them; nan against nan is 0,
    nan against a number is 2^63 - 1)."""
    a = np.ascontiguousarray(a, dtype=np.float64)
    b = np.ascontiguousarray(b, dtype=np.float64)
    ia, ib = a.view(np.int64), b.view(np.int64)
    low = np.int64(-0x8000000000000000)
    ia = np.where(ia < 0, low - ia, ia)  # doubles in order as integers (-0 and +0 both 0)
    ib = np.where(ib < 0, low - ib, ib)
    d = np.abs(ia - ib)
    both_nan = np.isnan(a) & np.isnan(b)
    one_nan = np.isnan(a) ^ np.isnan(b)
    return np.where(both_nan, 0, np.where(one_nan, np.iinfo(np.int64).max, d))


@njit
def libm_into(kind: int, y: np.ndarray, x: np.ndarray, out: np.ndarray) -> None:
    """out = math.sin(x) (kind 0), math.cos(x) (1), math.asin(x) (2), math.atan2(y, x) (3):
    the scalar libm numba calls."""
    for i in range(x.shape[0]):
        if kind == 0:
            out[i] = math.sin(x[i])
        elif kind == 1:
            out[i] = math.cos(x[i])
        elif kind == 2:
            out[i] = math.asin(x[i])
        else:
            out[i] = math.atan2(y[i], x[i])


def arguments(kind: str, n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """(y, x) test arguments: sin/cos uniform on |x| <= 4 (a third), 1e3 (a third) and the whole
    domain SINCOS_MAX (a third, the large ones); asin uniform on [-1, 1] with a tenth near +-1;
    atan2 normal times 10^U(-20, 20), both signs and a tenth with an exact zero or an equal
    magnitude."""
    from ..._trig import SINCOS_MAX

    if kind in ("sin", "cos"):
        k = n // 3
        x = np.concatenate([rng.uniform(-4.0, 4.0, k), rng.uniform(-1e3, 1e3, k),
                            rng.uniform(-SINCOS_MAX, SINCOS_MAX, n - 2 * k)])
        return np.zeros(n), x
    if kind == "asin":
        x = rng.uniform(-1.0, 1.0, n)
        x[: n // 10] = np.sign(x[: n // 10]) * (1.0 - rng.uniform(0.0, 1e-6, n // 10))
        return np.zeros(n), x
    y = rng.standard_normal(n) * 10.0 ** rng.uniform(-20, 20, n)
    x = rng.standard_normal(n) * 10.0 ** rng.uniform(-20, 20, n)
    m = n // 20
    y[:m] = 0.0 * np.sign(rng.standard_normal(m))
    x[m : 2 * m] = np.abs(y[m : 2 * m]) * np.sign(rng.standard_normal(m))
    return y, x


def max_ulps(kind: str, n: int, seed: int = 0) -> int:
    """The largest ulp distance of :mod:`.trig`'s ``kind`` from libm over n random arguments."""
    from ... import _trig as trig

    y, x = arguments(kind, n, np.random.default_rng(seed))
    ours, ref = np.empty(n), np.empty(n)
    code = ("sin", "cos", "asin", "atan2").index(kind)
    libm_into(code, y, x, ref)
    if kind == "sin":
        trig.sin_into(x, ours)
    elif kind == "cos":
        trig.cos_into(x, ours)
    elif kind == "asin":
        trig.asin_into(x, ours)
    else:
        trig.atan2_into(y, x, ours)
    return int(ulp_distance(ours, ref).max())
