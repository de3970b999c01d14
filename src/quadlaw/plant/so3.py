"""The second plant: the rigid body on SO(3) with a unit-quaternion attitude (``plant="so3"``).

The same vehicle as eqs. (1)-(7), written without Euler angles, so it has no singularity:

    p_W' = v_W
    q_WB' = 1/2 q_WB (x) (0, w_B)                      (Hamilton product, scalar first)
    v_W' = R_WB(q) e3 T / m - g e3 + delta_xyz
    w_B' = J^-1 (tau_B - w_B x J w_B) + R_omega(phi, theta) delta_eta

State ``z``, shape (13,): ``[x y z (m), qw qx qy qz, xd yd zd (m/s), p q r (rad/s, body)]``.
The paper's Euler-channel disturbances ``delta_eta`` (rad/s^2 on phi'' theta'' psi'') enter as
the body angular acceleration they cause, ``R_omega delta_eta`` (eq. 3 differentiated with the
rates held), so both plants see the same disturbance.

Controllers keep the paper's Euler model as their nominal model: they read the 12-state Euler
view of ``z`` (:func:`_euler_view_into`: Z-X-Y angles extracted from R_WB, yaw kept continuous,
Euler rates from eq. 3 inverted), which is singular only in what it reports, not in the motion.

The derivative itself needs no trig: R_WB comes from the quaternion, and the Euler-channel
terms' body acceleration ``R_omega delta_eta`` is an input of :func:`_so3_derivative_w_into`
(the loop computes it only when something can disturb those channels). The Euler view is the
one place with trig, through :mod:`quadlaw._trig`'s branch-free forms, written once
(:func:`euler_view`) for the scalar kernel and the vector kernel's lanes alike, so that both
compute the same bits.
"""

from __future__ import annotations

import math

import numpy as np

from .._blend import blend
from .._jit import njit, njit_borrow, njit_inline
from .._trig import asin, atan2, sincos, sincos_call
from ..errors import ParameterError
from .conventions import PHI, PHID, PSI, PSID, THETA, THETAD, X, XD
from .kinematics import euler, position_W, velocity_W, w_B
from .model import _body_rates_cs
from .params import P_G, P_J, P_JINV, P_MASS

Z_SIZE = 13
Z_POSITION, Z_QUATERNION, Z_VELOCITY, Z_BODY_RATE = 0, 3, 7, 10
Z_NAMES = ("x", "y", "z", "qw", "qx", "qy", "qz", "xd", "yd", "zd", "p", "q", "r")


@njit_borrow
def _quaternion_from_euler(phi: float, theta: float, psi: float):
    """q_WB (qw, qx, qy, qz) of R_WB = Rz(psi) Rx(phi) Ry(theta): qz(psi) (x) qx(phi) (x) qy(theta)."""
    cz, sz = math.cos(0.5 * psi), math.sin(0.5 * psi)
    cx, sx = math.cos(0.5 * phi), math.sin(0.5 * phi)
    cy, sy = math.cos(0.5 * theta), math.sin(0.5 * theta)
    # qz (x) qx = (cz cx, cz sx, sz sx, sz cx)
    aw, ax, ay, az = cz * cx, cz * sx, sz * sx, sz * cx
    # (a) (x) qy, qy = (cy, 0, sy, 0)
    return (aw * cy - ay * sy, ax * cy - az * sy, aw * sy + ay * cy, az * cy + ax * sy)


@njit_borrow
def _euler_state_to_z(y: np.ndarray, z: np.ndarray) -> None:
    """The SO(3) state z (13,) of a 12-state Euler state y (the same motion)."""
    p_W, v_W = position_W(y), velocity_W(y)
    for c in range(3):
        z[Z_POSITION + c] = p_W[c]
        z[Z_VELOCITY + c] = v_W[c]
    phi, theta, psi = euler(y)
    qw, qx, qy, qz = _quaternion_from_euler(phi, theta, psi)
    z[3], z[4], z[5], z[6] = qw, qx, qy, qz
    wx, wy, wz = w_B(y)
    z[10], z[11], z[12] = wx, wy, wz


@njit_borrow
def _rotation_q(qw: float, qx: float, qy: float, qz: float):
    """Rows of R_WB for a unit quaternion: ((r00, r01, r02), (r10, ...), (r20, ...))."""
    return (
        (1.0 - 2.0 * (qy * qy + qz * qz), 2.0 * (qx * qy - qw * qz), 2.0 * (qx * qz + qw * qy)),
        (2.0 * (qx * qy + qw * qz), 1.0 - 2.0 * (qx * qx + qz * qz), 2.0 * (qy * qz - qw * qx)),
        (2.0 * (qx * qz - qw * qy), 2.0 * (qy * qz + qw * qx), 1.0 - 2.0 * (qx * qx + qy * qy)),
    )


