"""The vector kernel's stages, one lane at a time: inlined into loops over the LANES lanes of
a block (:mod:`.block`), which LLVM vectorizes. Each reads and writes lane ``l`` of the flat
block ``w``; none branches on a lane's values (blends instead), so the lanes of a block stay
in step: sense, control (:mod:`.se3`), integrate (:func:`rk4_stage`), monitor, account.
"""

from __future__ import annotations

import math

from ..._blend import blend, keep
from ..._jit import njit_inline
from ..._trig import below_reduction, sin, sincos, sincos_small
from ...control.layout import AUX_SIZE
from ...disturbances.kinds import sinusoid, state_sine
from ...plant.params import P_G, P_J, P_JINV, P_MASS
from .. import _kernel as K
from .block import (
    F_ALIVE,
    F_AUX,
    F_AUXPREV,
    F_D,
    F_DP,
    F_MT,
    F_OM,
    F_P,
    F_REF,
    F_SAT,
    F_TRIG,
    F_U,
    F_UPREV,
    F_WHY,
    F_Y,
    F_YA,
    F_YT,
    LANES,
    TERM_SIZE,
)

L = LANES


@njit_inline
def euler_trig(w, f: int, l: int):
    """(cos phi, sin phi, cos theta, sin theta, cos psi, sin psi) of the state at field f."""
    sf, cf = sincos(w[(f + 3) * L + l])
    st, ct = sincos(w[(f + 4) * L + l])
    sp, cp = sincos(w[(f + 5) * L + l])
    return cf, sf, ct, st, cp, sp


@njit_inline
def store_trig(w, l: int, f: int, out: int) -> None:
    """Field ``out`` (6) = cos/sin of the Euler angles of the state at field ``f``: trig of y
    (the monitor, the controller and the first RK4 stage read it) or trig_t of yt."""
    cf, sf, ct, st, cp, sp = euler_trig(w, f, l)
    _put_trig(w, l, out, cf, sf, ct, st, cp, sp)


@njit_inline
def small_angles(w, l: int, f: int) -> int:
    """1 if every Euler angle of the state at field f has the reduction-free sincos
    (:func:`quadlaw._trig.below_reduction`: |angle| < 0.785 rad, not nan), else 0."""
    return blend(below_reduction(w[(f + 3) * L + l]) & below_reduction(w[(f + 4) * L + l])
                 & below_reduction(w[(f + 5) * L + l]), 1, 0)


@njit_inline
def store_trig_small(w, l: int, f: int, out: int) -> None:
    """:func:`store_trig` when every angle is below the reduction (:func:`small_angles`): the
    same bits by :func:`quadlaw._trig.sincos_small`."""
    sf, cf = sincos_small(w[(f + 3) * L + l])
    st, ct = sincos_small(w[(f + 4) * L + l])
    sp, cp = sincos_small(w[(f + 5) * L + l])
    _put_trig(w, l, out, cf, sf, ct, st, cp, sp)


@njit_inline
def _put_trig(w, l: int, out: int, cf: float, sf: float, ct: float, st: float, cp: float, sp: float) -> None:
    """Field ``out`` (6) = [cos phi, sin phi, cos theta, sin theta, cos psi, sin psi] of lane l."""
    w[out * L + l] = cf
    w[(out + 1) * L + l] = sf
    w[(out + 2) * L + l] = ct
    w[(out + 3) * L + l] = st
    w[(out + 4) * L + l] = cp
    w[(out + 5) * L + l] = sp


@njit_inline
def stage_at_y(w, l: int) -> None:
    """yt = y: the first stage's state, for what reads yt there (the disturbance terms)."""
    for c in range(12):
        w[(F_YT + c) * L + l] = w[(F_Y + c) * L + l]


