"""Reading the plant's state: one compiled accessor per quantity, its frame in its name.

Controllers, disturbances and the simulator's monitors read the 12-state Euler state
``s`` (:mod:`quadlaw.plant.conventions`; on the SO(3) plant its Euler view) through these
functions, never by raw index, so the layout is written in one place:

* ``position_W(s)`` -> (x, y, z): position of the body origin in the world frame, m;
* ``velocity_W(s)`` -> (xd, yd, zd): its velocity in the world frame, m/s;
* ``euler(s)`` -> (phi, theta, psi): Z-X-Y Euler angles of R_WB, rad;
* ``euler_rate(s)`` -> (phid, thetad, psid): their time derivatives, rad/s (not body rates);
* ``euler_trig(s)`` -> (cos phi, sin phi, cos theta, sin theta, cos psi, sin psi), computed
  once and shared where one state is read more than once;
* ``R_WB_into(s, R_WB)`` / ``R_WB_trig_into(trig, R_WB)``: the body-to-world rotation (3, 3),
  eq. (1) corrected (E1-E2);
  ``R_WB_columns(trig)`` -> (b1, b2, b3), the body axes in the world frame;
* ``w_B(s)`` / ``w_B_trig(s, trig)`` -> (p, q, r): the body rates w_WB_B = R_omega eta_dot,
  eq. (3), rad/s;
* ``coordinate(s, index)``: one entry by its conventions index (a kind whose parameter
  names a state variable, as the state-dependent sinusoid does).

Every accessor returns floats or tuples of floats (no array is allocated), is compiled with
``inline="always"`` (numba inlines it into its caller) and computes exactly what the indexed
code computed: the same operations in the same order, so every result is unchanged bit for
bit. From Python they take a (12,) float array.
"""

from __future__ import annotations

import numpy as np

from .._jit import njit_inline
from .._trig import sincos_call
from .conventions import PHI, PHID, PSI, PSID, THETA, THETAD, XD, YD, ZD, X, Y, Z
from .model import _body_rates_cs, _rotation_columns_cs, _rotation_cs_into, _thrust_axis_cs

Vec3 = tuple[float, float, float]
Trig = tuple[float, float, float, float, float, float]


@njit_inline
def position_W(s: np.ndarray) -> Vec3:
    """(x, y, z) m: the position of the body origin in the world frame W (z up)."""
    return s[X], s[Y], s[Z]


@njit_inline
def velocity_W(s: np.ndarray) -> Vec3:
    """(xd, yd, zd) m/s: the velocity of the body origin in W, expressed in W."""
    return s[XD], s[YD], s[ZD]


@njit_inline
def euler(s: np.ndarray) -> Vec3:
    """(phi, theta, psi) rad: the Z-X-Y Euler angles of R_WB = Rz(psi) Rx(phi) Ry(theta)."""
    return s[PHI], s[THETA], s[PSI]


@njit_inline
def euler_rate(s: np.ndarray) -> Vec3:
    """(phid, thetad, psid) rad/s: the Euler-angle rates (not body rates; see :func:`w_B`)."""
    return s[PHID], s[THETAD], s[PSID]


@njit_inline
def euler_trig(s: np.ndarray) -> Trig:
    """(cos phi, sin phi, cos theta, sin theta, cos psi, sin psi) of the state's Euler angles."""
    phi, theta, psi = euler(s)
    sf, cf = sincos_call(phi)
    st, ct = sincos_call(theta)
    sp, cp = sincos_call(psi)
    return cf, sf, ct, st, cp, sp


@njit_inline
def R_WB_columns(trig: Trig) -> tuple[Vec3, Vec3, Vec3]:
    """(b1, b2, b3): the columns of R_WB, the body axes in W, from :func:`euler_trig`;
    b3 = R_WB e3 is the thrust axis (eq. 1 corrected, E1-E2)."""
    cf, sf, ct, st, cp, sp = trig
    return _rotation_columns_cs(cf, sf, ct, st, cp, sp)


@njit_inline
def R_WB_trig_into(trig: Trig, R_WB: np.ndarray) -> None:
    """Fill ``R_WB`` (3, 3) with the body-to-world rotation from :func:`euler_trig`."""
    cf, sf, ct, st, cp, sp = trig
    _rotation_cs_into(cf, sf, ct, st, cp, sp, R_WB)


@njit_inline
def R_WB_into(s: np.ndarray, R_WB: np.ndarray) -> None:
    """Fill ``R_WB`` (3, 3) with the body-to-world rotation of the state: v_W = R_WB v_B."""
    R_WB_trig_into(euler_trig(s), R_WB)


@njit_inline
def thrust_axis_W(s: np.ndarray) -> Vec3:
    """b3 = R_WB e3: the body z axis (the thrust's direction) in world axes, of the state."""
    cf, sf, ct, st, cp, sp = euler_trig(s)
    return _thrust_axis_cs(cf, sf, ct, st, cp, sp)


@njit_inline
def w_B_trig(s: np.ndarray, trig: Trig) -> Vec3:
    """(p, q, r) rad/s: the body rates w_WB_B = R_omega(phi, theta) eta_dot, eq. (3), with the
    state's :func:`euler_trig` given."""
    phid, thetad, psid = euler_rate(s)
    return _body_rates_cs(trig[0], trig[1], trig[2], trig[3], phid, thetad, psid)


@njit_inline
def w_B(s: np.ndarray) -> Vec3:
    """(p, q, r) rad/s: the body rates w_WB_B = R_omega(phi, theta) eta_dot, eq. (3)."""
    phi, theta, _ = euler(s)
    phid, thetad, psid = euler_rate(s)
    sf, cf = sincos_call(phi)
    st, ct = sincos_call(theta)
    return _body_rates_cs(cf, sf, ct, st, phid, thetad, psid)


@njit_inline
def coordinate(s: np.ndarray, index: int) -> float:
    """The state's entry ``index`` (0-11, :data:`quadlaw.plant.conventions.STATE_NAMES`)."""
    return s[index]


__all__ = [
    "R_WB_columns",
    "R_WB_into",
    "R_WB_trig_into",
    "coordinate",
    "euler",
    "euler_rate",
    "euler_trig",
    "position_W",
    "velocity_W",
    "w_B",
    "w_B_trig",
]
