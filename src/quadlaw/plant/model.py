"""The paper's nonlinear 12-state model, eqs. (1)-(7), with the errata applied.

Conventions are in :mod:`quadlaw.plant.conventions`. Each equation is written once, as a compiled
per-vehicle function (names with a leading underscore, used by the simulator's inner loop);
the public functions below apply them over any leading batch axes.

* eq. (1), errata E1-E3: ``R_WB = Rz(psi) Rx(phi) Ry(theta)``, body to world;
* eq. (3): body rates ``w_B = R_omega(phi, theta) eta_dot``, ``det R_omega = cos(phi)``;
* eq. (4): ``A = (d/dt R_omega) eta_dot``, so that (5) ``w_B' = R_omega eta_ddot + A``;
* eq. (6): ``J w_B' = tau_B - w_B x J w_B`` (full inertia, torques are body-frame moments);
* eq. (7), errata E4-E5: ``r_ddot = -g e3 + R_WB e3 T / m`` and
  ``eta_ddot = R_omega^-1 (J^-1 (tau_B - w_B x J w_B) - A)``;
* eqs. (16)-(17): an optional additive disturbance on the six second-order channels.
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import njit, njit_borrow, njit_inline
from .._trig import sincos_call, sincos_scalar
from ..errors import EulerSingularityError, ParameterError
from .params import P_G, P_J, P_JINV, P_MASS, QuadParams

#: |cos(phi)| below which the public functions refuse to invert R_omega.
SINGULARITY_COS_PHI = 1e-6


# --------------------------------------------------------------------------- compiled core
@njit_borrow
def _rotation_columns_cs(cf: float, sf: float, ct: float, st: float, cp: float, sp: float):
    """The columns (b1, b2, b3) of R_WB = Rz(psi) Rx(phi) Ry(theta), eq. (1) corrected (E1, E2),
    from the cosines and sines of (phi, theta, psi): the body axes in the world frame."""
    b1 = (cp * ct - sf * sp * st, ct * sp + cp * sf * st, -cf * st)
    b2 = (-cf * sp, cf * cp, sf)
    b3 = (cp * st + ct * sf * sp, sp * st - cp * ct * sf, cf * ct)
    return b1, b2, b3


@njit_borrow
def _rotation_cs_into(cf: float, sf: float, ct: float, st: float, cp: float, sp: float, R_WB: np.ndarray) -> None:
    """Fill ``R_WB`` (3, 3) with the body-to-world rotation from the cosines and sines of
    (phi, theta, psi)."""
    b1, b2, b3 = _rotation_columns_cs(cf, sf, ct, st, cp, sp)
    R_WB[0, 0], R_WB[1, 0], R_WB[2, 0] = b1
    R_WB[0, 1], R_WB[1, 1], R_WB[2, 1] = b2
    R_WB[0, 2], R_WB[1, 2], R_WB[2, 2] = b3


@njit_borrow
def _rotation_into(phi: float, theta: float, psi: float, R_WB: np.ndarray) -> None:
    """Fill ``R_WB`` (3, 3) with the body-to-world rotation for Euler angles in rad."""
    sf, cf = sincos_call(phi)
    st, ct = sincos_call(theta)
    sp, cp = sincos_call(psi)
    _rotation_cs_into(cf, sf, ct, st, cp, sp, R_WB)


@njit_borrow
def _thrust_axis_cs(cf: float, sf: float, ct: float, st: float, cp: float, sp: float):
    """b3 = R_WB e3 from the cosines and sines of (phi, theta, psi): the third column of
    eq. (1) corrected (= the corrected row of E7)."""
    return _rotation_columns_cs(cf, sf, ct, st, cp, sp)[2]


@njit_borrow
def _euler_rate_matrix_into(phi: float, theta: float, R_omega: np.ndarray) -> None:
    """Fill ``R_omega`` (3, 3) with the matrix of eq. (3): w_B = R_omega eta_dot."""
    sf, cf = sincos_call(phi)
    st, ct = sincos_call(theta)
    R_omega[0, 0], R_omega[0, 1], R_omega[0, 2] = ct, 0.0, -st * cf
    R_omega[1, 0], R_omega[1, 1], R_omega[1, 2] = 0.0, 1.0, sf
    R_omega[2, 0], R_omega[2, 1], R_omega[2, 2] = st, 0.0, cf * ct


@njit_borrow
def _body_rates_cs(cf: float, sf: float, ct: float, st: float, phid: float, thetad: float, psid: float):
    """w_B = R_omega eta_dot, eq. (3), from cos/sin of (phi, theta); (p, q, r) in rad/s."""
    return ct * phid - st * cf * psid, thetad + sf * psid, st * phid + cf * ct * psid


@njit_borrow
def _body_rates(phi: float, theta: float, phid: float, thetad: float, psid: float):
    """w_B = R_omega eta_dot, eq. (3); returns (p, q, r) in rad/s."""
    sf, cf = sincos_call(phi)
    st, ct = sincos_call(theta)
    return _body_rates_cs(cf, sf, ct, st, phid, thetad, psid)


@njit_borrow
def _euler_rate_bias_cs(cf: float, sf: float, ct: float, st: float, phid: float, thetad: float, psid: float):
    """The A term of eq. (4), (d/dt R_omega) eta_dot (rad/s^2), from cos/sin of (phi, theta)."""
    a0 = sf * st * phid * psid - ct * cf * thetad * psid - st * thetad * phid
    a1 = cf * phid * psid
    a2 = -sf * ct * phid * psid - st * cf * thetad * psid + ct * thetad * phid
    return a0, a1, a2


@njit_borrow
def _euler_rate_bias(phi: float, theta: float, phid: float, thetad: float, psid: float):
    """The A term of eq. (4), (d/dt R_omega) eta_dot, in rad/s^2."""
    sf, cf = sincos_call(phi)
    st, ct = sincos_call(theta)
    return _euler_rate_bias_cs(cf, sf, ct, st, phid, thetad, psid)


@njit_borrow
def _inverse_euler_rates_cs(cf: float, sf: float, ct: float, st: float, vx: float, vy: float, vz: float):
    """R_omega^-1 v for a body-frame vector v (body rates or their derivatives), closed form
    (errata section 2); singular at cos(phi) = 0."""
    icf = 1.0 / cf
    tf = sf * icf
    return (
        ct * vx + st * vz,
        st * tf * vx + vy - ct * tf * vz,
        (-st * vx + ct * vz) * icf,
    )


@njit_borrow
def _euler_sincos(phi: float, theta: float, psi: float) -> tuple[float, float, float, float, float, float]:
    """(cos phi, sin phi, cos theta, sin theta, cos psi, sin psi) of Euler angles in rad, by the
    scalar form of :mod:`quadlaw._trig`'s sincos (the vector kernel's lanes compute the same
    bits). A compiled function the scalar kernel calls: its loop runs measurably slower with
    these polynomials in :func:`_euler_trig`, which takes the state array
    (docs/architecture.md, measured costs)."""
    sf, cf = sincos_scalar(phi)
    st, ct = sincos_scalar(theta)
    sp, cp = sincos_scalar(psi)
    return cf, sf, ct, st, cp, sp


@njit_borrow
def _euler_trig(s: np.ndarray) -> tuple[float, float, float, float, float, float]:
    """(cos phi, sin phi, cos theta, sin theta, cos psi, sin psi) of a state (12,): computed
    once and shared where the same state is used more than once (plant, checks, controller);
    one call of :func:`_euler_sincos`. ``njit_borrow``, not ``njit_inline``: LLVM inlines this
    wrapper; numba's inlining gives the kernel's loop the same instructions in another stack
    frame, in which the single flight's loop measured slower (docs/architecture.md, measured
    costs); the kernel's other specializations take :func:`_euler_trig_inlined`."""
    return _euler_sincos(s[3], s[4], s[5])


