"""The compiled simulation loop: fixed-step RK4, zero-order-hold control, monitoring, logging.

Physics only computes derivatives (``model._derivative_into``); this module steps them.
``run_batch`` advances every vehicle of a batch from step ``k0`` to ``k1`` in parallel
(``prange``); everything a vehicle needs to continue lives in the in/out arrays, so the slow
path for a user's Python controller calls it once per control period, the fast path once.
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import njit, pjit, prange
from ..actuators import _allocate, _mixer_into, _motor_derivative, _wrench_from_speeds
from ..control._kernel import WS_SIZE, controller_step
from ..control.layout import AUX_FLAGS, AUX_SIZE, FAMILY_EXTERNAL, G_FAMILY
from ..disturbances._kernel import DIST_SCRATCH, disturbance_into
from ..model import _derivative_into

# Actuator modes.
MODE_IDEAL = 0  # wrench applied as commanded (the paper)
MODE_ROTORS = 1  # allocation with saturation, rotor speeds with first-order lag
MODE_ROTORS_INSTANT = 2  # allocation with saturation, no motor lag

# Status and divergence reasons.
STATUS_OK = 0
STATUS_DIVERGED = 1
REASON_NONE, REASON_NONFINITE, REASON_TILT, REASON_SINGULAR, REASON_SPEED, REASON_DISTANCE = range(6)

# Bounds vector.
B_TILT, B_COS_PHI, B_SPEED, B_DISTANCE = range(4)

# Running metrics (per vehicle), accumulated at control samples on the true state.
M_SSE = 0  # integral of |e|^2 dt, m^2 s (e = position - reference)
M_IAE = 1  # integral of |e| dt, m s
M_MAXE = 2  # max |e|, m
M_T_LIMITED = 3  # s with an explicit acceleration limit active
M_T_SATURATED = 4  # s with rotor saturation (rotor modes)
M_TV = 5  # 4 entries: total variation of the commanded wrench (N, N m)
M_PEAK_T = 9  # N
M_SS_T = 10  # integral of T^2 dt
M_PEAK_TAU = 11  # N m, max |tau|
M_SS_TAU = 12  # integral of |tau|^2 dt
M_N_LIMITED = 13  # number of limited control samples
M_LAST_E = 14  # |e| at the last control sample, m
M_TIME = 15  # s of metric time accumulated
M_SIZE = 16


@njit
def _splitmix_next(rng: np.ndarray, i: int) -> float:
    """Uniform (0, 1) from a per-vehicle splitmix64 counter (deterministic, thread-safe)."""
    z = rng[i] + np.uint64(0x9E3779B97F4A7C15)
    rng[i] = z
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    z = z ^ (z >> np.uint64(31))
    return (float(z >> np.uint64(11)) + 0.5) * (1.0 / 9007199254740992.0)


@njit
def _normal(rng: np.ndarray, i: int) -> float:
    """Standard normal sample (Box-Muller) from the vehicle's counter."""
    u1 = _splitmix_next(rng, i)
    u2 = _splitmix_next(rng, i)
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)


@njit
def _plant_rhs(
    t: float, y: np.ndarray, mode: int, ucmd: np.ndarray, wcmd: np.ndarray, p: np.ndarray,
    M: np.ndarray, dk: np.ndarray, do: np.ndarray, dprm: np.ndarray, out: np.ndarray,
    d6: np.ndarray, wr: np.ndarray, dws: np.ndarray, R: np.ndarray,
) -> None:
    """d/dt of the plant state y (16,) = [state (12), rotor speeds (4)]."""
    if mode == MODE_IDEAL:
        for c in range(4):
            wr[c] = ucmd[c]
            out[12 + c] = 0.0
    elif mode == MODE_ROTORS:
        _wrench_from_speeds(M, y[12:16], wr)
        _motor_derivative(p, y[12:16], wcmd, out[12:16])
    else:
        _wrench_from_speeds(M, wcmd, wr)
        for c in range(4):
            out[12 + c] = 0.0
    disturbance_into(dk, do, dprm, t, y[0:12], p, d6, dws, R)
    _derivative_into(y[0:12], wr, p, d6, out[0:12])


@njit
def _check(y: np.ndarray, bounds: np.ndarray) -> int:
    """Divergence reason for state y (0 = fine)."""
    for c in range(16):
        if not math.isfinite(y[c]):
            return REASON_NONFINITE
    cphi = math.cos(y[3])
    if abs(cphi) < bounds[B_COS_PHI]:
        return REASON_SINGULAR
    ctilt = cphi * math.cos(y[4])
    if ctilt < math.cos(bounds[B_TILT]):
        return REASON_TILT
    if y[6] * y[6] + y[7] * y[7] + y[8] * y[8] > bounds[B_SPEED] ** 2:
        return REASON_SPEED
    if y[0] * y[0] + y[1] * y[1] + y[2] * y[2] > bounds[B_DISTANCE] ** 2:
        return REASON_DISTANCE
    return REASON_NONE


