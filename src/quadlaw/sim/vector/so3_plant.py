"""The SO(3) plant (``plant="so3"``, :mod:`quadlaw.plant.so3`) on the vector kernel's lanes: the
RK4 stages of the quaternion state ``z`` (13,) in the block's z, zt, za fields, the quaternion
renormalised after each step, and the 12-state Euler view ``y`` the controllers, the monitor
and the log read (by the first ranges of asin, atan2 and sincos alone when the whole block
lies in them, the same bits). The same operations in the same order as the scalar kernel
(``sim/_kernel.py`` with its ``plant`` group), so a vehicle's bits do not depend on the kernel.

The stages need no trig: R_WB comes from the quaternion. Trig is in the Euler view alone
(:func:`quadlaw.plant.so3.euler_view`: one asin, two atan2 and the sincos of phi and theta,
which are also the trig field's), once a step; the RK4 stages compute a view of their own only
when the flight has disturbance terms, which read it (and whose Euler channels enter through
R_omega, from that view's trig).
"""

from __future__ import annotations

import math

from ..._blend import blend, keep
from ..._jit import njit_borrow, njit_inline
from ..._trig import ASIN_SMALL, ATAN_SMALL, asin, asin_small, atan2_of, atan2_small_of, sincos, sincos_small
from ...plant.params import P_G, P_J, P_JINV, P_MASS
from ...plant.so3 import Z_SIZE, euler_rates, euler_view, unwrap_yaw, view_entries
from . import stages
from .block import (
    F_ALIVE,
    F_D,
    F_FLOWN,
    F_P,
    F_TM,
    F_TRIG,
    F_TRIG_T,
    F_U,
    F_Y,
    F_YT,
    F_Z,
    F_ZA,
    F_ZT,
    F_ZV,
    LANES,
)

L = LANES


@njit_inline
def view_of_y(w, l: int) -> None:
    """yt = y and trig_t = trig: the first stage's Euler view is the state's own."""
    for c in range(12):
        w[(F_YT + c) * L + l] = w[(F_Y + c) * L + l]
    for c in range(6):
        w[(F_TRIG_T + c) * L + l] = w[(F_TRIG + c) * L + l]


@njit_inline
def stage_view(w, l: int) -> None:
    """yt = the Euler view of zt (yaw continued from y's), and trig_t's cos/sin of phi and
    theta: what the disturbance terms read at a later stage."""
    phi, theta, psi, phid, thetad, psid, cf, sf, ct, st = euler_view(
        w[(F_ZT + 3) * L + l], w[(F_ZT + 4) * L + l], w[(F_ZT + 5) * L + l], w[(F_ZT + 6) * L + l],
        w[(F_ZT + 10) * L + l], w[(F_ZT + 11) * L + l], w[(F_ZT + 12) * L + l], w[(F_Y + 5) * L + l])
    for c in range(3):
        w[(F_YT + c) * L + l] = w[(F_ZT + c) * L + l]
        w[(F_YT + 6 + c) * L + l] = w[(F_ZT + 7 + c) * L + l]
    w[(F_YT + 3) * L + l] = phi
    w[(F_YT + 4) * L + l] = theta
    w[(F_YT + 5) * L + l] = psi
    w[(F_YT + 9) * L + l] = phid
    w[(F_YT + 10) * L + l] = thetad
    w[(F_YT + 11) * L + l] = psid
    w[F_TRIG_T * L + l] = cf
    w[(F_TRIG_T + 1) * L + l] = sf
    w[(F_TRIG_T + 2) * L + l] = ct
    w[(F_TRIG_T + 3) * L + l] = st


@njit_inline
def channels(w, l: int, ts: float, kind0: int, kind1: int):
    """d = the disturbance terms' channel accelerations at time ts (s) and the stage state yt
    (:func:`.stages.disturbance`); returns R_omega(phi, theta) d_eta (rad/s^2, body) from
    trig_t and d's Euler channels (``plant.so3._euler_channels_B``, ``model._body_rates_cs``
    term for term)."""
    stages.disturbance(w, l, ts, kind0, kind1)
    cf, sf, ct, st = w[F_TRIG_T * L + l], w[(F_TRIG_T + 1) * L + l], w[(F_TRIG_T + 2) * L + l], w[(F_TRIG_T + 3) * L + l]
    phid, thetad, psid = w[(F_D + 3) * L + l], w[(F_D + 4) * L + l], w[(F_D + 5) * L + l]
    return ct * phid - st * cf * psid, thetad + sf * psid, st * phid + cf * ct * psid


