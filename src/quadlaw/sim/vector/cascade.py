"""The fl family's control sample (exact feedback linearization, eqs. (10)-(11)) on one lane
of a block, as a pipeline of stages: ``control/families/cascade.py``'s ``_cascade`` for the
fl family, its limits, eq. (10)'s inversion, the commanded attitude's derivatives (modes zero,
flat, closed-loop and bounded) and eq. (11)'s torque map, with every branch a blend and the
vectorizable trig; the same operations in the same order, so a lane differs from the scalar
step only by the trig's last bits.

The stages pass their results through the block's cascade fields (:mod:`.block`: ``le``,
``lu``, ``je``, ``ju``, ``cas``), so that the outer laws (:mod:`.laws`), which the kernel
chooses once per block, sit between them as stages of their own:

    position_inputs -> law values (x y z) -> thrust_attitude
    -> [closed_loop_inputs -> law jets -> closed_loop_rates (-> bound_rates)] | flat_rates | zero_rates
    -> attitude_inputs -> law values (phi theta psi) -> torque
"""

from __future__ import annotations

import math

import numpy as np

from ..._blend import blend, keep
from ..._jit import njit_inline
from ..._trig import ATAN_SMALL, atan2_of, atan2_small_of, sincos
from ...control.families.base import (
    AUX_FLAGS,
    AUX_PHI_C,
    AUX_PSI_C,
    AUX_THETA_C,
    G_ACCEL_MAX,
    G_TILT_MAX,
    G_VERT_MIN,
)
from ...control.families.cascade import (
    G_ABLATE,
    G_ANGLE_MAX,
    G_DT,
    G_FF_ACCEL_MAX,
    G_FF_RATE_MAX,
    G_FILTER_WN,
    G_I_BAND,
    G_I_MAX,
    G_KI,
)
from ...control.families.limits import LIMIT_ANGLE
from ...plant.params import P_G, P_J, P_MASS
from .block import (
    F_AT,
    F_AUX,
    F_CAS,
    F_CI,
    F_FILT,
    F_FREADY,
    F_GAINS,
    F_JE,
    F_JU,
    F_LE,
    F_LU,
    F_PN,
    F_REF,
    F_TRIG,
    F_U,
    F_Y,
    LANES,
)
from .jets import jadd, jatan2_rates, jblend, jcos_sin, jdiv, jmul, jscale, jsqrt, jsub
from .se3 import limit_acceleration

L = LANES
# the cas field: cos/sin of the commanded yaw, the commanded attitude and thrust, the limits'
# flags, the commanded roll and pitch's derivatives
CAS_CP, CAS_SP, CAS_PHI, CAS_THETA, CAS_T, CAS_FLAGS, CAS_PHID, CAS_PHIDD, CAS_THETAD, CAS_THETADD = range(10)


@njit_inline
def _r(w, l: int, a: int, b: int) -> float:
    """Reference sample entry (channel a = x y z yaw, derivative order b)."""
    return w[(F_REF + 5 * a + b) * L + l]


@njit_inline
def _g(w, l: int, k: int) -> float:
    return w[(F_GAINS + k) * L + l]


@njit_inline
def _cas(w, l: int, k: int) -> float:
    return w[(F_CAS + k) * L + l]


@njit_inline
def _set_cas(w, l: int, k: int, v: float) -> None:
    w[(F_CAS + k) * L + l] = v


@njit_inline
def position_inputs(w, l: int) -> None:
    """cos/sin of the commanded yaw, and the position law's inputs: e1 = p - p_d, e2 = v - v_d,
    s_d'' = a_d on x y z."""
    sp, cp = sincos(_r(w, l, 3, 0))
    _set_cas(w, l, CAS_CP, cp)
    _set_cas(w, l, CAS_SP, sp)
    for c in range(3):
        w[(F_LE + c) * L + l] = w[(F_Y + c) * L + l] - _r(w, l, c, 0)
        w[(F_LE + 3 + c) * L + l] = w[(F_Y + 6 + c) * L + l] - _r(w, l, c, 1)
        w[(F_LE + 6 + c) * L + l] = _r(w, l, c, 2)


