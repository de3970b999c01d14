"""The cascade families, ``fl`` (exact feedback linearization) and ``small-angle`` (the PID):
their shared gains block and state, and the compiled cascade step.

Position law on x y z (an outer law per channel, plus integral action), explicit limits,
the family's attitude map, the commanded attitude's derivatives, an outer law per attitude
channel, the family's torque map. The two families differ only in their maps
(``fl.py``, ``small_angle.py``) and in integral action (the small-angle family's).
"""

from __future__ import annotations

import math

import numpy as np

from ..._jit import njit_borrow, njit_hot, njit_pointer
from ..._trig import sincos_scalar
from ...layout import Field, Layout
from ...plant.kinematics import R_WB_columns, euler, euler_rate, position_W, velocity_W, w_B_trig
from ...plant.params import P_G, P_J, P_MASS
from ..laws import CHAN_SIZE, outer_law, outer_law_jet
from . import fl, small_angle
from .base import (
    AUX_FLAGS,
    AUX_PHI_C,
    AUX_PSI_C,
    AUX_THETA_C,
    FAMILIES,
    G_ACCEL_MAX,
    G_DT,
    G_FAMILY,
    G_TILT_MAX,
    G_VERT_MIN,
    HEADER,
    Family,
)
from .limits import LIMIT_ANGLE, limit_acceleration, limit_acceleration_jet

FAMILY_FL = fl.CODE
FAMILY_SMALL_ANGLE = small_angle.CODE

# Sources of the commanded attitude's derivatives (phi_c, theta_c) for the attitude loop.
DERIV_NAMES = ("zero", "flat", "closed-loop", "filter", "bounded")
DERIV_ZERO, DERIV_FLAT, DERIV_CLOSED_LOOP, DERIV_FILTER, DERIV_BOUNDED = range(len(DERIV_NAMES))

CHANNELS = ("x", "y", "z", "phi", "theta", "psi")

BLOCK = Layout(
    "cascade gains",
    [
        Field("position_law", 1, "", "outer-law code on x y z (LAWS)"),
        Field("attitude_law", 1, "", "outer-law code on phi theta psi (LAWS)"),
        Field("derivatives", 1, "", "source of the commanded attitude's derivatives (DERIV_NAMES)"),
        Field("filter_wn", 1, "rad/s", "bandwidth of the dirty-derivative filter"),
        Field("ki", 3, "1/s^3", "integral gains on x y z (0: none)"),
        Field("i_max", 1, "m s", "anti-windup clamp on each position-error integral"),
        Field("i_band", 1, "m", "integrate a position error only while |e| < this (0: always)"),
        Field("angle_max", 1, "rad", "clamp on the commanded roll and pitch (small-angle family; 0: none; < 0: on their norm)"),
        Field("ablate", 1, "", "terms of eq. (11) removed (fl family; bits ABLATE_BITS; 0: none)"),
        *(Field(c, CHAN_SIZE, "", f"{c} channel: the outer law's parameters (its PARAMS)") for c in CHANNELS),
        Field("ff_rate_max", 1, "rad/s", "bounded mode: |phi_c'|, |theta_c'| fed forward <= this"),
        Field("ff_accel_max", 1, "rad/s^2", "bounded mode: |phi_c''|, |theta_c''| fed forward <= this"),
    ],
    start=HEADER.stop,
)
GAINS = HEADER + BLOCK
G_POS_LAW = BLOCK.offset("position_law")
G_ATT_LAW = BLOCK.offset("attitude_law")
G_DERIV = BLOCK.offset("derivatives")
G_FILTER_WN = BLOCK.offset("filter_wn")
G_KI = BLOCK.offset("ki")
G_I_MAX = BLOCK.offset("i_max")
G_I_BAND = BLOCK.offset("i_band")
G_ANGLE_MAX = BLOCK.offset("angle_max")
G_ABLATE = BLOCK.offset("ablate")
G_CHAN = BLOCK.offset("x")  # channel c's law parameters at G_CHAN + c * CHAN_SIZE
G_FF_RATE_MAX = BLOCK.offset("ff_rate_max")
G_FF_ACCEL_MAX = BLOCK.offset("ff_accel_max")

