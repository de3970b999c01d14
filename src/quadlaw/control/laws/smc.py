"""Sliding-mode outer laws on S = alpha e1 + e2, with boundary layer eps.

* ``smc``, eqs. (27)-(30) with erratum E12, as printed (no feedforward):
  beta = |alpha e2 - s_d''| + Delta + beta_o, u = -beta sat(S / eps);
* ``smc-eq``, with the equivalent-control term (errata section 3, Slotine & Li ch. 7):
  u = s_d'' - alpha e2 - (Delta + beta_o) sat(S / eps).

Both read the same parameters.
"""

from __future__ import annotations

import numpy as np

from ..._jit import njit_borrow
from ...layout import Field, Layout
from .._jets import Jet, jabs, jadd, jmul, jsat, jscale, jsub
from .base import LAWS, OuterLaw, sat

PARAMS = Layout(
    "sliding mode",
    [
        Field("alpha", 1, "1/s", "surface pole: S = alpha e1 + e2"),
        Field("Delta", 1, "channel accel.", "assumed disturbance bound"),
        Field("beta_o", 1, "channel accel.", "margin over Delta (reaching rate)"),
        Field("eps", 1, "channel rate", "boundary layer on S"),
    ],
)
ALPHA, DELTA, BETA_O, EPS = (PARAMS.offset(n) for n in PARAMS.names)


@njit_borrow
def value(gains: np.ndarray, k: int, e1: float, e2: float, sdd_d: float) -> float:
    alpha = gains[k + ALPHA]
    S = alpha * e1 + e2
    beta = abs(alpha * e2 - sdd_d) + gains[k + DELTA] + gains[k + BETA_O]
    return -beta * sat(S / gains[k + EPS])


@njit_borrow
def jet(gains: np.ndarray, k: int, e1: Jet, e2: Jet, sdd_d: Jet) -> Jet:
    alpha = gains[k + ALPHA]
    S = jadd(jscale(alpha, e1), e2)
    sat_s = jsat(jscale(1.0 / gains[k + EPS], S))
    b = jabs(jsub(jscale(alpha, e2), sdd_d))
    beta = (b[0] + gains[k + DELTA] + gains[k + BETA_O], b[1], b[2])
    return jscale(-1.0, jmul(beta, sat_s))


@njit_borrow
def value_eq(gains: np.ndarray, k: int, e1: float, e2: float, sdd_d: float) -> float:
    alpha = gains[k + ALPHA]
    S = alpha * e1 + e2
    return sdd_d - alpha * e2 - (gains[k + DELTA] + gains[k + BETA_O]) * sat(S / gains[k + EPS])


@njit_borrow
def jet_eq(gains: np.ndarray, k: int, e1: Jet, e2: Jet, sdd_d: Jet) -> Jet:
    alpha = gains[k + ALPHA]
    S = jadd(jscale(alpha, e1), e2)
    sat_s = jsat(jscale(1.0 / gains[k + EPS], S))
    return jsub(jsub(sdd_d, jscale(alpha, e2)), jscale(gains[k + DELTA] + gains[k + BETA_O], sat_s))


LAW = LAWS.register(OuterLaw(2, "smc", PARAMS, value, jet, "sliding mode as printed, eqs. (27)-(30), E12"))
LAW_EQ = LAWS.register(OuterLaw(3, "smc-eq", PARAMS, value_eq, jet_eq, "sliding mode with equivalent control"))