@njit
def _run_vehicle(
    i: int,
    k0: int, k1: int, n_total: int, dt: float, ctrl_every: int, save_every: int, mode: int,
    x: np.ndarray, wrot: np.ndarray, wcmd: np.ndarray, ucmd: np.ndarray, cstate: np.ndarray,
    aux: np.ndarray, sat_flags: np.ndarray,
    status: np.ndarray, reason: np.ndarray, t_div: np.ndarray, metrics: np.ndarray,
    plant_p: np.ndarray, ctrl_p: np.ndarray, gains: np.ndarray, ref: np.ndarray,
    dk: np.ndarray, do: np.ndarray, dprm: np.ndarray,
    noise_std: np.ndarray, delay: int, rng: np.ndarray, meas_buf: np.ndarray,
    bounds: np.ndarray, ext_wrench: np.ndarray,
    log_x: np.ndarray, log_ucmd: np.ndarray, log_uapp: np.ndarray, log_w: np.ndarray,
    log_aux: np.ndarray,
) -> None:
    """Advance vehicle i from step k0 to k1 (the body of ``run_batch``)."""
    dtc = dt * ctrl_every
    if status[i] != STATUS_OK:
        return
    p = plant_p[i if plant_p.shape[0] > 1 else 0]
    pn = ctrl_p[i if ctrl_p.shape[0] > 1 else 0]
    g = gains[i if gains.shape[0] > 1 else 0]
    rr = ref[i if ref.shape[0] > 1 else 0]
    dp = dprm[i if dprm.shape[0] > 1 else 0]
    external = int(g[G_FAMILY]) == FAMILY_EXTERNAL
    M = np.empty((4, 4))
    _mixer_into(p, M)
    Minv = np.linalg.inv(M)
    y = np.empty(16)
    ytmp = np.empty(16)
    k1s, k2s, k3s, k4s = np.empty(16), np.empty(16), np.empty(16), np.empty(16)
    d6, wr = np.empty(6), np.empty(4)
    dws, Rs = np.empty(DIST_SCRATCH), np.empty((3, 3))
    ws = np.empty(WS_SIZE)
    sm = np.empty(12)
    for c in range(12):
        y[c] = x[i, c]
    for c in range(4):
        y[12 + c] = wrot[i, c]
    has_noise = False
    for c in range(12):
        if noise_std[c] > 0.0:
            has_noise = True
    nb = delay + 1
    for k in range(k0, k1):
        t = k * dt
        if delay > 0:
            for c in range(12):
                meas_buf[i, k % nb, c] = y[c]
        if k % ctrl_every == 0:
            j = k // ctrl_every
            r = rr[min(j, rr.shape[0] - 1)]
            # what the controller sees: delayed, noisy state
            if delay > 0:
                kk = max(k - delay, 0)
                for c in range(12):
                    sm[c] = meas_buf[i, kk % nb, c]
            else:
                for c in range(12):
                    sm[c] = y[c]
            if has_noise:
                for c in range(12):
                    if noise_std[c] > 0.0:
                        sm[c] += noise_std[c] * _normal(rng, i)
            u_prev0, u_prev1, u_prev2, u_prev3 = ucmd[i, 0], ucmd[i, 1], ucmd[i, 2], ucmd[i, 3]
            if external:
                for c in range(4):
                    ucmd[i, c] = ext_wrench[i, c]
                for c in range(AUX_SIZE):
                    aux[i, c] = 0.0
            else:
                controller_step(g, pn, t, sm, r, cstate[i], ucmd[i], aux[i], ws)
            if mode != MODE_IDEAL:
                sat_flags[i] = _allocate(p, Minv, ucmd[i], wcmd[i], ws)
                if mode == MODE_ROTORS_INSTANT:
                    for c in range(4):
                        y[12 + c] = wcmd[i, c]
            # running metrics on the true state
            mt = metrics[i]
            ex, ey, ez = y[0] - r[0, 0], y[1] - r[1, 0], y[2] - r[2, 0]
            e2 = ex * ex + ey * ey + ez * ez
            e = math.sqrt(e2)
            mt[M_SSE] += e2 * dtc
            mt[M_IAE] += e * dtc
            mt[M_MAXE] = max(mt[M_MAXE], e)
            mt[M_LAST_E] = e
            mt[M_TIME] += dtc
            if aux[i, AUX_FLAGS] != 0.0:
                mt[M_T_LIMITED] += dtc
                mt[M_N_LIMITED] += 1.0
            if sat_flags[i] != 0:
                mt[M_T_SATURATED] += dtc
            if k > 0:
                mt[M_TV] += abs(ucmd[i, 0] - u_prev0)
                mt[M_TV + 1] += abs(ucmd[i, 1] - u_prev1)
                mt[M_TV + 2] += abs(ucmd[i, 2] - u_prev2)
                mt[M_TV + 3] += abs(ucmd[i, 3] - u_prev3)
            T = ucmd[i, 0]
            tau2 = ucmd[i, 1] ** 2 + ucmd[i, 2] ** 2 + ucmd[i, 3] ** 2
            mt[M_PEAK_T] = max(mt[M_PEAK_T], abs(T))
            mt[M_SS_T] += T * T * dtc
            mt[M_PEAK_TAU] = max(mt[M_PEAK_TAU], math.sqrt(tau2))
            mt[M_SS_TAU] += tau2 * dtc
        if save_every > 0 and k % save_every == 0:
            _log(i, k // save_every, y, mode, ucmd[i], wcmd[i], M, aux[i], wr,
                 log_x, log_ucmd, log_uapp, log_w, log_aux)
        # classical RK4 with the wrench (or rotor command) held over the step
        _plant_rhs(t, y, mode, ucmd[i], wcmd[i], p, M, dk, do, dp, k1s, d6, wr, dws, Rs)
        for c in range(16):
            ytmp[c] = y[c] + 0.5 * dt * k1s[c]
        _plant_rhs(t + 0.5 * dt, ytmp, mode, ucmd[i], wcmd[i], p, M, dk, do, dp, k2s, d6, wr, dws, Rs)
        for c in range(16):
            ytmp[c] = y[c] + 0.5 * dt * k2s[c]
        _plant_rhs(t + 0.5 * dt, ytmp, mode, ucmd[i], wcmd[i], p, M, dk, do, dp, k3s, d6, wr, dws, Rs)
        for c in range(16):
            ytmp[c] = y[c] + dt * k3s[c]
        _plant_rhs(t + dt, ytmp, mode, ucmd[i], wcmd[i], p, M, dk, do, dp, k4s, d6, wr, dws, Rs)
        for c in range(16):
            y[c] += dt / 6.0 * (k1s[c] + 2.0 * k2s[c] + 2.0 * k3s[c] + k4s[c])
        why = _check(y, bounds)
        if why != REASON_NONE:
            status[i] = STATUS_DIVERGED
            reason[i] = why
            t_div[i] = (k + 1) * dt
            break
    if status[i] == STATUS_OK and save_every > 0 and k1 == n_total and n_total % save_every == 0:
        _log(i, n_total // save_every, y, mode, ucmd[i], wcmd[i], M, aux[i], wr,
             log_x, log_ucmd, log_uapp, log_w, log_aux)
    for c in range(12):
        x[i, c] = y[c]
    for c in range(4):
        wrot[i, c] = y[12 + c]