@njit_inline
def invert_thrust_attitude(ux: float, uy: float, uz: float, cp: float, sp: float, m: float, g: float):
    """``fl.invert_thrust_attitude_cs``, eq. (10) corrected (E6-E8), but for its two atan2:
    (y, az, a1, rho, T_c) with phi_c = atan2(y, az) and theta_c = atan2(a1, rho)."""
    az = uz + g
    az = blend(not az > 1e-9 * g, 1e-9 * g, az)
    y = ux * sp - uy * cp
    a1 = ux * cp + uy * sp
    rho = math.sqrt(y * y + az * az)
    T = m * math.sqrt(a1 * a1 + rho * rho)
    return y, az, a1, rho, T


@njit_inline
def thrust_attitude(w, l: int) -> int:
    """The position law's output less the integral action, the explicit limits, eq. (10):
    T_c and the limits' flags into the cas field, phi_c's and theta_c's atan2 arguments
    (quotient, y, x) into the at field, from which :func:`attitude_angles` or
    :func:`attitude_angles_small` makes the angles. Returns how many of the two quotients lie
    in atan's first range."""
    m, g = w[(F_PN + P_MASS) * L + l], w[(F_PN + P_G) * L + l]
    ux = w[F_LU * L + l] - _g(w, l, G_KI) * w[F_CI * L + l]
    uy = w[(F_LU + 1) * L + l] - _g(w, l, G_KI + 1) * w[(F_CI + 1) * L + l]
    uz = w[(F_LU + 2) * L + l] - _g(w, l, G_KI + 2) * w[(F_CI + 2) * L + l]
    ux, uy, uz, flags = limit_acceleration(ux, uy, uz, g, _g(w, l, G_VERT_MIN), _g(w, l, G_TILT_MAX), _g(w, l, G_ACCEL_MAX))
    y, az, a1, rho, T = invert_thrust_attitude(ux, uy, uz, _cas(w, l, CAS_CP), _cas(w, l, CAS_SP), m, g)
    q_phi, q_theta = y / az, a1 / rho
    # phi_c's (q, y, x) then theta_c's, each in the lanes after the other's: the angles are
    # made as 2 * LANES slots in one loop (one copy of atan2's code, not two)
    q = F_AT * L + l
    w[q], w[q + L] = q_phi, q_theta
    w[q + 2 * L], w[q + 3 * L] = y, a1
    w[q + 4 * L], w[q + 5 * L] = az, rho
    _set_cas(w, l, CAS_T, T)
    _set_cas(w, l, CAS_FLAGS, float(flags))
    return (1 if abs(q_phi) < ATAN_SMALL else 0) + (1 if abs(q_theta) < ATAN_SMALL else 0)


@njit_inline
def attitude_angles(w, i: int) -> None:
    """Slot i of 2 * LANES of the commanded roll and pitch (eq. (10)): lane i's phi_c for
    i < LANES, lane i - LANES's theta_c beyond (cas's phi_c and theta_c entries, and the at
    field's arguments, are consecutive), atan's every range blended."""
    q = F_AT * L + i
    w[(F_CAS + CAS_PHI) * L + i] = atan2_of(w[q], w[q + 2 * L], w[q + 4 * L])


@njit_inline
def attitude_angles_small(w, i: int) -> None:
    """:func:`attitude_angles` when every slot of the block is in atan's first range (the same
    bits, without the other ranges' work)."""
    q = F_AT * L + i
    w[(F_CAS + CAS_PHI) * L + i] = atan2_small_of(w[q], w[q + 2 * L], w[q + 4 * L])


