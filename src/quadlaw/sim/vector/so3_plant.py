"""The SO(3) plant (``plant="so3"``, :mod:`quadlaw.plant.so3`) on the vector kernel's lanes: the
RK4 stages of the quaternion state ``z`` (13,) in the block's z, zt, za fields, the quaternion
renormalised after each step, and the 12-state Euler view ``y`` the controllers, the monitor
and the log read. The same operations in the same order as the scalar kernel
(``sim/_kernel.py`` with its ``plant`` group), so a vehicle's bits do not depend on the kernel.

The stages need no trig: R_WB comes from the quaternion. Trig is in the Euler view alone
(:func:`quadlaw.plant.so3.euler_view`: one asin, two atan2 and the sincos of phi and theta,
which are also the trig field's), once a step; the RK4 stages compute a view of their own only
when the flight has disturbance terms, which read it (and whose Euler channels enter through
R_omega, from that view's trig).
"""

from __future__ import annotations

import math

from ..._blend import blend
from ..._jit import njit_borrow, njit_inline
from ..._trig import sincos
from ...plant.params import P_G, P_J, P_JINV, P_MASS
from ...plant.so3 import Z_SIZE, euler_view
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
    LANES,
    lanes,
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
def derivative(w, l: int, t_over_m: float, ex: float, ey: float, ez: float):
    """k = dz/dt (13 floats) of the stage state zt under the held wrench u (t_over_m: T / m,
    m/s^2), the channel accelerations d and the Euler channels' body acceleration (ex, ey, ez)
    (``plant.so3._so3_derivative_w_into`` term for term)."""
    qw, qx, qy, qz = w[(F_ZT + 3) * L + l], w[(F_ZT + 4) * L + l], w[(F_ZT + 5) * L + l], w[(F_ZT + 6) * L + l]
    wx, wy, wz = w[(F_ZT + 10) * L + l], w[(F_ZT + 11) * L + l], w[(F_ZT + 12) * L + l]
    k0, k1, k2 = w[(F_ZT + 7) * L + l], w[(F_ZT + 8) * L + l], w[(F_ZT + 9) * L + l]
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
def stage(w, l: int, wgt: float, nxt: float, ex: float, ey: float, ez: float) -> None:
    """One RK4 stage, at zt: k = dz/dt (:func:`derivative`, T / m from the tm field),
    za += wgt k, zt = z + nxt k (at the first stage zt = za = z, which the previous step's end
    and :func:`load_block` leave)."""
    k0, k1, k2, k3, k4, k5, k6, k7, k8, k9, k10, k11, k12 = derivative(w, l, w[F_TM * L + l], ex, ey, ez)
    # one call an entry: a loop over k's entries indexes the tuple at run time, and stays scalar
    stages.accumulate(w, l, 0, k0, wgt, nxt, F_Z, F_ZA, F_ZT)
    stages.accumulate(w, l, 1, k1, wgt, nxt, F_Z, F_ZA, F_ZT)
    stages.accumulate(w, l, 2, k2, wgt, nxt, F_Z, F_ZA, F_ZT)
    stages.accumulate(w, l, 3, k3, wgt, nxt, F_Z, F_ZA, F_ZT)
    stages.accumulate(w, l, 4, k4, wgt, nxt, F_Z, F_ZA, F_ZT)
    stages.accumulate(w, l, 5, k5, wgt, nxt, F_Z, F_ZA, F_ZT)
    stages.accumulate(w, l, 6, k6, wgt, nxt, F_Z, F_ZA, F_ZT)
    stages.accumulate(w, l, 7, k7, wgt, nxt, F_Z, F_ZA, F_ZT)
    stages.accumulate(w, l, 8, k8, wgt, nxt, F_Z, F_ZA, F_ZT)
    stages.accumulate(w, l, 9, k9, wgt, nxt, F_Z, F_ZA, F_ZT)
    stages.accumulate(w, l, 10, k10, wgt, nxt, F_Z, F_ZA, F_ZT)
    stages.accumulate(w, l, 11, k11, wgt, nxt, F_Z, F_ZA, F_ZT)
    stages.accumulate(w, l, 12, k12, wgt, nxt, F_Z, F_ZA, F_ZT)


@njit_inline
def thrust_accel(w, l: int) -> None:
    """The tm field = T / m of the held wrench u and the plant's mass (m/s^2): the same for
    the four stages of a step."""
    w[F_TM * L + l] = w[F_U * L + l] / w[(F_P + P_MASS) * L + l]