@njit_inline
def derivative(w, l: int, f_at: int, t_over_m: float, ex: float, ey: float, ez: float):
    """k = dz/dt (13 floats) of the state in field f_at (z at the first stage, zt at a later
    one) under the held wrench u (t_over_m: T / m, m/s^2), the channel accelerations d and the
    Euler channels' body acceleration (ex, ey, ez) (``plant.so3._so3_derivative_w_into`` term
    for term)."""
    qw, qx, qy, qz = w[(f_at + 3) * L + l], w[(f_at + 4) * L + l], w[(f_at + 5) * L + l], w[(f_at + 6) * L + l]
    wx, wy, wz = w[(f_at + 10) * L + l], w[(f_at + 11) * L + l], w[(f_at + 12) * L + l]
    k0, k1, k2 = w[(f_at + 7) * L + l], w[(f_at + 8) * L + l], w[(f_at + 9) * L + l]
    k3 = 0.5 * (-qx * wx - qy * wy - qz * wz)  # q' = 1/2 q (x) (0, w)
    k4 = 0.5 * (qw * wx + qy * wz - qz * wy)
    k5 = 0.5 * (qw * wy + qz * wx - qx * wz)
    k6 = 0.5 * (qw * wz + qx * wy - qy * wx)
    k7 = 2.0 * (qx * qz + qw * qy) * t_over_m + w[F_D * L + l]  # R_WB e3 T / m - g e3 + delta
    k8 = 2.0 * (qy * qz - qw * qx) * t_over_m + w[(F_D + 1) * L + l]
    k9 = (1.0 - 2.0 * (qx * qx + qy * qy)) * t_over_m - w[(F_P + P_G) * L + l] + w[(F_D + 2) * L + l]
    J0, J1, J2 = w[(F_P + P_J) * L + l], w[(F_P + P_J + 1) * L + l], w[(F_P + P_J + 2) * L + l]
    J3, J4, J5 = w[(F_P + P_J + 3) * L + l], w[(F_P + P_J + 4) * L + l], w[(F_P + P_J + 5) * L + l]
    J6, J7, J8 = w[(F_P + P_J + 6) * L + l], w[(F_P + P_J + 7) * L + l], w[(F_P + P_J + 8) * L + l]
    hx = J0 * wx + J1 * wy + J2 * wz
    hy = J3 * wx + J4 * wy + J5 * wz
    hz = J6 * wx + J7 * wy + J8 * wz
    rx = w[(F_U + 1) * L + l] - (wy * hz - wz * hy)  # eq. (6): tau_B - w_B x J w_B
    ry = w[(F_U + 2) * L + l] - (wz * hx - wx * hz)
    rz = w[(F_U + 3) * L + l] - (wx * hy - wy * hx)
    q = F_P + P_JINV
    k10 = w[q * L + l] * rx + w[(q + 1) * L + l] * ry + w[(q + 2) * L + l] * rz + ex
    k11 = w[(q + 3) * L + l] * rx + w[(q + 4) * L + l] * ry + w[(q + 5) * L + l] * rz + ey
    k12 = w[(q + 6) * L + l] * rx + w[(q + 7) * L + l] * ry + w[(q + 8) * L + l] * rz + ez
    return k0, k1, k2, k3, k4, k5, k6, k7, k8, k9, k10, k11, k12