@njit_inline
def closed_loop_inputs(w, l: int) -> None:
    """The position law's jet inputs along the motion the model predicts (``cascade.
    attitude_reference_derivatives``): the commanded thrust along the actual thrust axis b3,
    b3' = R_WB [q, -p, 0], e1 = (e, e', e''), e2 = (e', e'', e'''), s_d'' = (a_d, j_d, s_d)."""
    cf, sf = w[F_TRIG * L + l], w[(F_TRIG + 1) * L + l]
    ct, st = w[(F_TRIG + 2) * L + l], w[(F_TRIG + 3) * L + l]
    cp, sp = w[(F_TRIG + 4) * L + l], w[(F_TRIG + 5) * L + l]
    phid, thetad, psid = w[(F_Y + 9) * L + l], w[(F_Y + 10) * L + l], w[(F_Y + 11) * L + l]
    wBx, wBy = ct * phid - st * cf * psid, thetad + sf * psid  # eq. (3)
    t_over_m = _cas(w, l, CAS_T) / w[(F_PN + P_MASS) * L + l]
    g = w[(F_PN + P_G) * L + l]
    b1 = (cp * ct - sf * sp * st, ct * sp + cp * sf * st, -cf * st)  # R_WB's columns, eq. (1) corrected
    b2 = (-cf * sp, cf * cp, sf)
    b3 = (cp * st + ct * sf * sp, sp * st - cp * ct * sf, cf * ct)
    for j in range(3):
        a = b3[j] * t_over_m - blend(j == 2, g, 0.0)
        jerk = (b1[j] * wBy - b2[j] * wBx) * t_over_m
        p, v = w[(F_Y + j) * L + l], w[(F_Y + 6 + j) * L + l]
        q = F_JE + 3 * j
        w[q * L + l] = p - _r(w, l, j, 0)
        w[(q + 1) * L + l] = v - _r(w, l, j, 1)
        w[(q + 2) * L + l] = a - _r(w, l, j, 2)
        q += 9
        w[q * L + l] = v - _r(w, l, j, 1)
        w[(q + 1) * L + l] = a - _r(w, l, j, 2)
        w[(q + 2) * L + l] = jerk - _r(w, l, j, 3)
        q += 9
        w[q * L + l] = _r(w, l, j, 2)
        w[(q + 1) * L + l] = _r(w, l, j, 3)
        w[(q + 2) * L + l] = _r(w, l, j, 4)


@njit_inline
def limit_acceleration_jet(ux, uy, uz, g: float, vert_min: float, tan_tilt_max: float, accel_max: float):
    """``limits.limit_acceleration_jet`` without branches: each case's jet computed and
    selected by the same tests on the same numbers."""
    zero = (0.0, 0.0, 0.0)
    az0 = uz[0] + g
    amin = vert_min + g
    az = jblend(not az0 >= amin, (amin, 0.0, 0.0), (az0, uz[1], uz[2]))
    h2 = jadd(jmul(ux, ux), jmul(uy, uy))
    h = math.sqrt(h2[0])
    hmax = az[0] * tan_tilt_max
    tilt = h > hmax
    sh = jsqrt(h2)
    scale = jblend(tilt, jdiv(jscale(tan_tilt_max, az), sh), (1.0, 0.0, 0.0))
    hs = blend(tilt, h * (hmax / h), h)
    thrust = hs * hs + az[0] * az[0] > accel_max * accel_max
    top = az[0] >= accel_max
    trimmed = jblend(h > 0.0, jdiv(jsqrt(jsub((accel_max * accel_max, 0.0, 0.0), jmul(az, az))), sh), zero)
    scale = jblend(thrust, jblend(top, zero, trimmed), scale)
    az = jblend(thrust & top, (accel_max, 0.0, 0.0), az)
    scaled = thrust | tilt
    return (jblend(scaled, jmul(ux, scale), ux), jblend(scaled, jmul(uy, scale), uy), (az[0] - g, az[1], az[2]))


@njit_inline
def _attitude_rates(w, l: int, ux, uy, uz, g: float):
    """``fl.attitude_rates``: (phid, phidd, thetad, thetadd) of eq. (10)'s attitude map applied
    to an acceleration jet, the commanded yaw's jet from the reference."""
    cp, sp = jcos_sin(_cas(w, l, CAS_CP), _cas(w, l, CAS_SP), (_r(w, l, 3, 0), _r(w, l, 3, 1), _r(w, l, 3, 2)))
    y = jsub(jmul(ux, sp), jmul(uy, cp))
    a1 = jadd(jmul(ux, cp), jmul(uy, sp))
    az = jblend(not uz[0] + g > 1e-9 * g, (1e-9 * g, 0.0, 0.0), (uz[0] + g, uz[1], uz[2]))
    phid, phidd = jatan2_rates(y, az)
    rho = jsqrt(jadd(jmul(y, y), jmul(az, az)))
    thetad, thetadd = jatan2_rates(a1, rho)
    return phid, phidd, thetad, thetadd