STATE = Layout(
    "cascade state",
    [
        Field("integrals", 3, "m s", "position-error integrals"),
        Field("filter", 4, "rad, rad/s", "phi_c filter (p, v), theta_c filter (p, v)"),
        Field("filter_ready", 1, "", "1 once the filter is initialised"),
    ],
)
C_INT = STATE.offset("integrals")
C_FILT = STATE.offset("filter")
C_INIT = STATE.offset("filter_ready")


@njit_hot
def wrap_angle(a: float) -> float:
    """Wrap an angle to (-pi, pi] (yaw errors, errata section 4)."""
    return a - 2.0 * math.pi * math.ceil((a - math.pi) / (2.0 * math.pi))


@njit_hot
def _position_chain(
    small, gains: np.ndarray, pn: np.ndarray, s: np.ndarray, r: np.ndarray, cstate: np.ndarray, yaw: tuple[float, float]
):
    """Outer position law, limits and attitude map: (phi_c, theta_c, T_c, ux, uy, uz, flags).

    s: (12,) state as the controller sees it; r: (4, 5) reference; cstate: controller state
    (the position-error integrals at C_INT; read in place, a view costs reference counting);
    yaw: (cos, sin) of the commanded yaw r[3, 0].
    """
    law = int(gains[G_POS_LAW])
    x, y, z = position_W(s)
    xd, yd, zd = velocity_W(s)
    k = int(G_CHAN)  # an int64: a bare constant would type as a literal and compile outer_law twice
    ux = outer_law(law, gains, k, x - r[0, 0], xd - r[0, 1], r[0, 2]) - gains[G_KI] * cstate[C_INT]
    k += CHAN_SIZE
    uy = outer_law(law, gains, k, y - r[1, 0], yd - r[1, 1], r[1, 2]) - gains[G_KI + 1] * cstate[C_INT + 1]
    k += CHAN_SIZE
    uz = outer_law(law, gains, k, z - r[2, 0], zd - r[2, 1], r[2, 2]) - gains[G_KI + 2] * cstate[C_INT + 2]
    m, g = pn[P_MASS], pn[P_G]
    ux, uy, uz, flags = limit_acceleration(
        ux, uy, uz, g, gains[G_VERT_MIN], gains[G_TILT_MAX], gains[G_ACCEL_MAX]
    )
    if small is not None:
        phi, theta, T = small_angle.small_angle_attitude_cs(ux, uy, uz, yaw[0], yaw[1], m, g)
        amax = gains[G_ANGLE_MAX]
        if amax > 0.0:  # a practitioner's clamp on the commanded angles, not on the acceleration
            if abs(phi) > amax:
                phi, flags = math.copysign(amax, phi), flags | LIMIT_ANGLE
            if abs(theta) > amax:
                theta, flags = math.copysign(amax, theta), flags | LIMIT_ANGLE
        elif amax < 0.0:  # the same on the total tilt, |(phi, theta)| <= -amax, direction kept
            n = math.sqrt(phi * phi + theta * theta)  # the vector kernel's lanes' operations
            if n > -amax:
                phi, theta, flags = phi * (-amax / n), theta * (-amax / n), flags | LIMIT_ANGLE
    else:
        phi, theta, T = fl.invert_thrust_attitude_cs(ux, uy, uz, yaw[0], yaw[1], m, g)
    return phi, theta, T, ux, uy, uz, flags


@njit_hot
def attitude_rates(small, ux, uy, uz, psi_c, yaw: tuple[float, float], g: float):
    """(phid, phidd, thetad, thetadd) of the family's attitude map applied to an acceleration
    jet; yaw is (cos, sin) of psi_c's value."""
    if small is not None:
        return small_angle.attitude_rates(ux, uy, psi_c, yaw, g)
    return fl.attitude_rates(ux, uy, uz, psi_c, yaw, g)