@njit_inline
def stage(w, l: int, wgt: float, nxt: float, f_at: int, f_from: int, ex: float, ey: float, ez: float) -> None:
    """One RK4 stage at the state in field f_at: k = dz/dt (:func:`derivative`, T / m from the
    tm field), za = from + wgt k, zt = z + nxt k. The first stage is at z and its sum starts
    from z (f_at = f_from = F_Z: no copy of z into zt and za, the same sums), a later one at
    zt, its sum from za (F_ZT, F_ZA)."""
    k0, k1, k2, k3, k4, k5, k6, k7, k8, k9, k10, k11, k12 = derivative(w, l, f_at, w[F_TM * L + l], ex, ey, ez)
    # one call an entry: a loop over k's entries indexes the tuple at run time, and stays scalar
    stages.accumulate_from(w, l, 0, k0, wgt, nxt, F_Z, F_ZA, F_ZT, f_from)
    stages.accumulate_from(w, l, 1, k1, wgt, nxt, F_Z, F_ZA, F_ZT, f_from)
    stages.accumulate_from(w, l, 2, k2, wgt, nxt, F_Z, F_ZA, F_ZT, f_from)
    stages.accumulate_from(w, l, 3, k3, wgt, nxt, F_Z, F_ZA, F_ZT, f_from)
    stages.accumulate_from(w, l, 4, k4, wgt, nxt, F_Z, F_ZA, F_ZT, f_from)
    stages.accumulate_from(w, l, 5, k5, wgt, nxt, F_Z, F_ZA, F_ZT, f_from)
    stages.accumulate_from(w, l, 6, k6, wgt, nxt, F_Z, F_ZA, F_ZT, f_from)
    stages.accumulate_from(w, l, 7, k7, wgt, nxt, F_Z, F_ZA, F_ZT, f_from)
    stages.accumulate_from(w, l, 8, k8, wgt, nxt, F_Z, F_ZA, F_ZT, f_from)
    stages.accumulate_from(w, l, 9, k9, wgt, nxt, F_Z, F_ZA, F_ZT, f_from)
    stages.accumulate_from(w, l, 10, k10, wgt, nxt, F_Z, F_ZA, F_ZT, f_from)
    stages.accumulate_from(w, l, 11, k11, wgt, nxt, F_Z, F_ZA, F_ZT, f_from)
    stages.accumulate_from(w, l, 12, k12, wgt, nxt, F_Z, F_ZA, F_ZT, f_from)


@njit_inline
def thrust_accel(w, l: int) -> None:
    """The tm field = T / m of the held wrench u and the plant's mass (m/s^2): the same for
    the four stages of a step."""
    w[F_TM * L + l] = w[F_U * L + l] / w[(F_P + P_MASS) * L + l]


# ------------------------------------------------------------------ the end of a step
# Two lane loops: the first renormalises the quaternion and computes the Euler view's
# arguments (the zv field), and says whether every flying lane of the block is in the first
# ranges (asin's, atan's, a yaw whose unwrap moves nothing, angles below the sincos
# reduction); the second computes the view by the first-range forms when all are (the same
# operations on the same numbers as the full forms there: the same bits), else by the full
# forms of plant.so3.euler_view. A branch on the block, not on a lane: the lanes stay in step.

V_R21, V_Q_THETA, V_Y_THETA, V_X_THETA, V_Q_PSI, V_Y_PSI, V_X_PSI = range(7)
"""Entries of the zv field: R21 (clamped), theta's atan2 quotient, numerator and denominator
(-R20 / R22, -R20, R22), psi's (-R01 / R11, -R01, R11)."""

YAW_FIRST_RANGE = 2.5
"""|psi_prev| (rad) below which the unwrap of a yaw in atan's first range (|psi| < 0.413 rad)
moves nothing: (psi - psi_prev) + pi then lies in [0.22, 6.06], inside [0, 2 pi), so the
floor of its quotient by 2 pi is 0 (:func:`quadlaw.plant.so3.unwrap_yaw`)."""


@njit_inline
def end_arguments(w, l: int) -> int:
    """za's quaternion renormalised in place (``plant.so3._normalize_quaternion``) and the zv
    field = its Euler view's arguments (:func:`quadlaw.plant.so3.view_entries`, the atan2
    quotients). Returns 1 if the lane's view is in the first ranges (|R21| < 0.5, both
    quotients below 7/16 with a positive denominator, |psi_prev| < YAW_FIRST_RANGE: every angle
    then below the sincos reduction, at most 0.53 rad) or if it does not fly (its view is not
    kept), else 0."""
    qw, qx, qy, qz = w[(F_ZA + 3) * L + l], w[(F_ZA + 4) * L + l], w[(F_ZA + 5) * L + l], w[(F_ZA + 6) * L + l]
    n = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    qw, qx, qy, qz = qw / n, qx / n, qy / n, qz / n
    w[(F_ZA + 3) * L + l] = qw
    w[(F_ZA + 4) * L + l] = qx
    w[(F_ZA + 5) * L + l] = qy
    w[(F_ZA + 6) * L + l] = qz
    r01, r11, r20, r21, r22 = view_entries(qw, qx, qy, qz)
    q_theta = -r20 / r22  # atan2(y, x)'s y / x
    q_psi = -r01 / r11
    o = F_ZV * L + l
    w[o + V_R21 * L] = r21
    w[o + V_Q_THETA * L] = q_theta
    w[o + V_Y_THETA * L] = -r20
    w[o + V_X_THETA * L] = r22
    w[o + V_Q_PSI * L] = q_psi
    w[o + V_Y_PSI * L] = -r01
    w[o + V_X_PSI * L] = r11
    first = ((abs(r21) < ASIN_SMALL) & (abs(q_theta) < ATAN_SMALL) & (r22 > 0.0) & (abs(q_psi) < ATAN_SMALL)
             & (r11 > 0.0) & (abs(w[(F_Y + 5) * L + l]) < YAW_FIRST_RANGE))
    return blend(first | (w[F_ALIVE * L + l] == 0.0), 1, 0)