@njit_inline
def rk4_stage(w, l: int, wgt: float, nxt: float, t_over_m: float, f_at: int, f_trig: int, f_from: int) -> None:
    """One RK4 stage of the Euler plant at the state in field f_at (its trig in f_trig) under
    the held wrench u and the channel accelerations d: k = f(state) (eq. (7) corrected with
    eqs. (16)-(17), :func:`quadlaw.plant.model._derivative_trig_into` term for term),
    ya = from + wgt k (from: the field f_from, ya itself after the first stage), yt = y + nxt k.
    The first stage is at y (f_at = F_Y, f_trig = F_TRIG, f_from = F_Y: no copy of y into yt
    and ya, the same sums), a later one at yt (F_YT, F_TRIG_T, F_YA). t_over_m: T / m (m/s^2,
    :func:`thrust_accel`)."""
    cf, sf, ct, st = w[f_trig * L + l], w[(f_trig + 1) * L + l], w[(f_trig + 2) * L + l], w[(f_trig + 3) * L + l]
    cp, sp = w[(f_trig + 4) * L + l], w[(f_trig + 5) * L + l]
    s9, s10, s11 = w[(f_at + 9) * L + l], w[(f_at + 10) * L + l], w[(f_at + 11) * L + l]
    b3x = cp * st + ct * sf * sp  # b3 = R_WB e3, eq. (1) corrected
    b3y = sp * st - cp * ct * sf
    b3z = cf * ct
    k0, k1, k2 = w[(f_at + 6) * L + l], w[(f_at + 7) * L + l], w[(f_at + 8) * L + l]
    k3, k4, k5 = s9, s10, s11
    k6 = b3x * t_over_m + w[F_D * L + l]
    k7 = b3y * t_over_m + w[(F_D + 1) * L + l]
    k8 = b3z * t_over_m - w[(F_P + P_G) * L + l] + w[(F_D + 2) * L + l]
    wBx = ct * s9 - st * cf * s11  # eq. (3)
    wBy = s10 + sf * s11
    wBz = st * s9 + cf * ct * s11
    J0, J1, J2 = w[(F_P + P_J) * L + l], w[(F_P + P_J + 1) * L + l], w[(F_P + P_J + 2) * L + l]
    J3, J4, J5 = w[(F_P + P_J + 3) * L + l], w[(F_P + P_J + 4) * L + l], w[(F_P + P_J + 5) * L + l]
    J6, J7, J8 = w[(F_P + P_J + 6) * L + l], w[(F_P + P_J + 7) * L + l], w[(F_P + P_J + 8) * L + l]
    hx = J0 * wBx + J1 * wBy + J2 * wBz
    hy = J3 * wBx + J4 * wBy + J5 * wBz
    hz = J6 * wBx + J7 * wBy + J8 * wBz
    rx = w[(F_U + 1) * L + l] - (wBy * hz - wBz * hy)  # eq. (6)
    ry = w[(F_U + 2) * L + l] - (wBz * hx - wBx * hz)
    rz = w[(F_U + 3) * L + l] - (wBx * hy - wBy * hx)
    a0 = sf * st * s9 * s11 - ct * cf * s10 * s11 - st * s10 * s9  # eq. (4)
    a1 = cf * s9 * s11
    a2 = -sf * ct * s9 * s11 - st * cf * s10 * s11 + ct * s10 * s9
    q = F_P + P_JINV
    vx = w[q * L + l] * rx + w[(q + 1) * L + l] * ry + w[(q + 2) * L + l] * rz - a0
    vy = w[(q + 3) * L + l] * rx + w[(q + 4) * L + l] * ry + w[(q + 5) * L + l] * rz - a1
    vz = w[(q + 6) * L + l] * rx + w[(q + 7) * L + l] * ry + w[(q + 8) * L + l] * rz - a2
    icf = 1.0 / cf  # R_omega^-1 (errata section 2)
    tf = sf * icf
    k9 = (ct * vx + st * vz) + w[(F_D + 3) * L + l]
    k10 = (st * tf * vx + vy - ct * tf * vz) + w[(F_D + 4) * L + l]
    k11 = ((-st * vx + ct * vz) * icf) + w[(F_D + 5) * L + l]
    _accumulate(w, l, 0, k0, wgt, nxt, f_from)
    _accumulate(w, l, 1, k1, wgt, nxt, f_from)
    _accumulate(w, l, 2, k2, wgt, nxt, f_from)
    _accumulate(w, l, 3, k3, wgt, nxt, f_from)
    _accumulate(w, l, 4, k4, wgt, nxt, f_from)
    _accumulate(w, l, 5, k5, wgt, nxt, f_from)
    _accumulate(w, l, 6, k6, wgt, nxt, f_from)
    _accumulate(w, l, 7, k7, wgt, nxt, f_from)
    _accumulate(w, l, 8, k8, wgt, nxt, f_from)
    _accumulate(w, l, 9, k9, wgt, nxt, f_from)
    _accumulate(w, l, 10, k10, wgt, nxt, f_from)
    _accumulate(w, l, 11, k11, wgt, nxt, f_from)


