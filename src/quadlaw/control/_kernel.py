"""Compiled controller step: outer laws, limits, inversion (eqs. 10-11), SE(3).

One function per equation, shared by the simulator's inner loop and (through small batch
loops) by the public functions of :mod:`quadlaw.control`. Layout constants: ``layout.py``.
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import njit_borrow, njit_internal
from ._jets import Jet, jabs, jadd, jatan2_rates, jcos_sin, jdiv, jmul, jsat, jscale, jsqrt, jsub
from ..model import _body_rates, _body_rates_cs, _euler_rate_bias_cs, _euler_trig, _rotation_columns_cs, _rotation_into
from ..params import P_G, P_J, P_MASS
from .layout import (
    AUX_FLAGS,
    AUX_PHI_C,
    AUX_PSI_C,
    AUX_THETA_C,
    C_FILT,
    C_INIT,
    C_INT,
    CHAN_SIZE,
    DERIV_CLOSED_LOOP,
    DERIV_FILTER,
    DERIV_FLAT,
    FAMILY_FL,
    FAMILY_SE3,
    FAMILY_SMALL_ANGLE,
    G_ACCEL_MAX,
    G_ATT_LAW,
    G_CHAN,
    G_DERIV,
    G_DT,
    G_FAMILY,
    G_FILTER_WN,
    G_I_BAND,
    G_I_MAX,
    G_KI,
    G_POS_LAW,
    G_SE3,
    G_TILT_MAX,
    G_VERT_MIN,
    LAW_BACKSTEPPING,
    LAW_PD,
    LAW_SMC,
    LIMIT_THRUST,
    LIMIT_TILT,
    LIMIT_VERTICAL,
)

WS_SIZE = 4  # scratch floats a controller step needs
WM_SIZE = 3  # scratch 3x3 matrices a controller step needs: ``np.empty((WM_SIZE, 3, 3))``

# Scratch comes in ready-shaped arrays: a reshape in compiled code costs seconds of compile.


@njit_internal
def wrap_angle(a: float) -> float:
    """Wrap an angle to (-pi, pi] (yaw errors, errata section 4)."""
    return a - 2.0 * math.pi * math.ceil((a - math.pi) / (2.0 * math.pi))


@njit_internal
def sat(x: float) -> float:
    """sat = clip(x, -1, 1): eq. (22) as corrected by erratum E9."""
    return min(1.0, max(-1.0, x))


@njit_borrow
def outer_law(law: int, g: np.ndarray, k: int, e1: float, e2: float, sdd_d: float) -> float:
    """Command u for one channel s'' = u (+ delta), with e1 = s - s_d, e2 = s' - s_d'.

    g[k : k + CHAN_SIZE] holds the channel's parameters:
    * PD, eqs. (13)-(15): (kp, kv); u = s_d'' - kp e1 - kv e2.
    * backstepping, eqs. (20)-(26) with E9-E11, generalized: (c, kappa, Delta, eta_o, eps);
      zeta = e2 + c e1, eta = Delta + eta_o,
      u = s_d'' - (1 + c kappa) e1 - (c + kappa) e2 - eta sat(eta zeta / eps)  (c = 1: paper).
    * sliding mode, eqs. (27)-(30) with E12: (alpha, Delta, beta_o, eps); S = alpha e1 + e2,
      beta = |alpha e2 - s_d''| + Delta + beta_o, u = -beta sat(S / eps).
    * sliding mode with equivalent control (errata section 3):
      u = s_d'' - alpha e2 - (Delta + beta_o) sat(S / eps).
    """
    if law == LAW_PD:
        return sdd_d - g[k] * e1 - g[k + 1] * e2
    if law == LAW_BACKSTEPPING:
        c, kappa, eta = g[k], g[k + 1], g[k + 2] + g[k + 3]
        zeta = e2 + c * e1
        return sdd_d - (1.0 + c * kappa) * e1 - (c + kappa) * e2 - eta * sat(eta * zeta / g[k + 4])
    alpha = g[k]
    S = alpha * e1 + e2
    if law == LAW_SMC:
        beta = abs(alpha * e2 - sdd_d) + g[k + 1] + g[k + 2]
        return -beta * sat(S / g[k + 3])
    return sdd_d - alpha * e2 - (g[k + 1] + g[k + 2]) * sat(S / g[k + 3])


@njit_borrow
def limit_acceleration(
    ux: float, uy: float, uz: float, g: float, vert_min: float, tan_tilt_max: float, accel_max: float
):
    """Explicit limits on a commanded world acceleration u (m/s^2), applied before inversion.

    1. u_z >= vert_min (so a_z = u_z + g > 0; default -0.9 g);
    2. tilt: |u_h| <= a_z tan(tilt_max) (horizontal part trimmed, direction kept; the caller
       passes tan(tilt_max));
    3. thrust: |u + g e3| <= accel_max (= T_max / m): the horizontal part is trimmed first,
       then the vertical part.
    Returns (ux, uy, uz, flags) with flags bits LIMIT_VERTICAL | LIMIT_TILT | LIMIT_THRUST.
    """
    flags = 0
    az = uz + g
    amin = vert_min + g
    if not az >= amin:
        az, flags = amin, flags | LIMIT_VERTICAL
    h = math.sqrt(ux * ux + uy * uy)
    hmax = az * tan_tilt_max
    scale = 1.0
    if h > hmax:
        scale, flags = hmax / h, flags | LIMIT_TILT
    hs = h * scale
    if hs * hs + az * az > accel_max * accel_max:
        flags |= LIMIT_THRUST
        if az >= accel_max:
            az, hs = accel_max, 0.0
        else:
            hs = math.sqrt(accel_max * accel_max - az * az)
        scale = hs / h if h > 0.0 else 0.0
    # an untouched vertical command is returned bit for bit (no round trip through u_z + g)
    uz_out = uz if az == uz + g and (flags & LIMIT_VERTICAL) == 0 else az - g
    return ux * scale, uy * scale, uz_out, flags


@njit_borrow
def invert_thrust_attitude(ux: float, uy: float, uz: float, psi_c: float, m: float, g: float):
    """eq. (10) corrected (E6-E8), atan2 form: (phi_c, theta_c, T_c) with R(phi_c, theta_c, psi_c)
    e3 T_c / m - g e3 = u exactly. a_z = u_z + g <= 0 is clamped to a tiny positive value
    (the explicit limits keep it >= 0.1 g in the controllers); never NaN.
    """
    return invert_thrust_attitude_cs(ux, uy, uz, math.cos(psi_c), math.sin(psi_c), m, g)


@njit_internal
def invert_thrust_attitude_cs(ux: float, uy: float, uz: float, cp: float, sp: float, m: float, g: float):
    """:func:`invert_thrust_attitude` with (cos psi_c, sin psi_c) given."""
    az = uz + g
    if not az > 1e-9 * g:
        az = 1e-9 * g
    y = ux * sp - uy * cp
    a1 = ux * cp + uy * sp
    phi = math.atan2(y, az)
    # theta's denominator a_z cos(phi) + y sin(phi) is sqrt(y^2 + a_z^2) (errata section 4)
    rho = math.sqrt(y * y + az * az)
    theta = math.atan2(a1, rho)
    T = m * math.sqrt(a1 * a1 + rho * rho)
    return phi, theta, T


@njit_internal
def small_angle_attitude_cs(ux: float, uy: float, uz: float, cp: float, sp: float, m: float, g: float):
    """The linearized-model cascade, with (cp, sp) = (cos psi_c, sin psi_c):
    phi = (ux sp - uy cp)/g, theta = (ux cp + uy sp)/g, T = m (g + uz)."""
    return (ux * sp - uy * cp) / g, (ux * cp + uy * sp) / g, m * (g + uz)


@njit_borrow
def invert_torque(s: np.ndarray, up: float, ut: float, us: float, J: np.ndarray, out: np.ndarray, k: int):
    """eq. (11): tau = w x J w + J (A + R_omega u_eta), written to out[k:k+3] (N m).

    J is the controller's nominal inertia, row-major (9,).
    """
    invert_torque_cs(s, _euler_trig(s), up, ut, us, J, out, k)


@njit_internal
def invert_torque_cs(
    s: np.ndarray, trig: tuple[float, float, float, float, float, float], up: float, ut: float, us: float,
    J: np.ndarray, out: np.ndarray, k: int,
):
    """eq. (11) with the state's :func:`quadlaw.model._euler_trig` given."""
    cf, sf, ct, st = trig[0], trig[1], trig[2], trig[3]
    wx, wy, wz = _body_rates_cs(cf, sf, ct, st, s[9], s[10], s[11])
    hx = J[0] * wx + J[1] * wy + J[2] * wz
    hy = J[3] * wx + J[4] * wy + J[5] * wz
    hz = J[6] * wx + J[7] * wy + J[8] * wz
    a0, a1, a2 = _euler_rate_bias_cs(cf, sf, ct, st, s[9], s[10], s[11])
    v0 = a0 + ct * up - st * cf * us
    v1 = a1 + ut + sf * us
    v2 = a2 + st * up + cf * ct * us
    out[k] = (wy * hz - wz * hy) + J[0] * v0 + J[1] * v1 + J[2] * v2
    out[k + 1] = (wz * hx - wx * hz) + J[3] * v0 + J[4] * v1 + J[5] * v2
    out[k + 2] = (wx * hy - wy * hx) + J[6] * v0 + J[7] * v1 + J[8] * v2