@njit_inline
def _set_rates(w, l: int, phid: float, phidd: float, thetad: float, thetadd: float) -> None:
    _set_cas(w, l, CAS_PHID, phid)
    _set_cas(w, l, CAS_PHIDD, phidd)
    _set_cas(w, l, CAS_THETAD, thetad)
    _set_cas(w, l, CAS_THETADD, thetadd)


@njit_inline
def _limited_jets(w, l: int, g: float):
    """The law's jets less the (held) integral action, through the limits' jet: (ux, uy, uz)."""
    ux = (w[F_JU * L + l] - _g(w, l, G_KI) * w[F_CI * L + l], w[(F_JU + 1) * L + l], w[(F_JU + 2) * L + l])
    uy = (w[(F_JU + 3) * L + l] - _g(w, l, G_KI + 1) * w[(F_CI + 1) * L + l], w[(F_JU + 4) * L + l],
          w[(F_JU + 5) * L + l])
    uz = (w[(F_JU + 6) * L + l] - _g(w, l, G_KI + 2) * w[(F_CI + 2) * L + l], w[(F_JU + 7) * L + l],
          w[(F_JU + 8) * L + l])
    return limit_acceleration_jet(ux, uy, uz, g, _g(w, l, G_VERT_MIN), _g(w, l, G_TILT_MAX), _g(w, l, G_ACCEL_MAX))


@njit_inline
def closed_loop_rates(w, l: int) -> None:
    """The closed-loop mode: the law's jets less the (held) integral action, through the
    limits' jet and eq. (10)'s attitude map."""
    g = w[(F_PN + P_G) * L + l]
    ux, uy, uz = _limited_jets(w, l, g)
    phid, phidd, thetad, thetadd = _attitude_rates(w, l, ux, uy, uz, g)
    _set_rates(w, l, phid, phidd, thetad, thetadd)


@njit_inline
def _small_attitude_rates(w, l: int, ux, uy, g: float):
    """``small_angle.attitude_rates``: (phid, phidd, thetad, thetadd) of the small-angle map
    applied to an acceleration jet, the commanded yaw's jet from the reference."""
    cp, sp = jcos_sin(_cas(w, l, CAS_CP), _cas(w, l, CAS_SP), (_r(w, l, 3, 0), _r(w, l, 3, 1), _r(w, l, 3, 2)))
    y = jsub(jmul(ux, sp), jmul(uy, cp))
    a1 = jadd(jmul(ux, cp), jmul(uy, sp))
    return y[1] / g, y[2] / g, a1[1] / g, a1[2] / g


@njit_inline
def _set_clamped_rates(w, l: int, phid: float, phidd: float, thetad: float, thetadd: float) -> None:
    """``cascade._clamped_rates`` for the small-angle family: the rates of a commanded angle
    held at its clamp (angle_max > 0: each angle; < 0: the total tilt; 0: none) set to zero."""
    amax = _g(w, l, G_ANGLE_MAX)
    phi_c, theta_c = _cas(w, l, CAS_PHI), _cas(w, l, CAS_THETA)
    tilt = (amax < 0.0) & (math.sqrt(phi_c * phi_c + theta_c * theta_c) >= -amax * (1.0 - 1e-12))
    hold_phi = tilt | ((amax > 0.0) & (abs(phi_c) >= amax))
    hold_theta = tilt | ((amax > 0.0) & (abs(theta_c) >= amax))
    _set_rates(w, l, blend(hold_phi, 0.0, phid), blend(hold_phi, 0.0, phidd), blend(hold_theta, 0.0, thetad),
               blend(hold_theta, 0.0, thetadd))


@njit_inline
def small_closed_loop_rates(w, l: int) -> None:
    """The closed-loop mode of the small-angle family: the limited jets through its map, then
    its clamp's hold."""
    g = w[(F_PN + P_G) * L + l]
    ux, uy, _ = _limited_jets(w, l, g)
    phid, phidd, thetad, thetadd = _small_attitude_rates(w, l, ux, uy, g)
    _set_clamped_rates(w, l, phid, phidd, thetad, thetadd)


