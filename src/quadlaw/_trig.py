"""Branch-free sin, cos, asin and atan2 that LLVM vectorizes across lanes.

numba calls the scalar libm for ``math.sin`` and friends, and the PyPI llvmlite has no SVML,
so a loop over vehicles that calls them stays scalar. These are fdlibm's (FreeBSD msun)
algorithms with every branch replaced by a blend (both sides computed, one selected), so that
a loop over 8 lanes compiles to 512-bit (AVX-512) or 256-bit instructions:

* :func:`sincos`: Cody-Waite reduction by pi/2 in three 33-bit parts (``e_rem_pio2.c``'s
  medium case, always with all three refinements), then the minimax polynomials of
  ``k_sin.c`` and ``k_cos.c`` on [-pi/4, pi/4] and the quadrant chosen by blends;
* :func:`asin`: ``e_asin.c``, both of its ranges computed and blended; the high part of the
  square root is cut by a Veltkamp split instead of clearing its low word (both make ``w * w``
  exact);
* :func:`atan`, :func:`atan2`: ``s_atan.c``'s five argument ranges as one division of blended
  numerator and denominator, ``e_atan2.c``'s quadrants and signed zeros by blends.

Within 1 ulp of ``math.*`` on this machine for finite arguments (``tests/test_vector_trig.py``
checks 2 ulp on 10^5 arguments, ``benchmarks/vector_trig.py`` on 10^7). Domain of
:func:`sincos`: |x| <= SINCOS_MAX (2^19 pi/2, about 8.2e5 rad); beyond it (and for inf or nan)
both results are nan, so a lane never continues with a wrong value: the simulator's monitor
reports such a vehicle as diverged (non-finite). Every function compiles with numba's
``error_model="numpy"`` and without fastmath: reassociation would undo the compensated
reduction.
"""

from __future__ import annotations

import math

import numpy as np

from ._blend import blend
from ._jit import njit, njit_borrow, njit_inline

SINCOS_MAX = 2.0**19 * (math.pi / 2.0)
"""Largest |x| (rad) for which :func:`sincos` is accurate; nan beyond."""

# e_rem_pio2.c: pi/2 in three 33-bit parts (n * part is exact for |n| < 2^20) and their tails
_INVPIO2 = 6.36619772367581382433e-01
_PIO2_1 = 1.57079632673412561417e00
_PIO2_2 = 6.07710050630396597660e-11
_PIO2_2T = 2.02226624879595063154e-21
_PIO2_3 = 2.02226624871116645580e-21
_PIO2_3T = 8.47842766036889956997e-32
_ROUND = 6755399441055744.0  # 1.5 * 2^52: x + _ROUND - _ROUND rounds x to an integer

# k_sin.c
_S1, _S2, _S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
_S4, _S5, _S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
# k_cos.c
_C1, _C2, _C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
_C4, _C5, _C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11


@njit_inline
def _reduce_pio2(x: float) -> tuple[float, float, float]:
    """x = n pi/2 + (y0 + y1), |y0 + y1| <= pi/4 (double-double remainder); the quadrant n mod 4
    as a float in {0, 1, 2, 3} (0 where |n| >= 2^30, and for nan). A float, not ``int(n) & 3``:
    AVX2 has no packed conversion of doubles to 64-bit integers, so the lane loop's conversion
    was four scalar ones and back (``n - 4 floor(n / 4)`` is exact for these integers)."""
    fn = (x * _INVPIO2 + _ROUND) - _ROUND
    r = x - fn * _PIO2_1
    t = r
    w = fn * _PIO2_2
    r = t - w
    w = fn * _PIO2_2T - ((t - r) - w)
    t = r
    w = fn * _PIO2_3
    r = t - w
    w = fn * _PIO2_3T - ((t - r) - w)
    y0 = r - w
    y1 = (r - y0) - w
    # fn is finite and exact here for |x| <= SINCOS_MAX; outside, the caller blends in nan
    q = blend(abs(fn) < 2.0**30, fn - 4.0 * np.floor(fn * 0.25), 0.0)
    return y0, y1, q


@njit_inline
def _kernel_sin(x: float, y: float) -> float:
    """sin(x + y) on [-pi/4, pi/4], y the tail of x (k_sin.c, iy = 1)."""
    z = x * x
    w = z * z
    r = _S2 + z * (_S3 + z * _S4) + z * w * (_S5 + z * _S6)
    v = z * x
    return x - ((z * (0.5 * y - v * r) - y) - v * _S1)


@njit_inline
def _kernel_cos(x: float, y: float) -> float:
    """cos(x + y) on [-pi/4, pi/4], y the tail of x (k_cos.c)."""
    z = x * x
    w = z * z
    r = z * (_C1 + z * (_C2 + z * _C3)) + w * w * (_C4 + z * (_C5 + z * _C6))
    hz = 0.5 * z
    w = 1.0 - hz
    return w + (((1.0 - w) - hz) + (z * r - x * y))