@njit_hot
def attitude_reference_derivatives(
    small, gains: np.ndarray, pn: np.ndarray, s: np.ndarray, r: np.ndarray,
    T_c: float, phi_c: float, theta_c: float, cstate: np.ndarray,
    trig: tuple[float, float, float, float, float, float], yaw: tuple[float, float],
):
    """First and second time derivatives of (phi_c, theta_c): (phid, phidd, thetad, thetadd).

    Modes (``derivatives``): zero; flat (the attitude of the reference's own acceleration,
    differentiated through its jerk and snap); closed-loop (the whole position chain of
    eq. 10, limits included, differentiated along the motion the model predicts from the
    actual attitude, the body rates and the commanded thrust); filter (a critically damped
    second-order state-variable filter of bandwidth ``filter_wn``); bounded (closed-loop, each
    rate clipped to ``ff_rate_max`` and each acceleration to ``ff_accel_max``: near the thrust
    limit's corner the exact derivatives are unbounded). Flat and closed-loop are exact:
    second-order jets through the chain (:mod:`quadlaw.control._jets`).
    trig: :func:`quadlaw.plant.kinematics.euler_trig` of ``s``; yaw: (cos, sin) of r[3, 0].
    """
    mode = int(gains[G_DERIV])
    if mode == DERIV_FILTER:
        wn, dt = gains[G_FILTER_WN], gains[G_DT]
        if cstate[C_INIT] == 0.0:
            cstate[C_FILT], cstate[C_FILT + 1] = phi_c, 0.0
            cstate[C_FILT + 2], cstate[C_FILT + 3] = theta_c, 0.0
            cstate[C_INIT] = 1.0
        p0, v0 = _filter_update(cstate, int(C_FILT), phi_c, wn, dt)  # int(): one specialization, as above
        p1, v1 = _filter_update(cstate, C_FILT + 2, theta_c, wn, dt)
        return v0, wn * wn * (phi_c - p0) - 2.0 * wn * v0, v1, wn * wn * (theta_c - p1) - 2.0 * wn * v1
    if mode != DERIV_FLAT and mode != DERIV_CLOSED_LOOP and mode != DERIV_BOUNDED:
        return 0.0, 0.0, 0.0, 0.0
    g = pn[P_G]
    psi_c = (r[3, 0], r[3, 1], r[3, 2])
    if mode == DERIV_FLAT:
        return _clamped_rates(small, gains, phi_c, theta_c, attitude_rates(
            small, (r[0, 2], r[0, 3], r[0, 4]), (r[1, 2], r[1, 3], r[1, 4]), (r[2, 2], r[2, 3], r[2, 4]),
            psi_c, yaw, g,
        ))
    # Model-predicted acceleration and jerk: the commanded thrust along the actual thrust
    # axis b3 = R_WB e3, and b3' = R_WB (w_B x e3) = R_WB [q, -p, 0] with the thrust held.
    wBx, wBy, _ = w_B_trig(s, trig)
    t_over_m = T_c / pn[P_MASS]
    b1, b2, b3 = R_WB_columns(trig)
    p_W, v_W = position_W(s), velocity_W(s)
    law = int(gains[G_POS_LAW])
    ux = uy = uz = (0.0, 0.0, 0.0)
    for j in range(3):
        a = b3[j] * t_over_m - (g if j == 2 else 0.0)
        jerk = (b1[j] * wBy - b2[j] * wBx) * t_over_m
        e1 = (p_W[j] - r[j, 0], v_W[j] - r[j, 1], a - r[j, 2])
        e2 = (v_W[j] - r[j, 1], a - r[j, 2], jerk - r[j, 3])
        uj = outer_law_jet(law, gains, G_CHAN + j * CHAN_SIZE, e1, e2, (r[j, 2], r[j, 3], r[j, 4]))
        uj = (uj[0] - gains[G_KI + j] * cstate[C_INT + j], uj[1], uj[2])  # integrals held
        if j == 0:
            ux = uj
        elif j == 1:
            uy = uj
        else:
            uz = uj
    ux, uy, uz = limit_acceleration_jet(ux, uy, uz, g, gains[G_VERT_MIN], gains[G_TILT_MAX], gains[G_ACCEL_MAX])
    rates = _clamped_rates(small, gains, phi_c, theta_c, attitude_rates(small, ux, uy, uz, psi_c, yaw, g))
    if mode == DERIV_BOUNDED:
        return _bounded_rates(gains[G_FF_RATE_MAX], gains[G_FF_ACCEL_MAX], rates)
    return rates


@njit_hot
def _clip(v: float, vmax: float) -> float:
    """v clipped to [-vmax, vmax]; a NaN stays NaN (the monitor reports it)."""
    return vmax if v > vmax else (max(v, -vmax))


@njit_hot
def _bounded_rates(rate_max: float, accel_max: float, rates):
    """(phid, phidd, thetad, thetadd) with each rate clipped to rate_max (rad/s) and each
    acceleration to accel_max (rad/s^2): the feedforward never asks the attitude loop for
    more than it could follow (the bounded mode; the rule is in :mod:`quadlaw.control.gains`)."""
    phid, phidd, thetad, thetadd = rates
    return (_clip(phid, rate_max), _clip(phidd, accel_max), _clip(thetad, rate_max), _clip(thetadd, accel_max))