@njit_inline
def small_flat_rates(w, l: int) -> None:
    """The flat mode of the small-angle family: the reference's acceleration jet through its
    map, then its clamp's hold."""
    g = w[(F_PN + P_G) * L + l]
    ux = (_r(w, l, 0, 2), _r(w, l, 0, 3), _r(w, l, 0, 4))
    uy = (_r(w, l, 1, 2), _r(w, l, 1, 3), _r(w, l, 1, 4))
    phid, phidd, thetad, thetadd = _small_attitude_rates(w, l, ux, uy, g)
    _set_clamped_rates(w, l, phid, phidd, thetad, thetadd)


@njit_inline
def filter_rates(w, l: int) -> None:
    """The filter mode (``cascade.attitude_reference_derivatives``): a critically damped
    second-order filter of bandwidth filter_wn (rad/s) on phi_c and theta_c, one semi-implicit
    Euler step of dt per sample (``cascade._filter_update``), set to (phi_c, 0), (theta_c, 0)
    on its first sample; the rates are its velocity and acceleration."""
    wn, dt = _g(w, l, G_FILTER_WN), _g(w, l, G_DT)
    phi_c, theta_c = _cas(w, l, CAS_PHI), _cas(w, l, CAS_THETA)
    ready = w[F_FREADY * L + l] != 0.0
    q = F_FILT * L + l
    p0, v0 = blend(ready, w[q], phi_c), blend(ready, w[q + L], 0.0)
    p1, v1 = blend(ready, w[q + 2 * L], theta_c), blend(ready, w[q + 3 * L], 0.0)
    v0 = v0 + dt * (wn * wn * (phi_c - p0) - 2.0 * wn * v0)
    p0 = p0 + dt * v0
    v1 = v1 + dt * (wn * wn * (theta_c - p1) - 2.0 * wn * v1)
    p1 = p1 + dt * v1
    w[q], w[q + L], w[q + 2 * L], w[q + 3 * L] = p0, v0, p1, v1
    w[F_FREADY * L + l] = 1.0
    _set_rates(w, l, v0, wn * wn * (phi_c - p0) - 2.0 * wn * v0, v1, wn * wn * (theta_c - p1) - 2.0 * wn * v1)


@njit_inline
def _clip(v: float, vmax: float) -> float:
    """``cascade._clip``: v clipped to [-vmax, vmax], a NaN kept."""
    return blend(v > vmax, vmax, blend(v < -vmax, -vmax, v))


@njit_inline
def bound_rates(w, l: int) -> None:
    """The bounded mode on top of the closed-loop rates: each rate clipped to ff_rate_max,
    each acceleration to ff_accel_max (``cascade._bounded_rates``)."""
    rmax, amax = _g(w, l, G_FF_RATE_MAX), _g(w, l, G_FF_ACCEL_MAX)
    _set_cas(w, l, CAS_PHID, _clip(_cas(w, l, CAS_PHID), rmax))
    _set_cas(w, l, CAS_PHIDD, _clip(_cas(w, l, CAS_PHIDD), amax))
    _set_cas(w, l, CAS_THETAD, _clip(_cas(w, l, CAS_THETAD), rmax))
    _set_cas(w, l, CAS_THETADD, _clip(_cas(w, l, CAS_THETADD), amax))


@njit_inline
def flat_rates(w, l: int) -> None:
    """The flat mode: the attitude of the reference's own acceleration, through its jerk and snap."""
    g = w[(F_PN + P_G) * L + l]
    ux = (_r(w, l, 0, 2), _r(w, l, 0, 3), _r(w, l, 0, 4))
    uy = (_r(w, l, 1, 2), _r(w, l, 1, 3), _r(w, l, 1, 4))
    uz = (_r(w, l, 2, 2), _r(w, l, 2, 3), _r(w, l, 2, 4))
    phid, phidd, thetad, thetadd = _attitude_rates(w, l, ux, uy, uz, g)
    _set_rates(w, l, phid, phidd, thetad, thetadd)


@njit_inline
def zero_rates(w, l: int) -> None:
    """The zero mode: no feedforward of the commanded attitude's motion."""
    _set_rates(w, l, 0.0, 0.0, 0.0, 0.0)