@njit_internal
def _position_chain(
    g: np.ndarray, pn: np.ndarray, s: np.ndarray, r: np.ndarray, cstate: np.ndarray, yaw: tuple[float, float]
):
    """Outer position law, limits and attitude map: (phi_c, theta_c, T_c, ux, uy, uz, flags).

    s: (12,) state as the controller sees it; r: (4, 5) reference; cstate: controller state
    (the position-error integrals at C_INT; read in place, a view costs reference counting);
    yaw: (cos, sin) of the commanded yaw r[3, 0].
    """
    law = int(g[G_POS_LAW])
    k = G_CHAN
    ux = outer_law(law, g, k, s[0] - r[0, 0], s[6] - r[0, 1], r[0, 2]) - g[G_KI] * cstate[C_INT]
    k += CHAN_SIZE
    uy = outer_law(law, g, k, s[1] - r[1, 0], s[7] - r[1, 1], r[1, 2]) - g[G_KI + 1] * cstate[C_INT + 1]
    k += CHAN_SIZE
    uz = outer_law(law, g, k, s[2] - r[2, 0], s[8] - r[2, 1], r[2, 2]) - g[G_KI + 2] * cstate[C_INT + 2]
    m, grav = pn[P_MASS], pn[P_G]
    ux, uy, uz, flags = limit_acceleration(
        ux, uy, uz, grav, g[G_VERT_MIN], g[G_TILT_MAX], g[G_ACCEL_MAX]
    )
    if int(g[G_FAMILY]) == FAMILY_SMALL_ANGLE:
        phi, theta, T = small_angle_attitude_cs(ux, uy, uz, yaw[0], yaw[1], m, grav)
    else:
        phi, theta, T = invert_thrust_attitude_cs(ux, uy, uz, yaw[0], yaw[1], m, grav)
    return phi, theta, T, ux, uy, uz, flags