@njit_inline
def _euler_trig_inlined(s: np.ndarray) -> tuple[float, float, float, float, float, float]:
    """:func:`_euler_trig` inlined by numba: the same call of :func:`_euler_sincos`, the same
    bits, in another arrangement of the kernel's loop. The scalar kernel takes this form where
    it measured faster (flights without a compiled controller step, with events or with a user
    disturbance) and :func:`_euler_trig` in the others (the single flight): a measured choice,
    not the paper's (docs/simulator.md, "bench.py's context rows against 158ff47")."""
    return _euler_sincos(s[3], s[4], s[5])


@njit_inline
def _derivative_into(
    s: np.ndarray, wrench: np.ndarray, p: np.ndarray, delta: np.ndarray, out: np.ndarray
) -> None:
    """eq. (7) corrected, plus eqs. (16)-(17): write d(state)/dt (12,) into ``out``.

    s : (12,) state; wrench : (4,) [T N, tau_B N m]; p : packed QuadParams;
    delta : (6,) additive channel accelerations (m/s^2, rad/s^2).
    """
    _derivative_trig_into(s, _euler_trig(s), wrench, p, delta, out)


@njit_inline
def _derivative_trig_into(
    s: np.ndarray, trig: tuple[float, float, float, float, float, float], wrench: np.ndarray,
    p: np.ndarray, delta: np.ndarray, out: np.ndarray,
) -> None:
    """:func:`_derivative_into` with the state's :func:`_euler_trig` given."""
    _derivative_held_into(s, trig, wrench[0] / p[P_MASS], wrench, p, delta, out)