@njit_inline
def end(w, l: int) -> None:
    """The end of a step on one lane from :func:`end_arguments`' zv: the Euler view by
    ``plant.so3.euler_view``'s full forms (asin, atan2, the unwrap, the sincos with its
    reduction), then :func:`_settle_lane`."""
    o = F_ZV * L + l
    psi_prev = w[(F_Y + 5) * L + l]
    phi = asin(w[o + V_R21 * L])
    theta = atan2_of(w[o + V_Q_THETA * L], w[o + V_Y_THETA * L], w[o + V_X_THETA * L])
    psi = unwrap_yaw(atan2_of(w[o + V_Q_PSI * L], w[o + V_Y_PSI * L], w[o + V_X_PSI * L]), psi_prev)
    sf, cf = sincos(phi)
    st, ct = sincos(theta)
    sp, cp = sincos(psi)
    _settle_lane(w, l, phi, theta, psi, cf, sf, ct, st, cp, sp)


@njit_inline
def end_first_ranges(w, l: int) -> None:
    """:func:`end` when every lane of the block is in the first ranges (:func:`end_arguments`),
    the same bits: asin's and atan's first range alone, no clamp, an unwrap whose floor is 0
    (``psi_prev + (psi - psi_prev) - 2 pi 0.0`` is ``psi_prev + (psi - psi_prev)``), sincos
    without its reduction."""
    o = F_ZV * L + l
    psi_prev = w[(F_Y + 5) * L + l]
    phi = asin_small(w[o + V_R21 * L])
    theta = atan2_small_of(w[o + V_Q_THETA * L], w[o + V_Y_THETA * L], w[o + V_X_THETA * L])
    psi = psi_prev + (atan2_small_of(w[o + V_Q_PSI * L], w[o + V_Y_PSI * L], w[o + V_X_PSI * L]) - psi_prev)
    sf, cf = sincos_small(phi)
    st, ct = sincos_small(theta)
    sp, cp = sincos_small(psi)
    _settle_lane(w, l, phi, theta, psi, cf, sf, ct, st, cp, sp)


@njit_inline
def _keep(w, q: int, v: float, on: bool) -> None:
    """w[q] = v where on (a lane that flies), else unchanged."""
    w[q] = keep(on, v, w[q])


@njit_inline
def _settle_lane(w, l: int, phi: float, theta: float, psi: float, cf: float, sf: float, ct: float, st: float,
                 cp: float, sp: float) -> None:
    """On a lane that flies: z = za (its quaternion renormalised by :func:`end_arguments`),
    y = its Euler view (the angles given, the Euler rates from their cos/sin,
    ``plant.so3.euler_rates``) and the trig field = the angles' cos/sin. A stopped or padding
    lane keeps z, y and trig. The next step's first stage reads z; zt and za are scratch."""
    on = w[F_ALIVE * L + l] != 0.0
    wx, wy, wz = w[(F_ZA + 10) * L + l], w[(F_ZA + 11) * L + l], w[(F_ZA + 12) * L + l]
    phid, thetad, psid = euler_rates(cf, sf, ct, st, wx, wy, wz)
    for c in range(3):
        pc, vc = w[(F_ZA + c) * L + l], w[(F_ZA + 7 + c) * L + l]
        _keep(w, (F_Z + c) * L + l, pc, on)
        _keep(w, (F_Z + 7 + c) * L + l, vc, on)
        _keep(w, (F_Y + c) * L + l, pc, on)
        _keep(w, (F_Y + 6 + c) * L + l, vc, on)
    for c in range(4):
        _keep(w, (F_Z + 3 + c) * L + l, w[(F_ZA + 3 + c) * L + l], on)
    for c in range(3):
        _keep(w, (F_Z + 10 + c) * L + l, w[(F_ZA + 10 + c) * L + l], on)
    _keep(w, (F_Y + 3) * L + l, phi, on)
    _keep(w, (F_Y + 4) * L + l, theta, on)
    _keep(w, (F_Y + 5) * L + l, psi, on)
    _keep(w, (F_Y + 9) * L + l, phid, on)
    _keep(w, (F_Y + 10) * L + l, thetad, on)
    _keep(w, (F_Y + 11) * L + l, psid, on)
    _keep(w, F_TRIG * L + l, cf, on)
    _keep(w, (F_TRIG + 1) * L + l, sf, on)
    _keep(w, (F_TRIG + 2) * L + l, ct, on)
    _keep(w, (F_TRIG + 3) * L + l, st, on)
    _keep(w, (F_TRIG + 4) * L + l, cp, on)
    _keep(w, (F_TRIG + 5) * L + l, sp, on)