@njit_internal
def outer_law_jet(law: int, g: np.ndarray, k: int, e1: Jet, e2: Jet, sdd_d: Jet) -> Jet:
    """Jet of :func:`outer_law`: the command and its first two time derivatives, from the jets
    of e1, e2 and s_d'' (same laws, same parameters)."""
    if law == LAW_PD:
        return jsub(jsub(sdd_d, jscale(g[k], e1)), jscale(g[k + 1], e2))
    if law == LAW_BACKSTEPPING:
        c, kappa, eta = g[k], g[k + 1], g[k + 2] + g[k + 3]
        zeta = jadd(e2, jscale(c, e1))
        lin = jsub(jsub(sdd_d, jscale(1.0 + c * kappa, e1)), jscale(c + kappa, e2))
        return jsub(lin, jscale(eta, jsat(jscale(eta / g[k + 4], zeta))))
    alpha = g[k]
    S = jadd(jscale(alpha, e1), e2)
    sat_s = jsat(jscale(1.0 / g[k + 3], S))
    if law == LAW_SMC:
        b = jabs(jsub(jscale(alpha, e2), sdd_d))
        beta = (b[0] + g[k + 1] + g[k + 2], b[1], b[2])
        return jscale(-1.0, jmul(beta, sat_s))
    return jsub(jsub(sdd_d, jscale(alpha, e2)), jscale(g[k + 1] + g[k + 2], sat_s))