@pjit
def run_batch(
    k0: int, k1: int, n_total: int, dt: float, ctrl_every: int, save_every: int, mode: int,
    x: np.ndarray, wrot: np.ndarray, wcmd: np.ndarray, ucmd: np.ndarray, cstate: np.ndarray,
    aux: np.ndarray, sat_flags: np.ndarray,
    status: np.ndarray, reason: np.ndarray, t_div: np.ndarray, metrics: np.ndarray,
    plant_p: np.ndarray, ctrl_p: np.ndarray, gains: np.ndarray, ref: np.ndarray,
    dk: np.ndarray, do: np.ndarray, dprm: np.ndarray,
    noise_std: np.ndarray, delay: int, rng: np.ndarray, meas_buf: np.ndarray,
    bounds: np.ndarray, ext_wrench: np.ndarray,
    log_x: np.ndarray, log_ucmd: np.ndarray, log_uapp: np.ndarray, log_w: np.ndarray,
    log_aux: np.ndarray,
) -> None:
    """Advance every running vehicle from step k0 to k1 (time k dt); see the module docstring.

    Shapes: x (N, 12); wrot, wcmd, ucmd (N, 4); cstate (N, C_SIZE); aux (N, AUX_SIZE);
    plant_p, ctrl_p (N or 1, PACKED_SIZE); gains (N or 1, G_SIZE); ref (N or 1, K, 4, 5) at
    control samples; dprm (N or 1, L); meas_buf (N, delay + 1, 12); logs (N, n_save, ...).
    """
    for i in prange(x.shape[0]):
        _run_vehicle(
            np.int64(i), k0, k1, n_total, dt, ctrl_every, save_every, mode, x, wrot, wcmd, ucmd, cstate, aux, sat_flags, status, reason, t_div, metrics, plant_p, ctrl_p, gains, ref, dk, do, dprm, noise_std, delay, rng, meas_buf, bounds, ext_wrench, log_x, log_ucmd, log_uapp, log_w, log_aux,
        )


@njit
def _log(
    i: int, j: int, y: np.ndarray, mode: int, ucmd: np.ndarray, wcmd: np.ndarray, M: np.ndarray,
    aux: np.ndarray, wr: np.ndarray, log_x: np.ndarray, log_ucmd: np.ndarray,
    log_uapp: np.ndarray, log_w: np.ndarray, log_aux: np.ndarray,
) -> None:
    """Write one log row (state, commanded and applied wrench, rotor speeds, aux)."""
    for c in range(12):
        log_x[i, j, c] = y[c]
    if mode == MODE_IDEAL:
        for c in range(4):
            wr[c] = ucmd[c]
    else:
        _wrench_from_speeds(M, y[12:16], wr)
    for c in range(4):
        log_ucmd[i, j, c] = ucmd[c]
        log_uapp[i, j, c] = wr[c]
        log_w[i, j, c] = y[12 + c]
    for c in range(aux.shape[0]):
        log_aux[i, j, c] = aux[c]