@njit_inline
def sincos(x: float) -> tuple[float, float]:
    """(sin x, cos x), x in rad, |x| <= SINCOS_MAX (nan beyond, and for inf or nan)."""
    y0, y1, q = _reduce_pio2(x)
    s = _kernel_sin(y0, y1)
    c = _kernel_cos(y0, y1)
    swap = (q == 1.0) | (q == 3.0)  # an odd quadrant
    s1 = blend(swap, c, s)  # sin of the reduced angle's quadrant
    c1 = blend(swap, s, c)
    s1 = blend(q >= 2.0, -s1, s1)  # quadrants 2 and 3
    c1 = blend((q == 1.0) | (q == 2.0), -c1, c1)
    ok = abs(x) <= SINCOS_MAX  # false for nan too
    return blend(ok, s1, math.nan), blend(ok, c1, math.nan)


@njit_inline
def sin(x: float) -> float:
    """sin x (rad), :func:`sincos`'s first result."""
    return sincos(x)[0]


@njit_inline
def cos(x: float) -> float:
    """cos x (rad), :func:`sincos`'s second result."""
    return sincos(x)[1]


# e_asin.c
_PS0, _PS1, _PS2 = 1.66666666666666657415e-01, -3.25565818622400915405e-01, 2.01212532134862925881e-01
_PS3, _PS4, _PS5 = -4.00555345006794114027e-02, 7.91534994289814532176e-04, 3.47933107596021167570e-05
_QS1, _QS2 = -2.40339491173441421878e00, 2.02094576023350569471e00
_QS3, _QS4 = -6.88283971605453293030e-01, 7.70381505559019352791e-02
_PIO2_HI, _PIO2_LO = 1.57079632679489655800e00, 6.12323399573676603587e-17
_PIO4_HI = 7.85398163397448278999e-01


@njit_inline
def _asin_rational(t: float) -> float:
    """e_asin.c's R(t) = p(t) / q(t)."""
    p = t * (_PS0 + t * (_PS1 + t * (_PS2 + t * (_PS3 + t * (_PS4 + t * _PS5)))))
    q = 1.0 + t * (_QS1 + t * (_QS2 + t * (_QS3 + t * _QS4)))
    return p / q


@njit_inline
def asin(x: float) -> float:
    """asin x (rad) for x in [-1, 1] (nan outside)."""
    ax = abs(x)
    # |x| < 0.5: asin x = x + x R(x^2)
    small = x + x * _asin_rational(x * x)
    # |x| >= 0.5: asin |x| = pi/2 - 2 asin(sqrt((1 - |x|) / 2))
    t = (1.0 - ax) * 0.5
    r = _asin_rational(t)
    s = math.sqrt(t)
    near_one = _PIO2_HI - (2.0 * (s + s * r) - _PIO2_LO)
    h = s * 134217729.0  # Veltkamp split: w = s's high 26 bits, so w * w is exact
    w = h - (h - s)
    c = (t - w * w) / (s + w)
    p = 2.0 * s * r - (_PIO2_LO - 2.0 * c)
    q = _PIO4_HI - 2.0 * w
    middle = _PIO4_HI - (p - q)
    big = blend(ax >= 0.975, near_one, middle)
    big = blend(x < 0.0, -big, big)
    return blend(ax < 0.5, small, big)


# s_atan.c
_ATANHI = (4.63647609000806093515e-01, 7.85398163397448278999e-01, 9.82793723247329054082e-01, 1.57079632679489655800e00)
_ATANLO = (2.26987774529616870924e-17, 3.06161699786838301793e-17, 1.39033110312309984516e-17, 6.12323399573676603587e-17)
_ATANHI_0, _ATANHI_1, _ATANHI_2, _ATANHI_3 = _ATANHI
_ATANLO_0, _ATANLO_1, _ATANLO_2, _ATANLO_3 = _ATANLO
_AT0, _AT1, _AT2, _AT3 = 3.33333333333329318027e-01, -1.99999999998764832476e-01, 1.42857142725034663711e-01, -1.11111104054623557880e-01
_AT4, _AT5, _AT6, _AT7 = 9.09088713343650656196e-02, -7.69187620504482999495e-02, 6.66107313738753120669e-02, -5.83357013379057348645e-02
_AT8, _AT9, _AT10 = 4.97687799461593236017e-02, -3.65315727442169155270e-02, 1.62858201153657823623e-02