# ------------------------------------------------------------------ block functions (the kernel's calls)
@njit_borrow
def step_block(w, t: float, h2: float, h6: float, dt: float, dist, tilt: float, cos_phi: float, speed2: float,
               distance2: float) -> int:
    """One classical RK4 step of the SO(3) plant from t to t + dt (s) on every lane, the wrench
    held (h2 = dt / 2, h6 = dt / 6), then y, the trig field of the new state and its divergence
    reason (bounds as sim/_kernel.py B_*, speed and distance squared); a stopped lane keeps its
    state. dist: the disturbance group with at least one term (evaluated at each stage on the
    stage's Euler view), or None (compiled out, and with it every stage's view). Returns the
    number of lanes that stop. As the Euler plant's ``kernel._step_block``: the first stage
    at z with T / m (no copy of z), the later three in a loop over them, then the end of the
    step (:func:`end_arguments`, then :func:`end_first_ranges` or :func:`end`) with the
    monitor. The last stage's zt is computed and not read."""
    kind0, kind1 = -1, -1
    if dist is not None:
        kinds = dist[0]
        kind0, kind1 = kinds[0], kinds[1] if kinds.shape[0] > 1 else -1
    for l in range(L):
        ex, ey, ez = 0.0, 0.0, 0.0
        if dist is not None:
            view_of_y(w, l)
            ex, ey, ez = channels(w, l, t, kind0, kind1)
        thrust_accel(w, l)
        stage(w, l, h6, h2, F_Z, F_Z, ex, ey, ez)
    for st in range(1, 4):
        ts = t + h2 if st < 3 else t + dt
        wgt = 2.0 * h6 if st < 3 else h6
        nxt = h2 if st == 1 else dt
        if dist is not None:
            for l in range(L):
                stage_view(w, l)
        for l in range(L):
            ex, ey, ez = 0.0, 0.0, 0.0
            if dist is not None:
                ex, ey, ez = channels(w, l, ts, kind0, kind1)
            stage(w, l, wgt, nxt, F_ZT, F_ZA, ex, ey, ez)
    first = 0
    for l in range(L):
        first += end_arguments(w, l)
    stopped = 0
    if first == L:
        for l in range(L):
            end_first_ranges(w, l)
            stopped += stages.divergence(w, l, tilt, cos_phi, speed2, distance2)
    else:
        for l in range(L):
            end(w, l)
            stopped += stages.divergence(w, l, tilt, cos_phi, speed2, distance2)
    return stopped


@njit_borrow
def load_block(w, i0: int, n: int, zs) -> None:
    """The z field of lanes 0 .. LANES - 1 from the SO(3) states zs (N, 13) of vehicles i0 ..;
    a padding lane copies vehicle i0's (as ``kernel._load_block``)."""
    for l in range(L):
        i = i0 + l if i0 + l < n else i0
        for c in range(Z_SIZE):
            w[(F_Z + c) * L + l] = zs[i, c]


@njit_borrow
def store_block(w, i0: int, n: int, zs) -> None:
    """The z field of the lanes that flew at the call's start back into zs (N, 13)."""
    for l in range(L):
        i = i0 + l
        if i >= n:
            break
        if w[F_FLOWN * L + l] == 0.0:
            continue
        for c in range(Z_SIZE):
            zs[i, c] = w[(F_Z + c) * L + l]


@njit_borrow
def log_block(w, i0: int, j: int, plant: tuple) -> None:
    """Log row j of every flying lane's attitude: the quaternion q_WB into plant's log_q
    (N, S, 4) and the body rates w_B into log_w (N, S, 3) (``sim/_kernel.py``'s ``_log_so3``)."""
    log_q, log_w = plant[1], plant[2]
    for l in range(L):
        if w[F_ALIVE * L + l] == 0.0:
            continue
        i = i0 + l
        for c in range(4):
            log_q[i, j, c] = w[(F_Z + 3 + c) * L + l]
        for c in range(3):
            log_w[i, j, c] = w[(F_Z + 10 + c) * L + l]
