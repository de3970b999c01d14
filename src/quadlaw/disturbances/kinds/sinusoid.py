"""Sinusoid in time on one channel: ``out[channel] += A sin(2 pi f t + phase)`` for t >= t_on."""

from __future__ import annotations

import math

import numpy as np

from ..._jit import njit_borrow
from ..._trig import sin_call
from ...layout import Field, Layout
from .base import KINDS, Kind

CODE = 3
PARAMS = Layout(
    "sinusoid",
    [
        Field("channel", 1, "", "channel index 0-5 (x y z phi theta psi)"),
        Field("amplitude", 1, "channel units", "A"),
        Field("frequency", 1, "Hz", "f"),
        Field("phase", 1, "rad", "phase"),
        Field("t_on", 1, "s", "switch-on time (zero before)"),
    ],
)
CHANNEL, AMPLITUDE, FREQUENCY, PHASE, T_ON = (PARAMS.offset(n) for n in PARAMS.names)


@njit_borrow
def add_into(prm: np.ndarray, o: int, t: float, s: np.ndarray, p: np.ndarray, out: np.ndarray,
             ws: np.ndarray, R_WB: np.ndarray) -> None:
    if t >= prm[o + T_ON]:
        out[int(prm[o + CHANNEL])] += prm[o + AMPLITUDE] * sin_call(
            2.0 * math.pi * prm[o + FREQUENCY] * t + prm[o + PHASE]
        )


KIND = KINDS.register(Kind(CODE, "sinusoid", PARAMS, add_into, summary="sinusoid in time on one channel"))
