"""PD outer law, eqs. (13)-(15): u = s_d'' - kp e1 - kv e2."""

from __future__ import annotations

import numpy as np

from ..._jit import njit_borrow
from ...layout import Field, Layout
from .._jets import Jet, jscale, jsub
from .base import LAWS, OuterLaw

PARAMS = Layout(
    "pd",
    [
        Field("kp", 1, "1/s^2", "error gain (omega^2)"),
        Field("kv", 1, "1/s", "error-rate gain (2 zeta omega)"),
    ],
)
KP, KV = PARAMS.offset("kp"), PARAMS.offset("kv")


@njit_borrow
def value(gains: np.ndarray, k: int, e1: float, e2: float, sdd_d: float) -> float:
    return sdd_d - gains[k + KP] * e1 - gains[k + KV] * e2


@njit_borrow
def jet(gains: np.ndarray, k: int, e1: Jet, e2: Jet, sdd_d: Jet) -> Jet:
    return jsub(jsub(sdd_d, jscale(gains[k + KP], e1)), jscale(gains[k + KV], e2))


LAW = LAWS.register(OuterLaw(0, "pd", PARAMS, value, jet, "PD with feedforward, eqs. (13)-(15)"))
