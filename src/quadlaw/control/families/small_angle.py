"""The conventional cascade designed on the small-angle linearized model (the paper's PID):
the attitude and torque maps of the ``small-angle`` cascade family (the cascade itself, with
its integral action, is ``cascade.py``)."""

from __future__ import annotations

import numpy as np

from ..._jit import njit_borrow
from .._jets import Jet, jadd, jcos_sin, jmul, jsub

CODE = 1
"""Family code of the small-angle cascade."""


@njit_borrow
def small_angle_attitude_cs(ux: float, uy: float, uz: float, cp: float, sp: float, m: float, g: float):
    """The linearized-model attitude map, with (cp, sp) = (cos psi_c, sin psi_c):
    phi = (ux sp - uy cp)/g, theta = (ux cp + uy sp)/g, T = m (g + uz)."""
    return (ux * sp - uy * cp) / g, (ux * cp + uy * sp) / g, m * (g + uz)


@njit_borrow
def attitude_rates(ux: Jet, uy: Jet, psi_c: Jet, yaw: tuple[float, float], g: float):
    """(phid, phidd, thetad, thetadd) of the small-angle map applied to an acceleration jet;
    yaw is (cos, sin) of psi_c's value."""
    cp, sp = jcos_sin(yaw[0], yaw[1], psi_c)
    y = jsub(jmul(ux, sp), jmul(uy, cp))
    a1 = jadd(jmul(ux, cp), jmul(uy, sp))
    return y[1] / g, y[2] / g, a1[1] / g, a1[2] / g


@njit_borrow
def torque_into(up: float, ut: float, us: float, J: np.ndarray, out: np.ndarray, k: int) -> None:
    """tau_B = J u_eta written to out[k:k+3] (R_omega = I, no Coriolis term); J row-major (9,)."""
    out[k] = J[0] * up + J[1] * ut + J[2] * us
    out[k + 1] = J[3] * up + J[4] * ut + J[5] * us
    out[k + 2] = J[6] * up + J[7] * ut + J[8] * us