@njit_hot
def _clamped_rates(small, gains: np.ndarray, phi_c: float, theta_c: float, rates):
    """The rates with those of a commanded angle held at the small-angle family's clamp
    (``angle_max``, 0 for every other family) set to zero: a clamped command is constant."""
    amax = gains[G_ANGLE_MAX]
    if small is None or amax == 0.0:
        return rates
    phid, phidd, thetad, thetadd = rates
    if amax < 0.0:  # a total-tilt clamp: a command held at it is treated as constant
        if math.sqrt(phi_c * phi_c + theta_c * theta_c) >= -amax * (1.0 - 1e-12):
            return 0.0, 0.0, 0.0, 0.0
        return rates
    if abs(phi_c) >= amax:
        phid, phidd = 0.0, 0.0
    if abs(theta_c) >= amax:
        thetad, thetadd = 0.0, 0.0
    return phid, phidd, thetad, thetadd


@njit_hot
def _filter_update(cstate: np.ndarray, k: int, target: float, wn: float, dt: float) -> tuple[float, float]:
    """One semi-implicit Euler step (stable for wn dt < 1) of the critically damped filter
    whose (position, velocity) live at cstate[k : k + 2]; returns the new pair."""
    p, v = cstate[k], cstate[k + 1]
    v = v + dt * (wn * wn * (target - p) - 2.0 * wn * v)
    p = p + dt * v
    cstate[k], cstate[k + 1] = p, v
    return p, v


@njit_hot
def _cascade(
    small, ablated, gains: np.ndarray, pn: np.ndarray, t: float, s: np.ndarray, r: np.ndarray,
    cstate: np.ndarray, wrench: np.ndarray, aux: np.ndarray,
    trig: tuple[float, float, float, float, float, float],
) -> None:
    """One control sample of the cascade families (exact FL, eqs. 10-11, or the small-angle
    PID): position law, limits, attitude map, attitude law, torque map. Arguments as for a
    step (:mod:`quadlaw.control.user`), gains and parameters first; trig is :func:`quadlaw.plant.kinematics.euler_trig`
    of ``s`` (shared with the plant when the controller sees the true state).

    ``small`` (None: the fl family; True: the small-angle family) and ``ablated`` (None, or
    True to include Remark 1's ablated torque maps) choose what compiles: like the kernel's
    option groups, a branch on an argument that is None is pruned before typing, so each
    entry below compiles only its own family's maps (a quarter less compile than both).
    """
    sp, cp = sincos_scalar(r[3, 0])
    yaw = (cp, sp)  # shared by the map and its derivatives
    phi_c, theta_c, T, ux, uy, uz, flags = _position_chain(small, gains, pn, s, r, cstate, yaw)
    phid_c, phidd_c, thetad_c, thetadd_c = attitude_reference_derivatives(
        small, gains, pn, s, r, T, phi_c, theta_c, cstate, trig, yaw
    )
    # Integral action (small-angle cascade) with anti-windup: integrate only while unlimited.
    # Updated after the derivatives so that they see the integral phi_c was computed with.
    # Optionally also only within i_band of the reference (i_band = 0: always).
    if small is not None and flags == 0:
        imax, dt, band = gains[G_I_MAX], gains[G_DT], gains[G_I_BAND]
        p_W = position_W(s)
        for j in range(3):
            e = p_W[j] - r[j, 0]
            if gains[G_KI + j] != 0.0 and (band <= 0.0 or abs(e) < band):
                cstate[C_INT + j] = min(imax, max(-imax, cstate[C_INT + j] + dt * e))
    law = int(gains[G_ATT_LAW])
    k = G_CHAN + 3 * CHAN_SIZE
    phi, theta, psi = euler(s)
    phid, thetad, psid = euler_rate(s)
    u_phi = outer_law(law, gains, k, phi - phi_c, phid - phid_c, phidd_c)
    u_theta = outer_law(law, gains, k + CHAN_SIZE, theta - theta_c, thetad - thetad_c, thetadd_c)
    u_psi = outer_law(law, gains, k + 2 * CHAN_SIZE, wrap_angle(psi - r[3, 0]), psid - r[3, 1], r[3, 2])
    wrench[0] = T
    J = pn[P_J : P_J + 9]
    if small is None:
        if ablated is None or gains[G_ABLATE] == 0.0:
            fl.invert_torque_cs(s, trig, u_phi, u_theta, u_psi, J, wrench, 1)
        else:  # Remark 1's ablations: a separate function, so the full law stays bit for bit
            fl.invert_torque_ablated_cs(s, trig, u_phi, u_theta, u_psi, J, wrench, 1, int(gains[G_ABLATE]))
    else:
        small_angle.torque_into(u_phi, u_theta, u_psi, J, wrench, 1)
    aux[AUX_PHI_C], aux[AUX_THETA_C], aux[AUX_PSI_C] = phi_c, theta_c, r[3, 0]
    aux[AUX_FLAGS] = flags