@njit_internal
def limit_acceleration_jet(
    ux: Jet, uy: Jet, uz: Jet, g: float, vert_min: float, tan_tilt_max: float, accel_max: float
) -> tuple[Jet, Jet, Jet]:
    """Jets through :func:`limit_acceleration`: the branch taken is the one the values take
    (the same tests on the same numbers), differentiated."""
    zero = (0.0, 0.0, 0.0)
    az = (uz[0] + g, uz[1], uz[2])
    amin = vert_min + g
    if not az[0] >= amin:
        az = (amin, 0.0, 0.0)
    h2 = jadd(jmul(ux, ux), jmul(uy, uy))
    h = math.sqrt(h2[0])
    hmax = az[0] * tan_tilt_max
    scale = (1.0, 0.0, 0.0)
    tilt = h > hmax
    hs = h
    if tilt:
        scale = jdiv(jscale(tan_tilt_max, az), jsqrt(h2))  # h > hmax >= 0
        hs = h * (hmax / h)  # the value limit_acceleration tests, bit for bit
    if hs * hs + az[0] * az[0] > accel_max * accel_max:
        if az[0] >= accel_max:
            az, scale = (accel_max, 0.0, 0.0), zero
        elif h > 0.0:
            hs_j = jsqrt(jsub((accel_max * accel_max, 0.0, 0.0), jmul(az, az)))
            scale = jdiv(hs_j, jsqrt(h2))
        else:
            scale = zero
    elif not tilt:
        return ux, uy, (az[0] - g, az[1], az[2])
    return jmul(ux, scale), jmul(uy, scale), (az[0] - g, az[1], az[2])


@njit_internal
def attitude_rates(
    family: int, ux: Jet, uy: Jet, uz: Jet, psi_c: Jet, yaw: tuple[float, float], g: float
) -> tuple[float, float, float, float]:
    """(phid, phidd, thetad, thetadd) of the attitude map applied to an acceleration jet:
    eq. (10) corrected (:func:`invert_thrust_attitude`) or the small-angle map; yaw is
    (cos, sin) of psi_c's value."""
    cp, sp = jcos_sin(yaw[0], yaw[1], psi_c)
    y = jsub(jmul(ux, sp), jmul(uy, cp))
    a1 = jadd(jmul(ux, cp), jmul(uy, sp))
    if family == FAMILY_SMALL_ANGLE:
        return y[1] / g, y[2] / g, a1[1] / g, a1[2] / g
    az = (uz[0] + g, uz[1], uz[2])
    if not az[0] > 1e-9 * g:
        az = (1e-9 * g, 0.0, 0.0)
    phid, phidd = jatan2_rates(y, az)
    rho = jsqrt(jadd(jmul(y, y), jmul(az, az)))
    thetad, thetadd = jatan2_rates(a1, rho)
    return phid, phidd, thetad, thetadd


