"""Delta on the six channels switched on at t_on: ``out += delta`` for t >= t_on."""

from __future__ import annotations

import numpy as np

from ..._jit import njit_borrow
from ...layout import Field, Layout
from .base import KINDS, Kind

CODE = 2
PARAMS = Layout(
    "step",
    [
        Field("t_on", 1, "s", "switch-on time (zero before)"),
        Field("delta", 6, "m/s^2, rad/s^2", "added to x'' y'' z'' phi'' theta'' psi''"),
    ],
)
T_ON, DELTA = PARAMS.offset("t_on"), PARAMS.offset("delta")


@njit_borrow
def add_into(prm: np.ndarray, o: int, t: float, s: np.ndarray, p: np.ndarray, out: np.ndarray,
             ws: np.ndarray, R_WB: np.ndarray) -> None:
    if t >= prm[o + T_ON]:
        for c in range(6):
            out[c] += prm[o + DELTA + c]


KIND = KINDS.register(Kind(CODE, "step", PARAMS, add_into, summary="delta switched on at t_on"))