@njit_inline
def thrust_accel(w, l: int) -> float:
    """T / m of the held wrench u and the plant's mass (m/s^2)."""
    return w[F_U * L + l] / w[(F_P + P_MASS) * L + l]


@njit_inline
def _accumulate(w, l: int, c: int, k: float, wgt: float, nxt: float, f_from: int) -> None:
    """ya[c] = from[c] + wgt k, yt[c] = y[c] + nxt k (:func:`accumulate_from` on the Euler
    plant's fields)."""
    accumulate_from(w, l, c, k, wgt, nxt, F_Y, F_YA, F_YT, f_from)


@njit_inline
def accumulate(w, l: int, c: int, k: float, wgt: float, nxt: float, f_state: int, f_sum: int, f_stage: int) -> None:
    """An RK4 stage's k into entry c of the sum and the next stage's state: sum[c] += wgt k,
    stage[c] = state[c] + nxt k (the scalar kernel's order of operations), the fields of the
    Euler plant (y, ya, yt) or of the SO(3) plant (z, za, zt)."""
    accumulate_from(w, l, c, k, wgt, nxt, f_state, f_sum, f_stage, f_sum)


@njit_inline
def accumulate_from(w, l: int, c: int, k: float, wgt: float, nxt: float, f_state: int, f_sum: int, f_stage: int,
                    f_from: int) -> None:
    """:func:`accumulate` with the sum's previous value read from field f_from: sum[c] =
    from[c] + wgt k (the first stage's from is the state itself: the bits of sum = state, then
    sum += wgt k)."""
    w[(f_sum + c) * L + l] = w[(f_from + c) * L + l] + wgt * k
    w[(f_stage + c) * L + l] = w[(f_state + c) * L + l] + nxt * k


@njit_inline
def rk4_end(w, l: int) -> None:
    """y = ya on a lane that flies; a stopped or padding lane keeps its state."""
    alive = w[F_ALIVE * L + l] != 0.0
    for c in range(12):
        v = w[(F_YA + c) * L + l]
        w[(F_Y + c) * L + l] = keep(alive, v, w[(F_Y + c) * L + l])


@njit_inline
def divergence(w, l: int, tilt: float, cos_phi: float, speed2: float, distance2: float) -> int:
    """why = the divergence reason of y (sim/_kernel.py ``_divergence_reason``, its order of
    tests) from the trig field; 0 for a lane that does not fly. speed2, distance2: the squared
    bounds (m^2/s^2, m^2). Returns 1 if the lane stops here, else 0."""
    finite = True
    for c in range(12):
        finite = finite & math.isfinite(w[(F_Y + c) * L + l])
    for c in range(4):
        finite = finite & math.isfinite(w[(F_OM + c) * L + l])
    cphi, ctheta = w[F_TRIG * L + l], w[(F_TRIG + 2) * L + l]
    vx, vy, vz = w[(F_Y + 6) * L + l], w[(F_Y + 7) * L + l], w[(F_Y + 8) * L + l]
    px, py, pz = w[F_Y * L + l], w[(F_Y + 1) * L + l], w[(F_Y + 2) * L + l]
    why = float(K.REASON_NONE)
    why = blend(px * px + py * py + pz * pz > distance2, float(K.REASON_DISTANCE), why)
    why = blend(vx * vx + vy * vy + vz * vz > speed2, float(K.REASON_SPEED), why)
    why = blend(cphi * ctheta < tilt, float(K.REASON_TILT), why)
    why = blend(abs(cphi) < cos_phi, float(K.REASON_SINGULAR), why)
    why = blend(not finite, float(K.REASON_NONFINITE), why)
    why = blend(w[F_ALIVE * L + l] != 0.0, why, 0.0)
    w[F_WHY * L + l] = why
    return blend(why != 0.0, 1, 0)


@njit_inline
def control_prepare(w, l: int, keep: bool) -> None:
    """u_prev = u (the metrics' wrench change), and with ``keep`` (a block with a lane not
    flying; a constant at each call) aux_prev = aux: what a stopped lane keeps through the
    control sample."""
    for c in range(4):
        w[(F_UPREV + c) * L + l] = w[(F_U + c) * L + l]
    if keep:
        for c in range(AUX_SIZE):
            w[(F_AUXPREV + c) * L + l] = w[(F_AUX + c) * L + l]