@njit_inline
def _derivative_held_into(
    s: np.ndarray, trig: tuple[float, float, float, float, float, float], t_over_m: float, wrench: np.ndarray,
    p: np.ndarray, delta: np.ndarray, out: np.ndarray,
) -> None:
    """:func:`_derivative_trig_into` with T / m (m/s^2) given: the loop divides once per step
    for the four RK4 stages of a wrench held over the step (the same division, the same bits).
    wrench[1:4] is read for the torques."""
    cf, sf, ct, st, cp, sp = trig
    phid, thetad, psid = s[9], s[10], s[11]
    b3x, b3y, b3z = _thrust_axis_cs(cf, sf, ct, st, cp, sp)  # b3 = R_WB e3, world frame
    for i in range(3):
        out[i] = s[6 + i]
        out[3 + i] = s[9 + i]
    out[6] = b3x * t_over_m + delta[0]
    out[7] = b3y * t_over_m + delta[1]
    out[8] = b3z * t_over_m - p[P_G] + delta[2]
    wBx, wBy, wBz = _body_rates_cs(cf, sf, ct, st, phid, thetad, psid)
    J0, J1, J2, J3, J4, J5, J6, J7, J8 = (
        p[P_J], p[P_J + 1], p[P_J + 2], p[P_J + 3], p[P_J + 4], p[P_J + 5], p[P_J + 6], p[P_J + 7], p[P_J + 8]
    )
    hx = J0 * wBx + J1 * wBy + J2 * wBz  # h_B = J w_B
    hy = J3 * wBx + J4 * wBy + J5 * wBz
    hz = J6 * wBx + J7 * wBy + J8 * wBz
    # eq. (6): J w_B' = tau_B - w_B x (J w_B)
    rx = wrench[1] - (wBy * hz - wBz * hy)
    ry = wrench[2] - (wBz * hx - wBx * hz)
    rz = wrench[3] - (wBx * hy - wBy * hx)
    k = P_JINV
    ax, ay, az = _euler_rate_bias_cs(cf, sf, ct, st, phid, thetad, psid)
    vx = p[k] * rx + p[k + 1] * ry + p[k + 2] * rz - ax  # w_B' - A = R_omega eta''
    vy = p[k + 3] * rx + p[k + 4] * ry + p[k + 5] * rz - ay
    vz = p[k + 6] * rx + p[k + 7] * ry + p[k + 8] * rz - az
    phidd, thetadd, psidd = _inverse_euler_rates_cs(cf, sf, ct, st, vx, vy, vz)
    out[9] = phidd + delta[3]
    out[10] = thetadd + delta[4]
    out[11] = psidd + delta[5]


# --------------------------------------------------------------------------- batch loops
@njit
def _rotation_batch(ang: np.ndarray, out: np.ndarray) -> None:
    for k in range(ang.shape[0]):
        _rotation_into(ang[k, 0], ang[k, 1], ang[k, 2], out[k])