@njit_internal
def attitude_reference_derivatives(
    g: np.ndarray, pn: np.ndarray, s: np.ndarray, r: np.ndarray,
    T_c: float, phi_c: float, theta_c: float, cstate: np.ndarray,
    trig: tuple[float, float, float, float, float, float], yaw: tuple[float, float],
):
    """First and second time derivatives of (phi_c, theta_c): (phid, phidd, thetad, thetadd).

    Modes (G_DERIV): zero; flat (the attitude of the reference's own acceleration,
    differentiated through its jerk and snap); closed-loop (the whole position chain of
    eq. 10, limits included, differentiated along the motion the model predicts from the
    actual attitude, the body rates and the commanded thrust); filter (a critically damped
    second-order state-variable filter of bandwidth G_FILTER_WN). Flat and closed-loop are
    exact: second-order jets through the chain (:mod:`quadlaw.control._jets`).
    trig: :func:`quadlaw.model._euler_trig` of ``s``; yaw: (cos, sin) of r[3, 0].
    """
    mode = int(g[G_DERIV])
    if mode == DERIV_FILTER:
        wn, dt = g[G_FILTER_WN], g[G_DT]
        if cstate[C_INIT] == 0.0:
            cstate[C_FILT], cstate[C_FILT + 1] = phi_c, 0.0
            cstate[C_FILT + 2], cstate[C_FILT + 3] = theta_c, 0.0
            cstate[C_INIT] = 1.0
        p0, v0 = _filter_update(cstate, C_FILT, phi_c, wn, dt)
        p1, v1 = _filter_update(cstate, C_FILT + 2, theta_c, wn, dt)
        return v0, wn * wn * (phi_c - p0) - 2.0 * wn * v0, v1, wn * wn * (theta_c - p1) - 2.0 * wn * v1
    if mode != DERIV_FLAT and mode != DERIV_CLOSED_LOOP:
        return 0.0, 0.0, 0.0, 0.0
    family = int(g[G_FAMILY])
    grav = pn[P_G]
    psi_c = (r[3, 0], r[3, 1], r[3, 2])
    if mode == DERIV_FLAT:
        return attitude_rates(
            family, (r[0, 2], r[0, 3], r[0, 4]), (r[1, 2], r[1, 3], r[1, 4]), (r[2, 2], r[2, 3], r[2, 4]),
            psi_c, yaw, grav,
        )
    # Model-predicted acceleration and jerk: the commanded thrust along the actual thrust
    # axis b3 = R e3, and b3' = R (w x e3) = R [q, -p, 0] with the thrust held.
    cf, sf, ct, st, cp, sp = trig
    wx, wy, _ = _body_rates_cs(cf, sf, ct, st, s[9], s[10], s[11])
    t_over_m = T_c / pn[P_MASS]
    b1, b2, b3 = _rotation_columns_cs(cf, sf, ct, st, cp, sp)
    law = int(g[G_POS_LAW])
    ux = uy = uz = (0.0, 0.0, 0.0)
    for j in range(3):
        a = b3[j] * t_over_m - (grav if j == 2 else 0.0)
        jerk = (b1[j] * wy - b2[j] * wx) * t_over_m
        e1 = (s[j] - r[j, 0], s[6 + j] - r[j, 1], a - r[j, 2])
        e2 = (s[6 + j] - r[j, 1], a - r[j, 2], jerk - r[j, 3])
        uj = outer_law_jet(law, g, G_CHAN + j * CHAN_SIZE, e1, e2, (r[j, 2], r[j, 3], r[j, 4]))
        uj = (uj[0] - g[G_KI + j] * cstate[C_INT + j], uj[1], uj[2])  # integrals held
        if j == 0:
            ux = uj
        elif j == 1:
            uy = uj
        else:
            uz = uj
    ux, uy, uz = limit_acceleration_jet(ux, uy, uz, grav, g[G_VERT_MIN], g[G_TILT_MAX], g[G_ACCEL_MAX])
    return attitude_rates(family, ux, uy, uz, psi_c, yaw, grav)


@njit_internal
def _filter_update(cstate: np.ndarray, k: int, target: float, wn: float, dt: float) -> tuple[float, float]:
    """One semi-implicit Euler step (stable for wn dt < 1) of the critically damped filter
    whose (position, velocity) live at cstate[k : k + 2]; returns the new pair."""
    p, v = cstate[k], cstate[k + 1]
    v = v + dt * (wn * wn * (target - p) - 2.0 * wn * v)
    p = p + dt * v
    cstate[k], cstate[k + 1] = p, v
    return p, v


