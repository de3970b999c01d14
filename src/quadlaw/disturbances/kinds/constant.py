"""Constant delta on the six channels: ``out += delta``."""

from __future__ import annotations

import numpy as np

from ..._jit import njit_borrow
from ...layout import Field, Layout
from .base import KINDS, Kind

CODE = 1
PARAMS = Layout("constant", [Field("delta", 6, "m/s^2, rad/s^2", "added to x'' y'' z'' phi'' theta'' psi''")])
DELTA = PARAMS.offset("delta")


@njit_borrow
def add_into(prm: np.ndarray, o: int, t: float, s: np.ndarray, p: np.ndarray, out: np.ndarray,
             ws: np.ndarray, R_WB: np.ndarray) -> None:
    for c in range(6):
        out[c] += prm[o + DELTA + c]


KIND = KINDS.register(Kind(CODE, "constant", PARAMS, add_into, summary="constant delta"))