@njit_inline
def view_entries(qw: float, qx: float, qy: float, qz: float):
    """(r01, r11, r20, r21, r22): the entries of R_WB (:func:`_rotation_q`) that the Euler
    angles read, of q_WB; r21 clamped to [-1, 1] (rounding past +-1; nan stays nan)."""
    r01 = 2.0 * (qx * qy - qw * qz)
    r11 = 1.0 - 2.0 * (qx * qx + qz * qz)
    r20 = 2.0 * (qx * qz - qw * qy)
    r21 = 2.0 * (qy * qz + qw * qx)
    r22 = 1.0 - 2.0 * (qx * qx + qy * qy)
    r21 = blend(r21 > 1.0, 1.0, blend(r21 < -1.0, -1.0, r21))
    return r01, r11, r20, r21, r22


@njit_inline
def unwrap_yaw(psi: float, psi_prev: float) -> float:
    """psi (rad) moved by a multiple of 2 pi to within pi of psi_prev (yaw kept continuous)."""
    return psi_prev + (psi - psi_prev) - 2.0 * math.pi * np.floor((psi - psi_prev + math.pi) / (2.0 * math.pi))


@njit_inline
def euler_rates(cf: float, sf: float, ct: float, st: float, wx: float, wy: float, wz: float):
    """(phid, thetad, psid) (rad/s) = R_omega^-1 w_B from cos/sin of phi and theta (eq. 3
    inverted, errata section 2; ``model._inverse_euler_rates_cs``, term for term; they grow
    without bound near phi = +-90 deg)."""
    icf = 1.0 / cf
    tf = sf * icf
    phid = ct * wx + st * wz
    thetad = st * tf * wx + wy - ct * tf * wz
    psid = (-st * wx + ct * wz) * icf
    return phid, thetad, psid


@njit_inline
def euler_view(qw: float, qx: float, qy: float, qz: float, wx: float, wy: float, wz: float, psi_prev: float):
    """The Euler part of the view of an attitude: (phi, theta, psi (rad), phid, thetad, psid
    (rad/s), cos phi, sin phi, cos theta, sin theta) of q_WB and w_B (rad/s). Z-X-Y angles from
    R_WB (:func:`view_entries`): phi = asin R21 in [-90, 90] deg, theta = atan2(-R20, R22),
    psi = atan2(-R01, R11) unwrapped to stay within pi of psi_prev (:func:`unwrap_yaw`); Euler
    rates R_omega^-1 w_B (:func:`euler_rates`). Branch-free (blends and :mod:`quadlaw._trig`),
    so it vectorizes; inlined into both kernels (the vector kernel's end of a step also has
    these operations on the first ranges alone, ``sim/vector/so3_plant.py``: the same bits)."""
    r01, r11, r20, r21, r22 = view_entries(qw, qx, qy, qz)
    phi = asin(r21)
    theta = atan2(-r20, r22)
    psi = unwrap_yaw(atan2(-r01, r11), psi_prev)
    sf, cf = sincos(phi)
    st, ct = sincos(theta)
    phid, thetad, psid = euler_rates(cf, sf, ct, st, wx, wy, wz)
    return phi, theta, psi, phid, thetad, psid, cf, sf, ct, st


@njit_borrow
def _euler_view_into(z: np.ndarray, y: np.ndarray, psi_prev: float) -> None:
    """The 12-state Euler view y of z (:func:`euler_view`; positions and velocities copied)."""
    phi, theta, psi, phid, thetad, psid, _, _, _, _ = euler_view(
        z[3], z[4], z[5], z[6], z[10], z[11], z[12], psi_prev)
    for c in range(3):  # the Euler view's slots, by the conventions' indices
        y[X + c] = z[Z_POSITION + c]
        y[XD + c] = z[Z_VELOCITY + c]
    y[PHI], y[THETA], y[PSI] = phi, theta, psi
    y[PHID], y[THETAD], y[PSID] = phid, thetad, psid


@njit_borrow
def _euler_channels_B(y: np.ndarray, delta: np.ndarray):
    """R_omega(phi, theta) delta_eta (rad/s^2, body): the body angular acceleration of the
    Euler-channel disturbances delta[3:6] at the Euler view y (eq. 3 differentiated with the
    rates held)."""
    sf, cf = sincos_call(y[PHI])
    st, ct = sincos_call(y[THETA])
    return _body_rates_cs(cf, sf, ct, st, delta[3], delta[4], delta[5])


@njit_borrow
def _so3_derivative_into(
    z: np.ndarray, y: np.ndarray, wrench: np.ndarray, p: np.ndarray, delta: np.ndarray, out: np.ndarray
) -> None:
    """dz/dt (13,) for the wrench [T (N), tau_B (N m)], plant parameters p and the channel
    accelerations delta (6,); y is the Euler view of z (for delta_eta's R_omega)."""
    _so3_derivative_w_into(z, wrench, p, delta, _euler_channels_B(y, delta), out)


