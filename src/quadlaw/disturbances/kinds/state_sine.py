"""State-dependent sinusoid on one channel: ``out[channel] += A sin(k state[index] + phase)``;
the paper's figure 7 disturbance is ``z'' += sin(x)``."""

from __future__ import annotations

import numpy as np

from ..._jit import njit_borrow
from ..._trig import sin_call
from ...layout import Field, Layout
from ...plant.kinematics import coordinate
from .base import KINDS, Kind

CODE = 4
PARAMS = Layout(
    "state-sine",
    [
        Field("channel", 1, "", "channel index 0-5 (x y z phi theta psi)"),
        Field("index", 1, "", "state index 0-11 of the variable"),
        Field("amplitude", 1, "channel units", "A"),
        Field("wavenumber", 1, "1/state units", "k"),
        Field("phase", 1, "rad", "phase"),
    ],
)
CHANNEL, INDEX, AMPLITUDE, WAVENUMBER, PHASE = (PARAMS.offset(n) for n in PARAMS.names)


@njit_borrow
def add_into(prm: np.ndarray, o: int, t: float, s: np.ndarray, p: np.ndarray, out: np.ndarray,
             ws: np.ndarray, R_WB: np.ndarray) -> None:
    out[int(prm[o + CHANNEL])] += prm[o + AMPLITUDE] * sin_call(
        prm[o + WAVENUMBER] * coordinate(s, int(prm[o + INDEX])) + prm[o + PHASE]
    )


KIND = KINDS.register(Kind(CODE, "state-sine", PARAMS, add_into, summary="state-dependent sinusoid on one channel"))