@njit_inline
def atan(x: float) -> float:
    """atan x (rad): s_atan.c's ranges |x| < 7/16, 11/16, 19/16, 39/16 and beyond, blended."""
    a = abs(x)
    r0 = a < 0.4375
    r1 = a < 0.6875
    r2 = a < 1.1875
    r3 = a < 2.4375
    num = blend(r0, a, blend(r1, 2.0 * a - 1.0, blend(r2, a - 1.0, blend(r3, a - 1.5, -1.0))))
    den = blend(r0, 1.0, blend(r1, 2.0 + a, blend(r2, a + 1.0, blend(r3, 1.0 + 1.5 * a, a))))
    hi = blend(r0, 0.0, blend(r1, _ATANHI_0, blend(r2, _ATANHI_1, blend(r3, _ATANHI_2, _ATANHI_3))))
    lo = blend(r0, 0.0, blend(r1, _ATANLO_0, blend(r2, _ATANLO_1, blend(r3, _ATANLO_2, _ATANLO_3))))
    return _atan_reduced(num / den, hi, lo, x)


@njit_inline
def _atan_reduced(u: float, hi: float, lo: float, x: float) -> float:
    """s_atan.c's polynomial: atan(|x|) = hi + atan(u) (lo: hi's tail), signed as x."""
    z = u * u
    w = z * z
    s1 = z * (_AT0 + w * (_AT2 + w * (_AT4 + w * (_AT6 + w * (_AT8 + w * _AT10)))))
    s2 = w * (_AT1 + w * (_AT3 + w * (_AT5 + w * (_AT7 + w * _AT9))))
    # the first range: hi = lo = 0 and this is u - u (s1 + s2), exactly
    v = hi - ((u * (s1 + s2) - lo) - u)
    return blend(x < 0.0, -v, v)


_PI = 3.1415926535897931160e00
_PI_LO = 1.2246467991473531772e-16


@njit_inline
def atan2(y: float, x: float) -> float:
    """atan2(y, x) (rad) for finite y, x, signed zeros as math.atan2 (e_atan2.c's quadrants)."""
    return _atan2_quadrants(atan(abs(y / x)), y, x)


@njit_inline
def _atan2_quadrants(z: float, y: float, x: float) -> float:
    """atan2(y, x) from z = atan(|y / x|): e_atan2.c's quadrants and signed zeros."""
    z = blend(y == 0.0, 0.0, z)  # 0 / 0: the quadrant alone decides
    neg_x = math.copysign(1.0, x) < 0.0
    neg_y = math.copysign(1.0, y) < 0.0
    zx = blend(neg_x, _PI - (z - _PI_LO), z)
    return blend(neg_y, -zx, zx)


# ------------------------------------------------------------------ scalar code's forms
# The scalar kernel's plant and controllers call these, so that a vehicle flown alone (scalar
# kernel) and in a batch (the vector kernel's lanes) does the same operations to the bit;
# compiled once (not copied into every call site as the inlined forms above are).


_NO_REDUCTION = 0.785
"""|x| (rad) below which :func:`_reduce_pio2` returns (x, +0.0, 0) exactly (x * 2/pi rounds to
quadrant 0 and every refinement subtracts an exact zero): below pi/4 = 0.78539..., with margin."""


@njit_borrow
def _sincos_reduced(x: float) -> tuple[float, float]:
    """:func:`sincos`, compiled once: the rare path of :func:`sincos_scalar`."""
    return sincos(x)


@njit_inline
def sincos_scalar(x: float) -> tuple[float, float]:
    """:func:`sincos` for scalar code, to the bit: for |x| < 0.785 rad (attitude angles, mostly)
    the polynomials of the reduction's exact result (x, +0.0) without the reduction, inlined;
    beyond, a call (the reduction's code is compiled once, not copied into every call site).
    A branch that splits lanes, so not for the vector lanes (``tests/test_vector_trig.py``
    holds the two equal)."""
    if abs(x) < _NO_REDUCTION:
        return _kernel_sin(x, 0.0), _kernel_cos(x, 0.0)
    return _sincos_reduced(x)


@njit_borrow
def sincos_call(x: float) -> tuple[float, float]:
    """:func:`sincos_scalar` as a compiled function: (sin x, cos x)."""
    return sincos_scalar(x)


@njit_borrow
def sin_call(x: float) -> float:
    """:func:`sin` as a compiled function (its scalar form)."""
    return sincos_scalar(x)[0]


@njit_borrow
def asin_call(x: float) -> float:
    """:func:`asin` as a compiled function."""
    return asin(x)