@njit_inline
def wrap_angle(a: float) -> float:
    """``cascade.wrap_angle``: a wrapped to (-pi, pi] (errata section 4), to the bit. There
    ``math.ceil`` returns an int64, converted back to a double: on x86 +0.0 for a ceiling of
    -0.0, and -2^63 for nan and beyond +-2^63. Here the same numbers by blends of the double
    ceiling: AVX2 has no packed conversion of doubles to 64-bit integers, and the lane loop's
    round trip was eight scalar conversions."""
    c = np.ceil((a - math.pi) / (2.0 * math.pi))
    c = blend(abs(c) < 2.0**63, c + 0.0, -(2.0**63))
    return a - 2.0 * math.pi * c


@njit_inline
def attitude_inputs(w, l: int) -> None:
    """The attitude law's inputs on phi theta psi: errors to the commanded attitude and its
    derivatives (the yaw error wrapped), and the fed-forward accelerations."""
    phi, theta, psi = w[(F_Y + 3) * L + l], w[(F_Y + 4) * L + l], w[(F_Y + 5) * L + l]
    phid, thetad, psid = w[(F_Y + 9) * L + l], w[(F_Y + 10) * L + l], w[(F_Y + 11) * L + l]
    w[F_LE * L + l] = phi - _cas(w, l, CAS_PHI)
    w[(F_LE + 1) * L + l] = theta - _cas(w, l, CAS_THETA)
    w[(F_LE + 2) * L + l] = wrap_angle(psi - _r(w, l, 3, 0))
    w[(F_LE + 3) * L + l] = phid - _cas(w, l, CAS_PHID)
    w[(F_LE + 4) * L + l] = thetad - _cas(w, l, CAS_THETAD)
    w[(F_LE + 5) * L + l] = psid - _r(w, l, 3, 1)
    w[(F_LE + 6) * L + l] = _cas(w, l, CAS_PHIDD)
    w[(F_LE + 7) * L + l] = _cas(w, l, CAS_THETADD)
    w[(F_LE + 8) * L + l] = _r(w, l, 3, 2)


@njit_inline
def torque(w, l: int) -> None:
    """eq. (11) (``fl.invert_torque_cs``): tau_B = w_B x J w_B + J (A + R_omega u_eta) from the
    attitude law's output; the wrench [T_c, tau_B] into u, the diagnostics into aux."""
    cf, sf = w[F_TRIG * L + l], w[(F_TRIG + 1) * L + l]
    ct, st = w[(F_TRIG + 2) * L + l], w[(F_TRIG + 3) * L + l]
    phid, thetad, psid = w[(F_Y + 9) * L + l], w[(F_Y + 10) * L + l], w[(F_Y + 11) * L + l]
    up, ut, us = w[F_LU * L + l], w[(F_LU + 1) * L + l], w[(F_LU + 2) * L + l]
    wBx, wBy, wBz = ct * phid - st * cf * psid, thetad + sf * psid, st * phid + cf * ct * psid  # eq. (3)
    j = (F_PN + P_J) * L + l
    J0, J1, J2 = w[j], w[j + L], w[j + 2 * L]
    J3, J4, J5 = w[j + 3 * L], w[j + 4 * L], w[j + 5 * L]
    J6, J7, J8 = w[j + 6 * L], w[j + 7 * L], w[j + 8 * L]
    hx = J0 * wBx + J1 * wBy + J2 * wBz
    hy = J3 * wBx + J4 * wBy + J5 * wBz
    hz = J6 * wBx + J7 * wBy + J8 * wBz
    a0 = sf * st * phid * psid - ct * cf * thetad * psid - st * thetad * phid  # A, eq. (4)
    a1 = cf * phid * psid
    a2 = -sf * ct * phid * psid - st * cf * thetad * psid + ct * thetad * phid
    v0 = a0 + ct * up - st * cf * us
    v1 = a1 + ut + sf * us
    v2 = a2 + st * up + cf * ct * us
    w[F_U * L + l] = _cas(w, l, CAS_T)
    w[(F_U + 1) * L + l] = (wBy * hz - wBz * hy) + J0 * v0 + J1 * v1 + J2 * v2
    w[(F_U + 2) * L + l] = (wBz * hx - wBx * hz) + J3 * v0 + J4 * v1 + J5 * v2
    w[(F_U + 3) * L + l] = (wBx * hy - wBy * hx) + J6 * v0 + J7 * v1 + J8 * v2
    w[(F_AUX + AUX_PHI_C) * L + l] = _cas(w, l, CAS_PHI)
    w[(F_AUX + AUX_THETA_C) * L + l] = _cas(w, l, CAS_THETA)
    w[(F_AUX + AUX_PSI_C) * L + l] = _r(w, l, 3, 0)
    w[(F_AUX + AUX_FLAGS) * L + l] = _cas(w, l, CAS_FLAGS)


