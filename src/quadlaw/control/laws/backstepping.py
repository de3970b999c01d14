"""Backstepping with Lyapunov redesign, eqs. (20)-(26) with errata E9-E11, generalized with c.

zeta = e2 + c e1, eta = Delta + eta_o,
u = s_d'' - (1 + c kappa) e1 - (c + kappa) e2 - eta sat(eta zeta / eps)   (c = 1: the paper).
"""

from __future__ import annotations

import numpy as np

from ..._jit import njit_borrow
from ...layout import Field, Layout
from .._jets import Jet, jadd, jsat, jscale, jsub
from .base import LAWS, OuterLaw, sat

PARAMS = Layout(
    "backstepping",
    [
        Field("c", 1, "1/s", "first-step gain: zeta = e2 + c e1"),
        Field("kappa", 1, "1/s", "second-step gain on zeta"),
        Field("Delta", 1, "channel accel.", "assumed disturbance bound"),
        Field("eta_o", 1, "channel accel.", "margin over Delta"),
        Field("eps", 1, "channel accel.^2 s", "boundary layer of the robust term"),
    ],
)
C, KAPPA, DELTA, ETA_O, EPS = (PARAMS.offset(n) for n in PARAMS.names)


@njit_borrow
def value(gains: np.ndarray, k: int, e1: float, e2: float, sdd_d: float) -> float:
    c, kappa, eta = gains[k + C], gains[k + KAPPA], gains[k + DELTA] + gains[k + ETA_O]
    zeta = e2 + c * e1
    return sdd_d - (1.0 + c * kappa) * e1 - (c + kappa) * e2 - eta * sat(eta * zeta / gains[k + EPS])


@njit_borrow
def jet(gains: np.ndarray, k: int, e1: Jet, e2: Jet, sdd_d: Jet) -> Jet:
    c, kappa, eta = gains[k + C], gains[k + KAPPA], gains[k + DELTA] + gains[k + ETA_O]
    zeta = jadd(e2, jscale(c, e1))
    lin = jsub(jsub(sdd_d, jscale(1.0 + c * kappa, e1)), jscale(c + kappa, e2))
    return jsub(lin, jscale(eta, jsat(jscale(eta / gains[k + EPS], zeta))))


LAW = LAWS.register(
    OuterLaw(1, "backstepping", PARAMS, value, jet, "backstepping + Lyapunov redesign, eqs. (20)-(26), E9-E11")
)