@njit_inline
def control_finish(w, l: int, first: bool, dtc: float, keep: bool) -> int:
    """After the control sample: with ``keep`` (as :func:`control_prepare`'s; without it every
    lane flies and the blends would keep nothing) a lane not flying keeps its last wrench and
    diagnostics (:func:`keep_stopped`), then :func:`finish_flying`. Returns 1 for a lane
    stopped here, else 0."""
    if keep:
        keep_stopped(w, l)
    return finish_flying(w, l, first, dtc)


@njit_inline
def keep_stopped(w, l: int) -> None:
    """A lane not flying keeps its last wrench u and diagnostics aux (u_prev, aux_prev: what
    :func:`control_prepare` saved with ``keep``)."""
    on = w[F_ALIVE * L + l] != 0.0
    for c in range(4):
        q = (F_U + c) * L + l
        w[q] = keep(not on, w[(F_UPREV + c) * L + l], w[q])
    for c in range(AUX_SIZE):
        q = (F_AUX + c) * L + l
        w[q] = keep(not on, w[(F_AUXPREV + c) * L + l], w[q])


@njit_inline
def finish_flying(w, l: int, first: bool, dtc: float) -> int:
    """A flying lane whose wrench is not finite stops (:func:`control_check`), then the running
    metrics of a lane still flying (:func:`sample_metrics`; ``first``: the flight's first
    sample, dtc the control period in s). Returns 1 for a lane stopped here, else 0."""
    stopped = control_check(w, l)
    sample_metrics(w, l, first, w[(F_AUX + 3) * L + l], w[F_SAT * L + l], dtc)
    return stopped


@njit_inline
def control_check(w, l: int) -> int:
    """A flying lane whose wrench u is not finite stops (sim/_kernel.py's Reason.CONTROL): why =
    REASON_CONTROL, alive = 0; returns 1 for such a lane, else 0."""
    finite = True
    for c in range(4):
        finite = finite & math.isfinite(w[(F_U + c) * L + l])
    bad = (w[F_ALIVE * L + l] != 0.0) & (not finite)
    w[F_WHY * L + l] = keep(bad, float(K.REASON_CONTROL), w[F_WHY * L + l])
    w[F_ALIVE * L + l] = keep(bad, 0.0, w[F_ALIVE * L + l])
    return blend(bad, 1, 0)


@njit_inline
def position_error2(w, l: int) -> float:
    """|e|^2 of y's position against the reference sample in the ref field."""
    ex = w[F_Y * L + l] - w[F_REF * L + l]
    ey = w[(F_Y + 1) * L + l] - w[(F_REF + 5) * L + l]
    ez = w[(F_Y + 2) * L + l] - w[(F_REF + 10) * L + l]
    return ex * ex + ey * ey + ez * ez


@njit_inline
def _add(w, l: int, m: int, v: float, on: bool) -> None:
    """mt[m] += v where on (a flying lane)."""
    q = (F_MT + m) * L + l
    w[q] = keep(on, w[q] + v, w[q])


@njit_inline
def _put(w, l: int, m: int, v: float, on: bool) -> None:
    """mt[m] = v where on."""
    q = (F_MT + m) * L + l
    w[q] = keep(on, v, w[q])


@njit_inline
def sample_metrics(w, l: int, first: bool, flags: float, sat: float, dtc: float) -> None:
    """sim/_kernel.py ``_sample_metrics`` on a flying lane at a control sample (``first``: the
    flight's first sample, k = 0), from u and u_prev; the same operations in the same order."""
    on = w[F_ALIVE * L + l] != 0.0
    e2 = position_error2(w, l)
    e = math.sqrt(e2)
    later = on & (not first)
    _add(w, l, K.M_SSE, 0.5 * (w[(F_MT + K.M_LAST_E2) * L + l] + e2) * dtc, later)
    _add(w, l, K.M_IAE, 0.5 * (w[(F_MT + K.M_LAST_E) * L + l] + e) * dtc, later)
    _add(w, l, K.M_TIME, dtc, later)
    for c in range(4):
        _add(w, l, K.M_TV + c, abs(w[(F_U + c) * L + l] - w[(F_UPREV + c) * L + l]), later)
    _put(w, l, K.M_MAXE, max(w[(F_MT + K.M_MAXE) * L + l], e), on)
    _put(w, l, K.M_LAST_E, e, on)
    _put(w, l, K.M_LAST_E2, e2, on)
    _add(w, l, K.M_EFFORT_TIME, dtc, on)
    _add(w, l, K.M_T_LIMITED, dtc, on & (flags != 0.0))
    _add(w, l, K.M_N_LIMITED, 1.0, on & (flags != 0.0))
    _add(w, l, K.M_T_SATURATED, dtc, on & (sat != 0.0))
    T = w[F_U * L + l]
    u1, u2, u3 = w[(F_U + 1) * L + l], w[(F_U + 2) * L + l], w[(F_U + 3) * L + l]
    tau2 = u1 * u1 + u2 * u2 + u3 * u3
    _put(w, l, K.M_PEAK_T, max(w[(F_MT + K.M_PEAK_T) * L + l], abs(T)), on)
    _add(w, l, K.M_SS_T, T * T * dtc, on)
    _put(w, l, K.M_PEAK_TAU, max(w[(F_MT + K.M_PEAK_TAU) * L + l], tau2), on)
    _add(w, l, K.M_SS_TAU, tau2 * dtc, on)