@njit_inline
def torque_ablated(w, l: int) -> None:
    """eq. (11) with Remark 1's terms named by the bits of ablate removed (``fl.
    invert_torque_ablated_cs``: 1 the A term, 2 R_omega, 4 the gyroscopic term), each a blend
    of the same operations."""
    bits = int(_g(w, l, G_ABLATE))
    no_a, no_r, no_c = (bits & 1) != 0, (bits & 2) != 0, (bits & 4) != 0
    cf, sf = w[F_TRIG * L + l], w[(F_TRIG + 1) * L + l]
    ct, st = w[(F_TRIG + 2) * L + l], w[(F_TRIG + 3) * L + l]
    phid, thetad, psid = w[(F_Y + 9) * L + l], w[(F_Y + 10) * L + l], w[(F_Y + 11) * L + l]
    up, ut, us = w[F_LU * L + l], w[(F_LU + 1) * L + l], w[(F_LU + 2) * L + l]
    wBx, wBy, wBz = ct * phid - st * cf * psid, thetad + sf * psid, st * phid + cf * ct * psid  # eq. (3)
    a0 = blend(no_a, 0.0, sf * st * phid * psid - ct * cf * thetad * psid - st * thetad * phid)  # A, eq. (4)
    a1 = blend(no_a, 0.0, cf * phid * psid)
    a2 = blend(no_a, 0.0, -sf * ct * phid * psid - st * cf * thetad * psid + ct * thetad * phid)
    v0 = blend(no_r, a0 + up, a0 + ct * up - st * cf * us)
    v1 = blend(no_r, a1 + ut, a1 + ut + sf * us)
    v2 = blend(no_r, a2 + us, a2 + st * up + cf * ct * us)
    j = (F_PN + P_J) * L + l
    J0, J1, J2 = w[j], w[j + L], w[j + 2 * L]
    J3, J4, J5 = w[j + 3 * L], w[j + 4 * L], w[j + 5 * L]
    J6, J7, J8 = w[j + 6 * L], w[j + 7 * L], w[j + 8 * L]
    hx = J0 * wBx + J1 * wBy + J2 * wBz
    hy = J3 * wBx + J4 * wBy + J5 * wBz
    hz = J6 * wBx + J7 * wBy + J8 * wBz
    cx = blend(no_c, 0.0, wBy * hz - wBz * hy)
    cy = blend(no_c, 0.0, wBz * hx - wBx * hz)
    cz = blend(no_c, 0.0, wBx * hy - wBy * hx)
    w[F_U * L + l] = _cas(w, l, CAS_T)
    w[(F_U + 1) * L + l] = cx + J0 * v0 + J1 * v1 + J2 * v2
    w[(F_U + 2) * L + l] = cy + J3 * v0 + J4 * v1 + J5 * v2
    w[(F_U + 3) * L + l] = cz + J6 * v0 + J7 * v1 + J8 * v2
    w[(F_AUX + AUX_PHI_C) * L + l] = _cas(w, l, CAS_PHI)
    w[(F_AUX + AUX_THETA_C) * L + l] = _cas(w, l, CAS_THETA)
    w[(F_AUX + AUX_PSI_C) * L + l] = _r(w, l, 3, 0)
    w[(F_AUX + AUX_FLAGS) * L + l] = _cas(w, l, CAS_FLAGS)


# -- the small-angle family (the paper's PID): its attitude and torque maps, its integral action