@njit_inline
def _atan_scalar(x: float) -> float:
    """:func:`atan` for scalar code, to the bit: the same operations on the one range that
    |x| falls in, where :func:`atan` computes all five and blends; below 7/16 no division
    (``a / 1.0`` is ``a``). A branch that splits lanes, so not for the vector lanes
    (``tests/test_vector_trig.py`` holds the two equal)."""
    a = abs(x)
    if a < 0.4375:
        u, hi, lo = a, 0.0, 0.0
    elif a < 0.6875:
        u, hi, lo = (2.0 * a - 1.0) / (2.0 + a), _ATANHI_0, _ATANLO_0
    elif a < 1.1875:
        u, hi, lo = (a - 1.0) / (a + 1.0), _ATANHI_1, _ATANLO_1
    elif a < 2.4375:
        u, hi, lo = (a - 1.5) / (1.0 + 1.5 * a), _ATANHI_2, _ATANLO_2
    else:  # and nan, as atan's blends choose
        u, hi, lo = -1.0 / a, _ATANHI_3, _ATANLO_3
    return _atan_reduced(u, hi, lo, x)


@njit_borrow
def atan2_call(y: float, x: float) -> float:
    """:func:`atan2` as a compiled function, for scalar code: its quadrants on
    :func:`_atan_scalar` (the bits of :func:`atan2`)."""
    return _atan2_quadrants(_atan_scalar(abs(y / x)), y, x)


# ------------------------------------------------------------------ block forms (the vector lanes)
# A per-lane branch splits a block of lanes, a per-block one does not: the vector kernel tests
# once whether every angle of a block is below _NO_REDUCTION (:func:`below_reduction`) and then
# runs one lane loop of :func:`sincos_small` or one of :func:`sincos`, the same bits either way.


@njit_inline
def below_reduction(x: float) -> bool:
    """Whether :func:`sincos` of x (rad) is :func:`sincos_small`'s, to the bit: |x| < 0.785
    (False for nan and inf, whose sincos is nan)."""
    return abs(x) < _NO_REDUCTION


@njit_inline
def sincos_small(x: float) -> tuple[float, float]:
    """:func:`sincos` for |x| < 0.785 rad (:func:`below_reduction`), to the bit: the
    polynomials of the reduction's exact result (x, +0.0), with neither the reduction, nor the
    quadrant's blends, nor the nan of the domain (a caller that cannot prove the range gets
    wrong values beyond pi/4, not nan)."""
    return _kernel_sin(x, 0.0), _kernel_cos(x, 0.0)


# ------------------------------------------------------------------ per-block common ranges (vector lanes)
# A lane loop that vectorizes computes every range of atan and asin and blends. When every lane
# of a block lies in the first range, one loop computes that range alone: the same operations
# on the same numbers as the blended form there, so the same bits. The caller tests the block
# (a branch per block, not per lane) and picks the loop.

ATAN_SMALL = 0.4375
"""|y / x| below which :func:`atan2_of` equals :func:`atan2_small_of` (s_atan.c's first range)."""
ASIN_SMALL = 0.5
"""|x| below which :func:`asin` equals :func:`asin_small` (e_asin.c's first range)."""


@njit_inline
def atan2_of(q: float, y: float, x: float) -> float:
    """:func:`atan2` (y, x) given its quotient q = y / x (computed once by the caller)."""
    return _atan2_quadrants(atan(abs(q)), y, x)


@njit_inline
def atan2_small_of(q: float, y: float, x: float) -> float:
    """:func:`atan2_of` for |q| < ATAN_SMALL only (no division: atan's ``a / 1.0`` is ``a``)."""
    a = abs(q)
    return _atan2_quadrants(_atan_reduced(a, 0.0, 0.0, a), y, x)


@njit_inline
def asin_small(x: float) -> float:
    """:func:`asin` for |x| < ASIN_SMALL only: x + x R(x^2)."""
    return x + x * _asin_rational(x * x)


# ------------------------------------------------------------------ array forms (tests, benchmarks)
@njit
def sin_into(x, out) -> None:
    """out[i] = sin(x[i]) (a loop that vectorizes)."""
    for i in range(x.shape[0]):
        out[i] = sincos(x[i])[0]


@njit
def cos_into(x, out) -> None:
    """out[i] = cos(x[i])."""
    for i in range(x.shape[0]):
        out[i] = sincos(x[i])[1]


@njit
def asin_into(x, out) -> None:
    """out[i] = asin(x[i])."""
    for i in range(x.shape[0]):
        out[i] = asin(x[i])


@njit
def atan2_small_into(y, x, out) -> None:
    """out[i] = atan2_small_of(y[i] / x[i], y[i], x[i]) (tests: its bits against atan2)."""
    for i in range(x.shape[0]):
        out[i] = atan2_small_of(y[i] / x[i], y[i], x[i])


@njit
def asin_small_into(x, out) -> None:
    """out[i] = asin_small(x[i])."""
    for i in range(x.shape[0]):
        out[i] = asin_small(x[i])


@njit
def atan2_into(y, x, out) -> None:
    """out[i] = atan2(y[i], x[i])."""
    for i in range(x.shape[0]):
        out[i] = atan2(y[i], x[i])
