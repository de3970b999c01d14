"""Second-order jets: a quantity together with its first two time derivatives.

A jet is a tuple ``(v, d, dd)`` of floats: the value and its first and second derivatives.
The functions below carry jets through the operations of the position chain (outer laws,
explicit limits, the eq. (10) attitude map), so that the commanded attitude's derivatives
come out exactly (chain rule) instead of from finite differences. Where a function is only
piecewise smooth (``sat``, ``abs``) the jet is that of the piece the value lies on.
"""

from __future__ import annotations

import math

from .._jit import njit_borrow

Jet = tuple[float, float, float]


@njit_borrow
def jadd(a: Jet, b: Jet) -> Jet:
    return a[0] + b[0], a[1] + b[1], a[2] + b[2]


@njit_borrow
def jsub(a: Jet, b: Jet) -> Jet:
    return a[0] - b[0], a[1] - b[1], a[2] - b[2]


@njit_borrow
def jscale(c: float, a: Jet) -> Jet:
    """c a for a constant c."""
    return c * a[0], c * a[1], c * a[2]


@njit_borrow
def jmul(a: Jet, b: Jet) -> Jet:
    """a b (Leibniz rule)."""
    return a[0] * b[0], a[1] * b[0] + a[0] * b[1], a[2] * b[0] + 2.0 * a[1] * b[1] + a[0] * b[2]


@njit_borrow
def jdiv(a: Jet, b: Jet) -> Jet:
    """a / b, from a = q b differentiated twice."""
    ib = 1.0 / b[0]
    q0 = a[0] * ib
    q1 = (a[1] - q0 * b[1]) * ib
    q2 = (a[2] - 2.0 * q1 * b[1] - q0 * b[2]) * ib
    return q0, q1, q2


@njit_borrow
def jsqrt(a: Jet) -> Jet:
    """sqrt(a) for a > 0, from r^2 = a differentiated twice."""
    r0 = math.sqrt(a[0])
    i2r = 0.5 / r0
    r1 = a[1] * i2r
    r2 = (a[2] - 2.0 * r1 * r1) * i2r
    return r0, r1, r2


@njit_borrow
def jatan2_rates(y: Jet, x: Jet) -> tuple[float, float]:
    """First and second derivatives of atan2(y, x) (the value itself is not needed).

    theta' = (x y' - y x') / rho and theta'' = (x y'' - y x'') / rho - (x y' - y x') rho' / rho^2
    with rho = x^2 + y^2.
    """
    irho = 1.0 / (x[0] * x[0] + y[0] * y[0])
    d1 = (x[0] * y[1] - y[0] * x[1]) * irho
    rho1 = 2.0 * (x[0] * x[1] + y[0] * y[1])
    return d1, ((x[0] * y[2] - y[0] * x[2]) - d1 * rho1) * irho


@njit_borrow
def jcos_sin(c: float, s: float, a: Jet) -> tuple[Jet, Jet]:
    """(cos a, sin a) as jets, given c = cos(a[0]) and s = sin(a[0])."""
    d1sq = a[1] * a[1]
    return (c, -s * a[1], -s * a[2] - c * d1sq), (s, c * a[1], c * a[2] - s * d1sq)


@njit_borrow
def jsat(a: Jet) -> Jet:
    """clip(a, -1, 1): a inside the band, a constant outside."""
    if a[0] > 1.0:
        return 1.0, 0.0, 0.0
    if a[0] < -1.0:
        return -1.0, 0.0, 0.0
    return a


@njit_borrow
def jabs(a: Jet) -> Jet:
    """|a| (the jet of +a or -a, by the sign of the value)."""
    if a[0] < 0.0:
        return -a[0], -a[1], -a[2]
    return a