@njit
def _euler_rate_matrix_batch(ang: np.ndarray, out: np.ndarray) -> None:
    for k in range(ang.shape[0]):
        _euler_rate_matrix_into(ang[k, 0], ang[k, 1], out[k])


@njit
def _euler_rate_bias_batch(s: np.ndarray, out: np.ndarray) -> None:
    for k in range(s.shape[0]):
        a = _euler_rate_bias(s[k, 3], s[k, 4], s[k, 9], s[k, 10], s[k, 11])
        out[k, 0], out[k, 1], out[k, 2] = a


@njit
def _derivative_batch(s: np.ndarray, wrench: np.ndarray, p: np.ndarray, delta: np.ndarray, out: np.ndarray) -> None:
    for k in range(s.shape[0]):
        _derivative_into(s[k], wrench[k], p, delta[k], out[k])


# --------------------------------------------------------------------------- public API
def _as_float(name: str, a: object) -> np.ndarray:
    arr = np.asarray(a, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise ParameterError(f"{name} must be finite (rad), got {arr.ravel()[~np.isfinite(arr.ravel())][0]!r}")
    return arr


def _last_axis(name: str, a: object, n: int) -> np.ndarray:
    arr = np.asarray(a, dtype=float)
    if arr.ndim == 0 or arr.shape[-1] != n:
        raise ParameterError(f"{name} must have last axis of length {n}, got shape {arr.shape}")
    return arr


def rotation(phi: object, theta: object, psi: object) -> np.ndarray:
    """R_WB (body to world), eq. (1) corrected; broadcasts its inputs -> (..., 3, 3).

    phi, theta, psi : roll, pitch, yaw in rad (Z-X-Y Euler angles).
    """
    ang = np.stack(np.broadcast_arrays(*(_as_float("angle", a) for a in (phi, theta, psi))), -1)
    shape = ang.shape[:-1]
    flat = np.ascontiguousarray(ang.reshape(-1, 3))
    out = np.empty((flat.shape[0], 3, 3))
    _rotation_batch(flat, out)
    return out.reshape(shape + (3, 3))


def euler_rate_matrix(phi: object, theta: object) -> np.ndarray:
    """R_omega of eq. (3), mapping Euler-angle rates to body rates; -> (..., 3, 3).

    Its determinant is cos(phi): see :func:`euler_rate_matrix_inverse` for the singularity.
    """
    ang = np.stack(np.broadcast_arrays(_as_float("phi", phi), _as_float("theta", theta)), -1)
    shape = ang.shape[:-1]
    flat = np.ascontiguousarray(ang.reshape(-1, 2))
    out = np.empty((flat.shape[0], 3, 3))
    _euler_rate_matrix_batch(flat, out)
    return out.reshape(shape + (3, 3))


def _check_singularity(phi: np.ndarray) -> None:
    c = np.abs(np.cos(phi))
    bad = ~(c >= SINGULARITY_COS_PHI)
    if np.any(bad):
        idx = np.argwhere(bad)[0]
        where = f" at batch index {tuple(int(i) for i in idx)}" if np.ndim(phi) else ""
        val = float(np.asarray(phi)[tuple(idx)]) if np.ndim(phi) else float(phi)
        raise EulerSingularityError(
            f"R_omega is singular{where}: |cos(phi)| must be >= {SINGULARITY_COS_PHI}, "
            f"got phi = {val!r} rad (the Z-X-Y Euler angles are singular at phi = +-90 deg)"
        )


def euler_rate_matrix_inverse(phi: object, theta: object) -> np.ndarray:
    """R_omega^-1 (closed form); raises EulerSingularityError near phi = +-90 deg."""
    phi_a = _as_float("phi", phi)
    _check_singularity(phi_a)
    phi_b, th = np.broadcast_arrays(phi_a, _as_float("theta", theta))
    cf, sf, ct, st = np.cos(phi_b), np.sin(phi_b), np.cos(th), np.sin(th)
    z, o = np.zeros_like(cf), np.ones_like(cf)
    rows = [
        [ct, z, st],
        [st * sf / cf, o, -ct * sf / cf],
        [-st / cf, z, ct / cf],
    ]
    return np.stack([np.stack(r, -1) for r in rows], -2)


def euler_rate_bias(state: object) -> np.ndarray:
    """The A term of eq. (4) for states (..., 12) -> (..., 3), rad/s^2."""
    s = _last_axis("state", state, 12)
    shape = s.shape[:-1]
    flat = np.ascontiguousarray(s.reshape(-1, 12))
    out = np.empty((flat.shape[0], 3))
    _euler_rate_bias_batch(flat, out)
    return out.reshape(shape + (3,))


def state_derivative(
    state: object, wrench: object, params: QuadParams, disturbance: object | None = None
) -> np.ndarray:
    """d(state)/dt of eq. (7) corrected, with eqs. (16)-(17); -> (..., 12).

    state : (..., 12) [x y z (m), phi theta psi (rad), xd yd zd (m/s), phid thetad psid (rad/s)]
    wrench : (..., 4) [T (N), tau_phi tau_theta tau_psi (N m, body frame)]
    params : QuadParams (full, also non-diagonal, inertia)
    disturbance : optional (..., 6) additive accelerations on [x'' y'' z'' phi'' theta'' psi'']
        (m/s^2, rad/s^2), eqs. (16)-(17).

    Raises EulerSingularityError where |cos(phi)| < SINGULARITY_COS_PHI.
    """
    if not isinstance(params, QuadParams):
        raise ParameterError(f"params must be a QuadParams, got {type(params).__name__}")
    s = _last_axis("state", state, 12)
    u = _last_axis("wrench", wrench, 4)
    d = np.zeros(6) if disturbance is None else _last_axis("disturbance", disturbance, 6)
    shape = np.broadcast_shapes(s.shape[:-1], u.shape[:-1], d.shape[:-1])
    s = np.ascontiguousarray(np.broadcast_to(s, shape + (12,)).reshape(-1, 12))
    u = np.ascontiguousarray(np.broadcast_to(u, shape + (4,)).reshape(-1, 4))
    d = np.ascontiguousarray(np.broadcast_to(d, shape + (6,)).reshape(-1, 6))
    _check_singularity(s[:, 3].reshape(shape) if shape else s[0, 3])
    out = np.empty_like(s)
    _derivative_batch(s, u, params.packed, d, out)
    return out.reshape(shape + (12,))


def linearize_hover(params: QuadParams, psi: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) of the small-angle model at hover with yaw ``psi`` (rad).

    x = state deviation (12,), u = wrench deviation [dT (N), tau (N m)] from (m g, 0, 0, 0):
    ``x'' = g (theta cos psi + phi sin psi)``, ``y'' = g (theta sin psi - phi cos psi)``,
    ``z'' = dT / m``, ``eta'' = J^-1 tau`` (R_omega = I at phi = theta = 0). This is the exact
    Jacobian of eq. (7) at hover; the test-suite checks it against finite differences.
    """
    if not isinstance(params, QuadParams):
        raise ParameterError(f"params must be a QuadParams, got {type(params).__name__}")
    g, m = params.g, params.mass
    c, s = math.cos(psi), math.sin(psi)
    A = np.zeros((12, 12))
    A[0:6, 6:12] = np.eye(6)
    A[6, 3], A[6, 4] = g * s, g * c
    A[7, 3], A[7, 4] = -g * c, g * s
    B = np.zeros((12, 4))
    B[8, 0] = 1.0 / m
    B[9:12, 1:4] = params.J_inv
    return A, B


def hover_state(position: object = (0.0, 0.0, 0.0), yaw: float = 0.0) -> np.ndarray:
    """The state (12,) at rest at ``position`` (m) with yaw ``yaw`` (rad)."""
    s = np.zeros(12)
    s[0:3] = np.asarray(position, dtype=float)
    s[5] = yaw
    return s


def hover_wrench(params: QuadParams) -> np.ndarray:
    """The wrench (4,) that holds hover: [m g, 0, 0, 0]."""
    return np.array([params.hover_thrust, 0.0, 0.0, 0.0])


__all__ = [
    "SINGULARITY_COS_PHI",
    "euler_rate_bias",
    "euler_rate_matrix",
    "euler_rate_matrix_inverse",
    "hover_state",
    "hover_wrench",
    "linearize_hover",
    "rotation",
    "state_derivative",
]