@njit_inline
def final_metrics(w, l: int, span: float) -> None:
    """sim/_kernel.py ``_final_metrics``: close the trapezoid with the final state (span: s
    since the last sample) on a lane still flying."""
    on = w[F_ALIVE * L + l] != 0.0
    e2 = position_error2(w, l)
    e = math.sqrt(e2)
    _add(w, l, K.M_SSE, 0.5 * (w[(F_MT + K.M_LAST_E2) * L + l] + e2) * span, on)
    _add(w, l, K.M_IAE, 0.5 * (w[(F_MT + K.M_LAST_E) * L + l] + e) * span, on)
    _add(w, l, K.M_TIME, span, on)
    _put(w, l, K.M_MAXE, max(w[(F_MT + K.M_MAXE) * L + l], e), on)
    _put(w, l, K.M_LAST_E, e, on)
    _put(w, l, K.M_LAST_E2, e2, on)


@njit_inline
def _term(w, l: int, j: int, kind: int, t: float):
    """(applies, channel, value) of disturbance term j of kind code ``kind`` on lane l at time t
    and the stage state yt: sinusoid A sin(2 pi f t + phase) for t >= t_on, state-sine
    A sin(k yt[index] + phase)."""
    o = (F_DP + j * TERM_SIZE) * L + l
    a_t = w[o + sinusoid.AMPLITUDE * L] * sin(2.0 * math.pi * w[o + sinusoid.FREQUENCY * L] * t
                                              + w[o + sinusoid.PHASE * L])
    v_time = blend(t >= w[o + sinusoid.T_ON * L], a_t, 0.0)
    idx = w[o + state_sine.INDEX * L]
    x = w[(F_YT + 11) * L + l]
    for c in range(11):
        x = blend(idx == float(c), w[(F_YT + c) * L + l], x)
    v_state = w[o + state_sine.AMPLITUDE * L] * sin(w[o + state_sine.WAVENUMBER * L] * x + w[o + state_sine.PHASE * L])
    on = (kind == sinusoid.CODE) | (kind == state_sine.CODE)
    return on, w[o], blend(kind == sinusoid.CODE, v_time, v_state)  # both kinds: channel first


@njit_inline
def _add_channel(d0, d1, d2, d3, d4, d5, on: bool, ch: float, v: float):
    """The six channel accelerations with v added to channel ch (where on)."""
    return (blend(on & (ch == 0.0), d0 + v, d0), blend(on & (ch == 1.0), d1 + v, d1),
            blend(on & (ch == 2.0), d2 + v, d2), blend(on & (ch == 3.0), d3 + v, d3),
            blend(on & (ch == 4.0), d4 + v, d4), blend(on & (ch == 5.0), d5 + v, d5))


@njit_inline
def disturbance(w, l: int, t: float, kind0: int, kind1: int) -> None:
    """d = the disturbance terms' channel accelerations at time t (s) and the stage state yt
    (``disturbances/_kernel.py``'s ``disturbance_into`` for the kinds sinusoid and state-sine,
    codes kind0 and kind1, -1 for no term): each term's value added to its channel in the
    terms' order, the other channels 0.0."""
    on, ch, v = _term(w, l, 0, kind0, t)
    d = _add_channel(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, on, ch, v)
    on, ch, v = _term(w, l, 1, kind1, t)
    d0, d1, d2, d3, d4, d5 = _add_channel(d[0], d[1], d[2], d[3], d[4], d[5], on, ch, v)
    w[F_D * L + l] = d0
    w[(F_D + 1) * L + l] = d1
    w[(F_D + 2) * L + l] = d2
    w[(F_D + 3) * L + l] = d3
    w[(F_D + 4) * L + l] = d4
    w[(F_D + 5) * L + l] = d5