@njit_inline
def _settle(w, l: int, c: int, v: float, on: bool) -> None:
    """z[c] = v where on (a lane that flies), else unchanged; zt[c] = za[c] = z[c]: the next
    step's first stage evaluates at z, its sum starts from z."""
    q = (F_Z + c) * L + l
    x = blend(on, v, w[q])
    w[q] = x
    w[(F_ZT + c) * L + l] = x
    w[(F_ZA + c) * L + l] = x


@njit_inline
def _keep(w, q: int, v: float, on: bool) -> None:
    """w[q] = v where on (a lane that flies), else unchanged."""
    w[q] = blend(on, v, w[q])


@njit_inline
def end(w, l: int) -> None:
    """On a lane that flies: z = za with its quaternion renormalised
    (``plant.so3._normalize_quaternion``), y = its Euler view (yaw continued from y's) and the
    trig field = cos/sin of y's angles (phi's and theta's from the view: the same numbers);
    zt = za = z for the next step. A stopped or padding lane keeps z, y and trig."""
    on = w[F_ALIVE * L + l] != 0.0
    qw, qx, qy, qz = w[(F_ZA + 3) * L + l], w[(F_ZA + 4) * L + l], w[(F_ZA + 5) * L + l], w[(F_ZA + 6) * L + l]
    n = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    qw, qx, qy, qz = qw / n, qx / n, qy / n, qz / n
    wx, wy, wz = w[(F_ZA + 10) * L + l], w[(F_ZA + 11) * L + l], w[(F_ZA + 12) * L + l]
    phi, theta, psi, phid, thetad, psid, cf, sf, ct, st = euler_view(qw, qx, qy, qz, wx, wy, wz, w[(F_Y + 5) * L + l])
    sp, cp = sincos(psi)
    for c in range(3):
        pc, vc = w[(F_ZA + c) * L + l], w[(F_ZA + 7 + c) * L + l]
        _settle(w, l, c, pc, on)
        _settle(w, l, 7 + c, vc, on)
        _keep(w, (F_Y + c) * L + l, pc, on)
        _keep(w, (F_Y + 6 + c) * L + l, vc, on)
    _settle(w, l, 3, qw, on)
    _settle(w, l, 4, qx, on)
    _settle(w, l, 5, qy, on)
    _settle(w, l, 6, qz, on)
    _settle(w, l, 10, wx, on)
    _settle(w, l, 11, wy, on)
    _settle(w, l, 12, wz, on)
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
    number of lanes that stop. Three lane loops, as the Euler plant's ``kernel._step_block``:
    T / m, the four stages in a loop over them (no copy of z: the previous step's end left
    zt = za = z), the end of the step with the monitor. One copy of the stage: with the last
    stage in the end's loop (its sum kept in registers) the step runs faster but compiles
    longer (numba copies each inlined function's IR; docs/simulator.md has the numbers).
    The last stage's zt is computed and not read."""
    kind0, kind1 = -1, -1
    if dist is not None:
        kinds = dist[0]
        kind0, kind1 = kinds[0], kinds[1] if kinds.shape[0] > 1 else -1
    for l in range(lanes(w)):  # not L: eight divisions of a known count stay scalar
        thrust_accel(w, l)
    for st in range(4):
        ts = t if st == 0 else (t + dt if st == 3 else t + h2)
        wgt = h6 if st == 0 or st == 3 else 2.0 * h6
        nxt = h2 if st < 2 else dt
        if dist is not None:
            if st == 0:
                for l in range(L):
                    view_of_y(w, l)
            else:
                for l in range(L):
                    stage_view(w, l)
        for l in range(L):
            ex, ey, ez = 0.0, 0.0, 0.0
            if dist is not None:
                ex, ey, ez = channels(w, l, ts, kind0, kind1)
            stage(w, l, wgt, nxt, ex, ey, ez)
    stopped = 0
    for l in range(L):
        end(w, l)
        stopped += stages.divergence(w, l, tilt, cos_phi, speed2, distance2)
    return stopped


@njit_borrow
def load_block(w, i0: int, n: int, zs) -> None:
    """The z field of lanes 0 .. LANES - 1 from the SO(3) states zs (N, 13) of vehicles i0 ..,
    and zt = za = z (:func:`step_block`'s first stage); a padding lane copies vehicle i0's (as
    ``kernel._load_block``)."""
    for l in range(L):
        i = i0 + l if i0 + l < n else i0
        for c in range(Z_SIZE):
            v = zs[i, c]
            w[(F_Z + c) * L + l] = v
            w[(F_ZT + c) * L + l] = v
            w[(F_ZA + c) * L + l] = v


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