@njit_borrow
def cascade_step(
    gains: np.ndarray, pn: np.ndarray, t: float, s: np.ndarray, r: np.ndarray,
    cstate: np.ndarray, wrench: np.ndarray, aux: np.ndarray,
    trig: tuple[float, float, float, float, float, float],
) -> None:
    """One control sample of either cascade family, read from the gains' ``family`` field
    (the loop calls the families' entries below instead, each compiled for its own family)."""
    if int(gains[G_FAMILY]) == FAMILY_SMALL_ANGLE:
        _cascade(True, None, gains, pn, t, s, r, cstate, wrench, aux, trig)
    else:
        _cascade(None, True, gains, pn, t, s, r, cstate, wrench, aux, trig)


# The entries the loop calls (:data:`quadlaw.control.step.LOOP_SIGNATURE`, through a function
# pointer), one per family and variant; trig (6,): quadlaw.plant.kinematics.euler_trig of s.


@njit_pointer
def step_fl(
    t: float, s: np.ndarray, r: np.ndarray, pn: np.ndarray, gains: np.ndarray,
    cstate: np.ndarray, wrench: np.ndarray, aux: np.ndarray, trig: np.ndarray,
) -> None:
    """The fl family's step, with the whole torque map of eq. (11)."""
    tr = (trig[0], trig[1], trig[2], trig[3], trig[4], trig[5])
    _cascade(None, None, gains, pn, t, s, r, cstate, wrench, aux, tr)


@njit_pointer
def step_fl_ablated(
    t: float, s: np.ndarray, r: np.ndarray, pn: np.ndarray, gains: np.ndarray,
    cstate: np.ndarray, wrench: np.ndarray, aux: np.ndarray, trig: np.ndarray,
) -> None:
    """The fl family's step with Remark 1's ablations (``ablate``; 0 flies the whole map)."""
    tr = (trig[0], trig[1], trig[2], trig[3], trig[4], trig[5])
    _cascade(None, True, gains, pn, t, s, r, cstate, wrench, aux, tr)


@njit_pointer
def step_small_angle(
    t: float, s: np.ndarray, r: np.ndarray, pn: np.ndarray, gains: np.ndarray,
    cstate: np.ndarray, wrench: np.ndarray, aux: np.ndarray, trig: np.ndarray,
) -> None:
    """The small-angle family's step (the PID)."""
    tr = (trig[0], trig[1], trig[2], trig[3], trig[4], trig[5])
    _cascade(True, None, gains, pn, t, s, r, cstate, wrench, aux, tr)


def fl_variant(gains: np.ndarray) -> str:
    """The fl entry that serves these gains (one vector or a batch's rows): "ablated" if any
    row removes a term of eq. (11), else the whole map's ("")."""
    g = np.asarray(gains)
    if g.ndim == 1:  # one vector (the Python path asks once a control period): a scalar test
        return "ablated" if g[G_ABLATE] != 0.0 else ""
    return "ablated" if np.any(g[..., G_ABLATE] != 0.0) else ""


FL = FAMILIES.register(
    Family(FAMILY_FL, "fl", GAINS, STATE, cascade_step, "exact feedback linearization cascade, eqs. (10)-(11)",
           entry=step_fl, variants={"ablated": step_fl_ablated}, variant_of=fl_variant)
)
SMALL_ANGLE = FAMILIES.register(
    Family(FAMILY_SMALL_ANGLE, "small-angle", GAINS, STATE, cascade_step, "cascade on the small-angle model (PID)",
           entry=step_small_angle)
)