@njit_internal
def _se3_step(
    g: np.ndarray, pn: np.ndarray, s: np.ndarray, r: np.ndarray, wrench: np.ndarray,
    aux: np.ndarray, ws: np.ndarray, wm: np.ndarray,
):
    """Geometric tracking controller on SE(3) (Lee, Leok & McClamroch 2010), z up.

    u = a_d - kx e_x - kv e_v (then the same explicit limits), F = m (u + g e3),
    b3_d = F/|F|, b1 from the desired yaw, T = F . b3, M = -kR e_R - kw e_w + w x J w,
    e_R = vee(R_d^T R - R^T R_d)/2, e_w = w - R^T R_d w_d with w_d from the reference jerk.
    Gains are per unit mass/inertia (kx, kv in 1/s^2, 1/s; kR, kw in 1/s^2, 1/s).
    """
    m, grav = pn[P_MASS], pn[P_G]
    J = pn[P_J : P_J + 9]
    u0 = ws[0:3]
    for j in range(3):
        u0[j] = r[j, 2] - g[G_SE3 + j] * (s[j] - r[j, 0]) - g[G_SE3 + 3 + j] * (s[6 + j] - r[j, 1])
    ux, uy, uz, flags = limit_acceleration(
        u0[0], u0[1], u0[2], grav, g[G_VERT_MIN], g[G_TILT_MAX], g[G_ACCEL_MAX]
    )
    fx, fy, fz = m * ux, m * uy, m * (uz + grav)
    fn = math.sqrt(fx * fx + fy * fy + fz * fz)
    b3x, b3y, b3z = fx / fn, fy / fn, fz / fn
    psi_d = r[3, 0]
    c1x, c1y = math.cos(psi_d), math.sin(psi_d)
    # b2_d = b3_d x b1_c / |.|, b1_d = b2_d x b3_d
    b2x, b2y, b2z = -b3z * c1y, b3z * c1x, b3x * c1y - b3y * c1x
    n2 = math.sqrt(b2x * b2x + b2y * b2y + b2z * b2z)
    b2x, b2y, b2z = b2x / n2, b2y / n2, b2z / n2
    b1x, b1y, b1z = b2y * b3z - b2z * b3y, b2z * b3x - b2x * b3z, b2x * b3y - b2y * b3x
    Rd = wm[0]
    Rd[0, 0], Rd[1, 0], Rd[2, 0] = b1x, b1y, b1z
    Rd[0, 1], Rd[1, 1], Rd[2, 1] = b2x, b2y, b2z
    Rd[0, 2], Rd[1, 2], Rd[2, 2] = b3x, b3y, b3z
    R = wm[1]
    _rotation_into(s[3], s[4], s[5], R)
    RtRd = wm[2]  # R^T R_d
    for i in range(3):
        for j in range(3):
            RtRd[i, j] = R[0, i] * Rd[0, j] + R[1, i] * Rd[1, j] + R[2, i] * Rd[2, j]
    # E = R_d^T R - R^T R_d = RtRd^T - RtRd; e_R = vee(E) / 2
    eR = (
        0.5 * (RtRd[1, 2] - RtRd[2, 1]),
        0.5 * (RtRd[2, 0] - RtRd[0, 2]),
        0.5 * (RtRd[0, 1] - RtRd[1, 0]),
    )
    wx, wy, wz = _body_rates(s[3], s[4], s[9], s[10], s[11])
    # Desired body rates from differential flatness (Mellinger & Kumar 2011) with the
    # reference jerk: h = (m / |F|) (j - (b3_d . j) b3_d), w_d = (-h . b2_d, h . b1_d, psi_d' b3_d,z).
    jx, jy, jz = r[0, 3], r[1, 3], r[2, 3]
    jb = jx * b3x + jy * b3y + jz * b3z
    hx, hy, hz = (m / fn) * (jx - jb * b3x), (m / fn) * (jy - jb * b3y), (m / fn) * (jz - jb * b3z)
    wd0 = -(hx * b2x + hy * b2y + hz * b2z)
    wd1 = hx * b1x + hy * b1y + hz * b1z
    wd2 = r[3, 1] * b3z
    ew = (
        wx - (RtRd[0, 0] * wd0 + RtRd[0, 1] * wd1 + RtRd[0, 2] * wd2),
        wy - (RtRd[1, 0] * wd0 + RtRd[1, 1] * wd1 + RtRd[1, 2] * wd2),
        wz - (RtRd[2, 0] * wd0 + RtRd[2, 1] * wd1 + RtRd[2, 2] * wd2),
    )
    b3a = (R[0, 2], R[1, 2], R[2, 2])  # actual thrust axis b3 = R e3
    wrench[0] = fx * b3a[0] + fy * b3a[1] + fz * b3a[2]
    hx = J[0] * wx + J[1] * wy + J[2] * wz
    hy = J[3] * wx + J[4] * wy + J[5] * wz
    hz = J[6] * wx + J[7] * wy + J[8] * wz
    ax = -g[G_SE3 + 6] * eR[0] - g[G_SE3 + 9] * ew[0]
    ay = -g[G_SE3 + 7] * eR[1] - g[G_SE3 + 10] * ew[1]
    az = -g[G_SE3 + 8] * eR[2] - g[G_SE3 + 11] * ew[2]
    wrench[1] = J[0] * ax + J[1] * ay + J[2] * az + (wy * hz - wz * hy)
    wrench[2] = J[3] * ax + J[4] * ay + J[5] * az + (wz * hx - wx * hz)
    wrench[3] = J[6] * ax + J[7] * ay + J[8] * az + (wx * hy - wy * hx)
    aux[AUX_PHI_C] = math.asin(min(1.0, max(-1.0, Rd[2, 1])))
    aux[AUX_THETA_C] = math.atan2(-Rd[2, 0], Rd[2, 2])
    aux[AUX_PSI_C] = psi_d
    aux[AUX_FLAGS] = flags