@njit_inline
def small_thrust_attitude(w, l: int) -> None:
    """The small-angle family's position chain after its law (``cascade._position_chain``
    with ``small``): integral action, the explicit limits, the linearized attitude map
    phi = (ux s - uy c) / g, theta = (ux c + uy s) / g, T = m (g + uz), and the clamp of each
    commanded angle at angle_max (> 0; < 0: the total tilt at -angle_max; 0: none), its flag
    LIMIT_ANGLE."""
    m, g = w[(F_PN + P_MASS) * L + l], w[(F_PN + P_G) * L + l]
    ux = w[F_LU * L + l] - _g(w, l, G_KI) * w[F_CI * L + l]
    uy = w[(F_LU + 1) * L + l] - _g(w, l, G_KI + 1) * w[(F_CI + 1) * L + l]
    uz = w[(F_LU + 2) * L + l] - _g(w, l, G_KI + 2) * w[(F_CI + 2) * L + l]
    ux, uy, uz, flags = limit_acceleration(ux, uy, uz, g, _g(w, l, G_VERT_MIN), _g(w, l, G_TILT_MAX), _g(w, l, G_ACCEL_MAX))
    cp, sp = _cas(w, l, CAS_CP), _cas(w, l, CAS_SP)
    phi, theta, T = (ux * sp - uy * cp) / g, (ux * cp + uy * sp) / g, m * (g + uz)
    amax = _g(w, l, G_ANGLE_MAX)
    clip_phi = (amax > 0.0) & (abs(phi) > amax)
    clip_theta = (amax > 0.0) & (abs(theta) > amax)
    n = math.sqrt(phi * phi + theta * theta)
    clip_tilt = (amax < 0.0) & (n > -amax)  # the total tilt, its direction kept
    phi, theta = blend(clip_tilt, phi * (-amax / n), phi), blend(clip_tilt, theta * (-amax / n), theta)
    phi = blend(clip_phi, math.copysign(amax, phi), phi)
    theta = blend(clip_theta, math.copysign(amax, theta), theta)
    flags = blend(clip_phi | clip_theta | clip_tilt, flags | LIMIT_ANGLE, flags)
    _set_cas(w, l, CAS_PHI, phi)
    _set_cas(w, l, CAS_THETA, theta)
    _set_cas(w, l, CAS_T, T)
    _set_cas(w, l, CAS_FLAGS, float(flags))


@njit_inline
def small_integrate(w, l: int) -> None:
    """The position-error integrals (``cascade._cascade``'s integral action), after the
    derivatives: each updated only while no limit is active, where ki != 0 and within i_band
    of the reference (i_band 0: always), clamped to +-i_max."""
    unlimited = _cas(w, l, CAS_FLAGS) == 0.0
    imax, dt, band = _g(w, l, G_I_MAX), _g(w, l, G_DT), _g(w, l, G_I_BAND)
    for j in range(3):
        e = w[(F_Y + j) * L + l] - _r(w, l, j, 0)
        q = (F_CI + j) * L + l
        on = unlimited & (_g(w, l, G_KI + j) != 0.0) & ((band <= 0.0) | (abs(e) < band))
        w[q] = keep(on, min(imax, max(-imax, w[q] + dt * e)), w[q])


@njit_inline
def small_torque(w, l: int) -> None:
    """``small_angle.torque_into``: tau_B = J u_eta (R_omega = I, no gyroscopic term); the
    wrench [T_c, tau_B] into u, the diagnostics into aux."""
    up, ut, us = w[F_LU * L + l], w[(F_LU + 1) * L + l], w[(F_LU + 2) * L + l]
    j = (F_PN + P_J) * L + l
    w[F_U * L + l] = _cas(w, l, CAS_T)
    w[(F_U + 1) * L + l] = w[j] * up + w[j + L] * ut + w[j + 2 * L] * us
    w[(F_U + 2) * L + l] = w[j + 3 * L] * up + w[j + 4 * L] * ut + w[j + 5 * L] * us
    w[(F_U + 3) * L + l] = w[j + 6 * L] * up + w[j + 7 * L] * ut + w[j + 8 * L] * us
    w[(F_AUX + AUX_PHI_C) * L + l] = _cas(w, l, CAS_PHI)
    w[(F_AUX + AUX_THETA_C) * L + l] = _cas(w, l, CAS_THETA)
    w[(F_AUX + AUX_PSI_C) * L + l] = _r(w, l, 3, 0)
    w[(F_AUX + AUX_FLAGS) * L + l] = _cas(w, l, CAS_FLAGS)
