"""Exact feedback linearization, eqs. (10)-(11): the attitude and torque maps of the ``fl``
cascade family (the cascade itself, shared with the small-angle family, is ``cascade.py``).

* eq. (10) corrected (E6-E8), atan2 form: the thrust and attitude that give a commanded world
  acceleration u exactly;
* eq. (11): the body torque that gives commanded Euler-angle accelerations exactly.
"""

from __future__ import annotations

import math

import numpy as np

from ..._jit import njit_borrow, njit_hot
from ..._trig import atan2_call, sincos_call
from ...plant.kinematics import euler_rate, euler_trig, w_B_trig
from ...plant.model import _euler_rate_bias_cs
from .._jets import Jet, jadd, jatan2_rates, jcos_sin, jmul, jsqrt, jsub

CODE = 0
"""Family code of the exact feedback-linearization cascade."""

ABLATE_BITS = {"A": 1, "R_w": 2, "coriolis": 4}
"""Terms of eq. (11) an ablated law drops (Remark 1): A (the Euler-rate bias, A = 0),
R_w (the Euler-to-body map, R_w = I) and coriolis (the gyroscopic term w_B x J w_B)."""


@njit_borrow
def invert_thrust_attitude(ux: float, uy: float, uz: float, psi_c: float, m: float, g: float):
    """eq. (10) corrected (E6-E8), atan2 form: (phi_c, theta_c, T_c) with R_WB(phi_c, theta_c,
    psi_c) e3 T_c / m - g e3 = u exactly. a_z = u_z + g <= 0 is clamped to a tiny positive value
    (the explicit limits keep it >= 0.1 g in the controllers); never NaN.
    """
    sp, cp = sincos_call(psi_c)
    return invert_thrust_attitude_cs(ux, uy, uz, cp, sp, m, g)


@njit_hot
def invert_thrust_attitude_cs(ux: float, uy: float, uz: float, cp: float, sp: float, m: float, g: float):
    """:func:`invert_thrust_attitude` with (cos psi_c, sin psi_c) given."""
    az = uz + g
    if not az > 1e-9 * g:
        az = 1e-9 * g
    y = ux * sp - uy * cp
    a1 = ux * cp + uy * sp
    phi = atan2_call(y, az)
    # theta's denominator a_z cos(phi) + y sin(phi) is sqrt(y^2 + a_z^2) (errata section 4)
    rho = math.sqrt(y * y + az * az)
    theta = atan2_call(a1, rho)
    T = m * math.sqrt(a1 * a1 + rho * rho)
    return phi, theta, T


@njit_hot
def attitude_rates(ux: Jet, uy: Jet, uz: Jet, psi_c: Jet, yaw: tuple[float, float], g: float):
    """(phid, phidd, thetad, thetadd) of eq. (10)'s attitude map applied to an acceleration
    jet; yaw is (cos, sin) of psi_c's value."""
    cp, sp = jcos_sin(yaw[0], yaw[1], psi_c)
    y = jsub(jmul(ux, sp), jmul(uy, cp))
    a1 = jadd(jmul(ux, cp), jmul(uy, sp))
    az = (uz[0] + g, uz[1], uz[2])
    if not az[0] > 1e-9 * g:
        az = (1e-9 * g, 0.0, 0.0)
    phid, phidd = jatan2_rates(y, az)
    rho = jsqrt(jadd(jmul(y, y), jmul(az, az)))
    thetad, thetadd = jatan2_rates(a1, rho)
    return phid, phidd, thetad, thetadd


@njit_borrow
def invert_torque(s: np.ndarray, up: float, ut: float, us: float, J: np.ndarray, out: np.ndarray, k: int):
    """eq. (11): tau_B = w_B x J w_B + J (A + R_omega u_eta), written to out[k:k+3] (N m).

    J is the controller's nominal inertia, row-major (9,).
    """
    invert_torque_cs(s, euler_trig(s), up, ut, us, J, out, k)


@njit_hot
def invert_torque_cs(
    s: np.ndarray, trig: tuple[float, float, float, float, float, float], up: float, ut: float, us: float,
    J: np.ndarray, out: np.ndarray, k: int,
):
    """eq. (11) with the state's :func:`quadlaw.plant.kinematics.euler_trig` given."""
    cf, sf, ct, st = trig[0], trig[1], trig[2], trig[3]
    wBx, wBy, wBz = w_B_trig(s, trig)
    phid, thetad, psid = euler_rate(s)
    hx = J[0] * wBx + J[1] * wBy + J[2] * wBz
    hy = J[3] * wBx + J[4] * wBy + J[5] * wBz
    hz = J[6] * wBx + J[7] * wBy + J[8] * wBz
    a0, a1, a2 = _euler_rate_bias_cs(cf, sf, ct, st, phid, thetad, psid)
    v0 = a0 + ct * up - st * cf * us
    v1 = a1 + ut + sf * us
    v2 = a2 + st * up + cf * ct * us
    out[k] = (wBy * hz - wBz * hy) + J[0] * v0 + J[1] * v1 + J[2] * v2
    out[k + 1] = (wBz * hx - wBx * hz) + J[3] * v0 + J[4] * v1 + J[5] * v2
    out[k + 2] = (wBx * hy - wBy * hx) + J[6] * v0 + J[7] * v1 + J[8] * v2


@njit_hot
def invert_torque_ablated_cs(
    s: np.ndarray, trig: tuple[float, float, float, float, float, float], up: float, ut: float, us: float,
    J: np.ndarray, out: np.ndarray, k: int, ablate: int,
):
    """eq. (11) with the terms named by the bits ``ablate`` (:data:`ABLATE_BITS`) removed."""
    cf, sf, ct, st = trig[0], trig[1], trig[2], trig[3]
    wBx, wBy, wBz = w_B_trig(s, trig)
    phid, thetad, psid = euler_rate(s)
    a0, a1, a2 = _euler_rate_bias_cs(cf, sf, ct, st, phid, thetad, psid)
    if ablate & 1:
        a0 = a1 = a2 = 0.0
    if ablate & 2:
        v0, v1, v2 = a0 + up, a1 + ut, a2 + us
    else:
        v0 = a0 + ct * up - st * cf * us
        v1 = a1 + ut + sf * us
        v2 = a2 + st * up + cf * ct * us
    cx = cy = cz = 0.0
    if not ablate & 4:
        hx = J[0] * wBx + J[1] * wBy + J[2] * wBz
        hy = J[3] * wBx + J[4] * wBy + J[5] * wBz
        hz = J[6] * wBx + J[7] * wBy + J[8] * wBz
        cx, cy, cz = wBy * hz - wBz * hy, wBz * hx - wBx * hz, wBx * hy - wBy * hx
    out[k] = cx + J[0] * v0 + J[1] * v1 + J[2] * v2
    out[k + 1] = cy + J[3] * v0 + J[4] * v1 + J[5] * v2
    out[k + 2] = cz + J[6] * v0 + J[7] * v1 + J[8] * v2