@njit_internal
def controller_step(
    g: np.ndarray, pn: np.ndarray, t: float, s: np.ndarray, r: np.ndarray,
    cstate: np.ndarray, wrench: np.ndarray, aux: np.ndarray, ws: np.ndarray, wm: np.ndarray,
) -> None:
    """One control sample of any built-in family: write the commanded wrench (4,) and
    diagnostics aux (AUX_SIZE,).

    g: gains vector (layout G_*); pn: the controller's nominal packed parameters;
    s: (12,) state as measured; r: (4, 5) reference at t; cstate: controller state (C_*);
    ws: (WS_SIZE,) and wm: (WM_SIZE, 3, 3) scratch. (The simulator calls the
    family's own step, so that a flight compiles only the family it flies.)
    """
    if int(g[G_FAMILY]) == FAMILY_SE3:
        _se3_step(g, pn, s, r, wrench, aux, ws, wm)
    else:
        cascade_step(g, pn, t, s, r, cstate, wrench, aux, _euler_trig(s))


@njit_internal
def cascade_step(
    g: np.ndarray, pn: np.ndarray, t: float, s: np.ndarray, r: np.ndarray,
    cstate: np.ndarray, wrench: np.ndarray, aux: np.ndarray,
    trig: tuple[float, float, float, float, float, float],
) -> None:
    """One control sample of the cascade families (exact FL, eqs. 10-11, or the small-angle
    PID): position law, limits, attitude map, attitude law, torque map. Arguments as for
    :func:`controller_step`; trig is :func:`quadlaw.model._euler_trig` of ``s`` (shared with
    the plant when the controller sees the true state).
    """
    family = int(g[G_FAMILY])
    yaw = (math.cos(r[3, 0]), math.sin(r[3, 0]))  # shared by the map and its derivatives
    phi_c, theta_c, T, ux, uy, uz, flags = _position_chain(g, pn, s, r, cstate, yaw)
    phid_c, phidd_c, thetad_c, thetadd_c = attitude_reference_derivatives(
        g, pn, s, r, T, phi_c, theta_c, cstate, trig, yaw
    )
    # Integral action (small-angle cascade) with anti-windup: integrate only while unlimited.
    # Updated after the derivatives so that they see the integral phi_c was computed with.
    # Conditional integration: only within G_I_BAND of the reference (anti-windup on steps).
    if family == FAMILY_SMALL_ANGLE and flags == 0:
        imax, dt, band = g[G_I_MAX], g[G_DT], g[G_I_BAND]
        for j in range(3):
            e = s[j] - r[j, 0]
            if g[G_KI + j] != 0.0 and abs(e) < band:
                cstate[C_INT + j] = min(imax, max(-imax, cstate[C_INT + j] + dt * e))
    law = int(g[G_ATT_LAW])
    k = G_CHAN + 3 * CHAN_SIZE
    u_phi = outer_law(law, g, k, s[3] - phi_c, s[9] - phid_c, phidd_c)
    u_theta = outer_law(law, g, k + CHAN_SIZE, s[4] - theta_c, s[10] - thetad_c, thetadd_c)
    u_psi = outer_law(law, g, k + 2 * CHAN_SIZE, wrap_angle(s[5] - r[3, 0]), s[11] - r[3, 1], r[3, 2])
    wrench[0] = T
    J = pn[P_J : P_J + 9]
    if family == FAMILY_FL:
        invert_torque_cs(s, trig, u_phi, u_theta, u_psi, J, wrench, 1)
    else:  # small-angle cascade: tau = J u_eta (R_omega = I, no Coriolis term)
        wrench[1] = J[0] * u_phi + J[1] * u_theta + J[2] * u_psi
        wrench[2] = J[3] * u_phi + J[4] * u_theta + J[5] * u_psi
        wrench[3] = J[6] * u_phi + J[7] * u_theta + J[8] * u_psi
    aux[AUX_PHI_C], aux[AUX_THETA_C], aux[AUX_PSI_C] = phi_c, theta_c, r[3, 0]
    aux[AUX_FLAGS] = flags