@njit_borrow
def _so3_derivative_w_into(
    z: np.ndarray, wrench: np.ndarray, p: np.ndarray, delta: np.ndarray, w_eta: tuple, out: np.ndarray
) -> None:
    """dz/dt (13,) as :func:`_so3_derivative_into`, the Euler-channel terms given as their body
    angular acceleration w_eta = R_omega delta_eta (3 rad/s^2; :func:`_euler_channels_B`, or
    zeros when nothing disturbs those channels): no trig. The vector kernel's lane stage
    (``sim/vector/so3_plant.py``) is this, term for term."""
    qw, qx, qy, qz = z[3], z[4], z[5], z[6]
    wx, wy, wz = z[10], z[11], z[12]
    t_over_m = wrench[0] / p[P_MASS]
    for c in range(3):
        out[c] = z[Z_VELOCITY + c]
    # q' = 1/2 q (x) (0, w)
    out[3] = 0.5 * (-qx * wx - qy * wy - qz * wz)
    out[4] = 0.5 * (qw * wx + qy * wz - qz * wy)
    out[5] = 0.5 * (qw * wy + qz * wx - qx * wz)
    out[6] = 0.5 * (qw * wz + qx * wy - qy * wx)
    out[7] = 2.0 * (qx * qz + qw * qy) * t_over_m + delta[0]
    out[8] = 2.0 * (qy * qz - qw * qx) * t_over_m + delta[1]
    out[9] = (1.0 - 2.0 * (qx * qx + qy * qy)) * t_over_m - p[P_G] + delta[2]
    J0, J1, J2, J3, J4, J5, J6, J7, J8 = (
        p[P_J], p[P_J + 1], p[P_J + 2], p[P_J + 3], p[P_J + 4], p[P_J + 5], p[P_J + 6], p[P_J + 7], p[P_J + 8]
    )
    hx = J0 * wx + J1 * wy + J2 * wz
    hy = J3 * wx + J4 * wy + J5 * wz
    hz = J6 * wx + J7 * wy + J8 * wz
    rx = wrench[1] - (wy * hz - wz * hy)
    ry = wrench[2] - (wz * hx - wx * hz)
    rz = wrench[3] - (wx * hy - wy * hx)
    k = P_JINV
    out[10] = p[k] * rx + p[k + 1] * ry + p[k + 2] * rz + w_eta[0]
    out[11] = p[k + 3] * rx + p[k + 4] * ry + p[k + 5] * rz + w_eta[1]
    out[12] = p[k + 6] * rx + p[k + 7] * ry + p[k + 8] * rz + w_eta[2]


@njit_borrow
def _normalize_quaternion(z: np.ndarray) -> None:
    """Project the quaternion of z back onto the unit sphere (after each RK4 step)."""
    n = math.sqrt(z[3] * z[3] + z[4] * z[4] + z[5] * z[5] + z[6] * z[6])
    for c in range(3, 7):
        z[c] /= n


@njit
def _euler_to_z_batch(y: np.ndarray, z: np.ndarray) -> None:
    for i in range(y.shape[0]):
        _euler_state_to_z(y[i], z[i])


@njit
def _z_to_euler_batch(z: np.ndarray, y: np.ndarray) -> None:
    for i in range(z.shape[0]):
        _euler_view_into(z[i], y[i], 0.0)


def so3_state(state: object) -> np.ndarray:
    """(..., 13) SO(3) states [p, q_WB, v, w_B] of (..., 12) Euler states (the same motion)."""
    y = np.asarray(state, dtype=float)
    if y.shape[-1:] != (12,):
        raise ParameterError(f"state must have last axis 12, got shape {y.shape}")
    flat = np.ascontiguousarray(y.reshape(-1, 12))
    z = np.empty((flat.shape[0], Z_SIZE))
    _euler_to_z_batch(flat, z)
    return z.reshape(y.shape[:-1] + (Z_SIZE,))


def euler_state(z: object) -> np.ndarray:
    """(..., 12) Euler views of (..., 13) SO(3) states (yaw in (-pi, pi])."""
    zz = np.asarray(z, dtype=float)
    if zz.shape[-1:] != (Z_SIZE,):
        raise ParameterError(f"so3 state must have last axis {Z_SIZE}, got shape {zz.shape}")
    flat = np.ascontiguousarray(zz.reshape(-1, Z_SIZE))
    y = np.empty((flat.shape[0], 12))
    _z_to_euler_batch(flat, y)
    return y.reshape(zz.shape[:-1] + (12,))
