"""The compiled stepping kernel: fixed-step RK4, zero-order-hold control, monitoring, logging.

Physics only computes derivatives (``model._derivative_trig_into``); this module steps them.
``run_batch`` advances every running vehicle of a batch from step ``k0`` to ``k1`` (time
``k dt``), in parallel over threads. Everything a vehicle needs to continue lives in the
in/out arrays, so a flight can be advanced in one call or in any number of chunks with the
same bits (``quadlaw.Simulation``). The arrays come in groups, named records of
:mod:`quadlaw.sim.groups`.

Where the command comes from, per call (``SOURCE_*``):

* ``SOURCE_CONTROLLER``: the controller's compiled step, a built-in family's or a user's,
  called through a function pointer (``step_fn``, :mod:`quadlaw.control.step`): one compiled
  loop per group of options serves every controller;
* ``SOURCE_EXTERNAL``: a Python controller. At each control sample the kernel takes the
  measurement (delay buffer, noise: the same streams as the compiled path), writes it to
  ``meas_out`` and pauses there (``pending = 1``); the caller computes the wrench, puts it in
  ``ext`` and calls again, and the kernel applies it and goes on to the next sample;
* ``SOURCE_COMMAND_WRENCH`` / ``SOURCE_COMMAND_ROTORS``: ``ext`` overrides the controller
  (a wrench, or rotor-speed commands for the rotor plant) for the whole call.
"""

from __future__ import annotations

import math
import os
import threading
from concurrent.futures import ThreadPoolExecutor
from typing import Any, NamedTuple

import numpy as np

import numba

from .._compile import compile_first, ensure_compiled, fingerprint, kernel_variant
from .._jit import njit_borrow, njit_entry, njit_hot
from ..plant.actuators import ALLOC_SCRATCH, _allocate, _inverse4_into, _mixer_into, _motor_derivative, _wrench_from_speeds
from ..control.layout import AUX_FLAGS, AUX_SIZE
from ..disturbances._kernel import DIST_SCRATCH, disturbance_into
from ..disturbances.user import add_wrench_into
from ..plant.kinematics import coordinate, euler, euler_rate, position_W, velocity_W
from ..plant.model import _derivative_held_into, _derivative_trig_into, _euler_trig, _euler_trig_inlined
from ..plant.params import P_MASS, P_WMAX, P_WMIN, PACKED_SIZE
from ..plant.so3 import (
    Z_BODY_RATE, Z_QUATERNION, Z_SIZE, _euler_channels_B, _euler_view_into, _normalize_quaternion,
    _so3_derivative_w_into,
)
from .groups import KernelArgs, Rotors, Scratch

# Actuator modes.
MODE_IDEAL = 0  # wrench applied as commanded (the paper)
MODE_ROTORS = 1  # allocation with saturation, rotor speeds with first-order lag
MODE_ROTORS_INSTANT = 2  # allocation with saturation, no motor lag

# Where the command comes from (one value per call).
SOURCE_CONTROLLER = 0  # the built-in family, or the user's compiled step function
SOURCE_EXTERNAL = 1  # a Python controller: pause at each control sample for its wrench
SOURCE_COMMAND_WRENCH = 2  # ext holds a wrench (N, N m) that overrides the controller
SOURCE_COMMAND_ROTORS = 3  # ext holds rotor-speed commands (rad/s), rotor plant only

# Status and divergence reasons.
STATUS_OK = 0
STATUS_DIVERGED = 1
STATUS_CRASHED = 2  # touched the floor too fast
(REASON_NONE, REASON_NONFINITE, REASON_TILT, REASON_SINGULAR, REASON_SPEED, REASON_DISTANCE, REASON_CRASH,
 REASON_CONTROL) = range(8)

# Floor vector (``options.Floor.packed``): height (m), contact wn (rad/s), damping, friction
# (1/s), crash speed (m/s).
F_HEIGHT, F_WN, F_ZETA, F_FRICTION, F_CRASH = range(5)

# Bounds vector: cos(max tilt), min |cos phi|, max speed (m/s), max distance (m).
B_TILT, B_COS_PHI, B_SPEED, B_DISTANCE = range(4)

# Running metrics (per vehicle), accumulated on the true state at the control samples.
# Position-error integrals use the trapezoidal rule over the samples and the final state (the
# definition of :mod:`quadlaw.metrics`); the command is held between samples, so the effort
# integrals (rectangles) are exact.
M_SSE = 0  # integral of |e|^2 dt, m^2 s (e = position - reference)
M_IAE = 1  # integral of |e| dt, m s
M_MAXE = 2  # max |e|, m
M_T_LIMITED = 3  # s with an explicit acceleration limit active
M_T_SATURATED = 4  # s with rotor saturation (rotor modes)
M_TV = 5  # 4 entries: total variation of the commanded wrench (N, N m)
M_PEAK_T = 9  # N
M_SS_T = 10  # integral of T^2 dt
M_PEAK_TAU = 11  # N^2 m^2, max |tau|^2 (simulate reports its root)
M_SS_TAU = 12  # integral of |tau|^2 dt
M_N_LIMITED = 13  # number of limited control samples
M_LAST_E = 14  # |e| at the last sample (control sample, or the final state), m
M_TIME = 15  # s of error integral accumulated (trapezoid intervals)
M_LAST_E2 = 16  # |e|^2 at the last control sample (the open end of the trapezoid)
M_EFFORT_TIME = 17  # s of effort integral accumulated (one control period per sample)
M_SIZE = 18


@njit_borrow
def _splitmix_next(rng: np.ndarray, i: int) -> float:
    """Uniform (0, 1) from a per-vehicle splitmix64 counter (deterministic, thread-safe)."""
    z = rng[i] + np.uint64(0x9E3779B97F4A7C15)
    rng[i] = z
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    z = z ^ (z >> np.uint64(31))
    return (float(z >> np.uint64(11)) + 0.5) * (1.0 / 9007199254740992.0)


@njit_borrow
def _normal(rng: np.ndarray, i: int) -> float:
    """Standard normal sample (Box-Muller) from the vehicle's counter."""
    u1 = _splitmix_next(rng, i)
    u2 = _splitmix_next(rng, i)
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)


@njit_hot
def _divergence_reason(y: np.ndarray, rotor_speed: np.ndarray, bounds: np.ndarray, cphi: float, ctheta: float) -> int:
    """Divergence reason for state y and rotor speeds (0 = fine); cphi, ctheta: cos(phi),
    cos(theta) of y."""
    for c in range(12):
        if not math.isfinite(y[c]):
            return REASON_NONFINITE
    for c in range(4):
        if not math.isfinite(rotor_speed[c]):
            return REASON_NONFINITE
    if abs(cphi) < bounds[B_COS_PHI]:
        return REASON_SINGULAR
    ctilt = cphi * ctheta
    if ctilt < bounds[B_TILT]:
        return REASON_TILT
    vx, vy, vz = velocity_W(y)
    if vx * vx + vy * vy + vz * vz > bounds[B_SPEED] ** 2:
        return REASON_SPEED
    px, py, pz = position_W(y)
    if px * px + py * py + pz * pz > bounds[B_DISTANCE] ** 2:
        return REASON_DISTANCE
    return REASON_NONE


# Event triggers (``ev_trig`` rows: kind, state index, value).
EV_TIME, EV_BELOW, EV_ABOVE = 0, 1, 2


@njit_borrow
def _apply_event(e: int, q: int, ev_set: np.ndarray, ev_rotor: np.ndarray, p: np.ndarray, M: np.ndarray,
                 rotors: bool) -> None:
    """Event e on vehicle row q of ev_set: the plant parameters it sets (NaN: unchanged) and
    the thrust scale of each rotor (the mixer's column: the allocation keeps the nominal)."""
    for c in range(p.shape[0]):
        v = ev_set[q, e, c]
        if not math.isnan(v):
            p[c] = v
    if rotors:
        for b in range(4):
            f = ev_rotor[e, b]
            if f != 1.0:
                for a in range(4):
                    M[a, b] *= f


@njit_borrow
def _fire_events(i: int, t: float, y: np.ndarray, ev_trig: np.ndarray, ev_set: np.ndarray, ev_rotor: np.ndarray,
                 ev_t: np.ndarray, p: np.ndarray, M: np.ndarray, rotors: bool) -> int:
    """Fire vehicle i's events whose trigger holds at time t (s) and state y, once each, in
    their order; their firing time goes to ev_t[i, e]. Returns how many fired."""
    q = i if ev_set.shape[0] > 1 else 0
    fired = 0
    for e in range(ev_trig.shape[0]):
        if not math.isnan(ev_t[i, e]):
            continue
        kind, v = int(ev_trig[e, 0]), ev_trig[e, 2]
        if kind == EV_TIME:
            hit = t >= v
        elif kind == EV_BELOW:
            hit = coordinate(y, int(ev_trig[e, 1])) < v
        else:
            hit = coordinate(y, int(ev_trig[e, 1])) > v
        if hit:
            ev_t[i, e] = t
            _apply_event(e, q, ev_set, ev_rotor, p, M, rotors)
            fired += 1
    return fired


@njit_borrow
def _replay_events(i: int, ev_set: np.ndarray, ev_rotor: np.ndarray, ev_t: np.ndarray, p: np.ndarray, M: np.ndarray,
                   rotors: bool) -> int:
    """Apply again, to fresh rows, the events vehicle i fired in earlier calls: by firing
    time, then by index (the order _fire_events applied them). Returns how many have not
    fired."""
    q = i if ev_set.shape[0] > 1 else 0
    n_ev = ev_t.shape[1]
    last_t, last_e = -math.inf, -1
    for _ in range(n_ev):
        best_t, best_e = math.inf, -1
        for e in range(n_ev):
            te = ev_t[i, e]
            if math.isnan(te):
                continue
            after = te > last_t or (te == last_t and e > last_e)
            if after and (te < best_t or (te == best_t and (best_e < 0 or e < best_e))):
                best_t, best_e = te, e
        if best_e < 0:
            break
        _apply_event(best_e, q, ev_set, ev_rotor, p, M, rotors)
        last_t, last_e = best_t, best_e
    pending = 0
    for e in range(n_ev):
        if math.isnan(ev_t[i, e]):
            pending += 1
    return pending


@njit_borrow
def _contact_into(s: np.ndarray, floor: np.ndarray, d: np.ndarray) -> None:
    """Add the floor's contact accelerations for state s to the channel accelerations d (6,):
    a unilateral spring-damper per unit mass below the plane, viscous friction on the
    horizontal velocity and the Euler rates while in contact."""
    pen = floor[F_HEIGHT] - position_W(s)[2]
    if pen <= 0.0:
        return
    vx, vy, vz = velocity_W(s)
    wn = floor[F_WN]
    a_n = wn * wn * pen - 2.0 * floor[F_ZETA] * wn * vz
    if a_n > 0.0:
        d[2] += a_n
    mu = floor[F_FRICTION]
    d[0] -= mu * vx
    d[1] -= mu * vy
    eta_dot = euler_rate(s)
    for c in range(3):
        d[3 + c] -= mu * eta_dot[c]


@njit_borrow
def _measure(
    i: int, k: int, y: np.ndarray, delay: int, meas_buf: np.ndarray, noise_std: np.ndarray,
    has_noise: bool, rng: np.ndarray, out: np.ndarray,
) -> None:
    """What the controller sees at step k: the state ``delay`` steps ago (the buffer holds the
    last delay + 1 states; before t = delay dt, the initial state), plus white noise drawn
    from the vehicle's counter."""
    if delay > 0:
        nb = delay + 1
        kk = max(k - delay, 0)
        for c in range(12):
            out[c] = meas_buf[i, kk % nb, c]
    else:
        for c in range(12):
            out[c] = y[c]
    if has_noise:
        for c in range(12):
            if noise_std[c] > 0.0:
                out[c] += noise_std[c] * _normal(rng, i)


@njit_borrow
def _any_positive(v: np.ndarray) -> bool:
    """Whether any entry of v is > 0 (a literal False then a bool would compile a callee twice)."""
    for c in range(v.shape[0]):
        if v[c] > 0.0:
            return True
    return False


@njit_hot
def _position_error(y: np.ndarray, ref: np.ndarray, j: int) -> float:
    """|e|^2 of the position against reference row j (rows: (4, 5) samples)."""
    px, py, pz = position_W(y)
    ex, ey, ez = px - ref[j, 0, 0], py - ref[j, 1, 0], pz - ref[j, 2, 0]
    return ex * ex + ey * ey + ez * ez


@njit_hot
def _sample_metrics(
    mt: np.ndarray, k: int, e2: float, uc: np.ndarray, u_prev: np.ndarray, flags: float, sat: int, dtc: float
) -> None:
    """Accumulate the running metrics at the control sample of step k (e2: |e|^2 there)."""
    e = math.sqrt(e2)
    if k > 0:  # trapezoid over the interval since the previous sample
        mt[M_SSE] += 0.5 * (mt[M_LAST_E2] + e2) * dtc
        mt[M_IAE] += 0.5 * (mt[M_LAST_E] + e) * dtc
        mt[M_TIME] += dtc
        for c in range(4):
            mt[M_TV + c] += abs(uc[c] - u_prev[c])
    mt[M_MAXE] = max(mt[M_MAXE], e)
    mt[M_LAST_E] = e
    mt[M_LAST_E2] = e2
    mt[M_EFFORT_TIME] += dtc
    if flags != 0.0:
        mt[M_T_LIMITED] += dtc
        mt[M_N_LIMITED] += 1.0
    if sat != 0:
        mt[M_T_SATURATED] += dtc
    T = uc[0]
    tau2 = uc[1] * uc[1] + uc[2] * uc[2] + uc[3] * uc[3]
    mt[M_PEAK_T] = max(mt[M_PEAK_T], abs(T))
    mt[M_SS_T] += T * T * dtc
    mt[M_PEAK_TAU] = max(mt[M_PEAK_TAU], tau2)
    mt[M_SS_TAU] += tau2 * dtc


@njit_borrow
def _final_metrics(mt: np.ndarray, e2: float, span: float) -> None:
    """Close the trapezoid with the final state (e2: its |e|^2; span: s since the last sample)."""
    e = math.sqrt(e2)
    mt[M_SSE] += 0.5 * (mt[M_LAST_E2] + e2) * span
    mt[M_IAE] += 0.5 * (mt[M_LAST_E] + e) * span
    mt[M_TIME] += span
    mt[M_MAXE] = max(mt[M_MAXE], e)
    mt[M_LAST_E] = e
    mt[M_LAST_E2] = e2


@njit_borrow
def _store_row(a: np.ndarray, i: int, v: np.ndarray) -> None:
    """a[i, :] = v, element by element."""
    for c in range(v.shape[0]):
        a[i, c] = v[c]


@njit_borrow
def _load_row(v: np.ndarray, a: np.ndarray, i: int) -> None:
    """v[:] = a[i, :], element by element."""
    for c in range(v.shape[0]):
        v[c] = a[i, c]


@njit_entry
def _run_range(
    i0: int, i1: int, k0_batch: int, k1_batch: int, n_total: int, dt: float, ctrl_every: int, save_every: int,
    run: tuple, outcome: tuple, model: tuple, sensing: tuple, logs: tuple, dist, rotors, step_fn, floor,
    plant, measurement, dist_fn, udist, events, scratch: tuple,
) -> None:
    """Advance vehicles i0 .. i1 - 1 from batch step k0_batch to k1_batch (one worker thread's
    share of ``run_batch``; arguments there) in ``scratch`` (:func:`make_scratch`, one per
    concurrent call), without reference counting: every array is borrowed, so one vehicle's
    advance costs no atomic counter updates.

    Each vehicle's rows are copied into the scratch arrays first and written back at the end,
    so the inner loop touches no row views of the batch arrays, and a call that advances many
    vehicles by one period allocates nothing per vehicle; rows the whole batch shares
    (parameters, gains, mixer) are loaded for the first vehicle only. An optional group that
    is None is pruned before compilation: a flight without disturbances, rotors, a controller
    step, the floor, the SO(3) plant or measurement noise and delay compiles none of their
    code; a kernel with a controller step flies only that step (``SOURCE_CONTROLLER``), and
    the other sources (a Python controller's wrench, a command) are the kernel's without one.

    One function, not a loop calling a per-vehicle one: numba optimizes and generates machine
    code for every compiled function with all its callees linked in, so a per-vehicle function
    would have the whole loop compiled twice, once inlined in the caller and once on its own.
    """
    x, rotor_speed, rotor_cmd, ucmd, cstate, aux, sat_flags, metrics, k_start = run
    status, reason, t_div, cancel = outcome
    plant_p, ctrl_p, gains, ref, bounds = model
    if sensing is not None:  # None: the controller's step is the only source (pruned below)
        ext, pending, meas_out, source = sensing
    exact = True  # the controller sees the state itself: no measurement group
    if measurement is not None:
        delay, meas_buf, noise_std, rng = measurement
        has_noise = _any_positive(noise_std)  # a bool, never a literal: one _measure
        exact = delay == 0 and not has_noise
        nb = delay + 1
    # y: state (12,); om, om_cmd: rotor speeds and their commands (rad/s); u_cmd: commanded
    # wrench [T (N), tau_B (N m)], u_rot: the wrench the rotors give; p, pn: plant and nominal
    # parameters; gains_i: the controller's gains row; sm: what the controller sees
    (p, pn, gains_i, y, om, u_cmd, om_cmd, cs, ax, mt, yt, om_t, ky, ya, k_om, om_a, d6, u_rot,
     sm, u_prev, r, dp, dws, Rs, M, Minv, aws, zs, zs_t, zs_a, k_zs, tg, uf, uw) = scratch
    dtc = dt * ctrl_every
    h2, h6 = 0.5 * dt, dt / 6.0  # RK4's half step and weight
    # on SO(3), the RK4 stages' Euler view is read only by what can disturb the vehicle (terms,
    # floor, a user's disturbance); without them the stages step zs alone, with no trig
    so3_view = dist is not None or floor is not None or dist_fn is not None
    first = True  # whether the scratch rows of shared parameters still need loading
    for i in range(i0, i1):
        if cancel[0] != 0:
            return
        if status[i] != STATUS_OK:
            continue
        # the vehicle's own clock: batch step k is its step k - k_start[i] (a row restarted
        # mid-batch); it stands still once that reaches n_total, as a one-vehicle flight ends
        k0, k1 = k0_batch - k_start[i], min(k1_batch - k_start[i], n_total)
        # private copies of the rows the batch shares, loaded once per call's share of vehicles
        # events change a vehicle's own copy of the plant's row: reloaded for every vehicle
        if first or plant_p.shape[0] > 1 or events is not None:
            _load_row(p, plant_p, i if plant_p.shape[0] > 1 else 0)
        if first or ctrl_p.shape[0] > 1:
            _load_row(pn, ctrl_p, i if ctrl_p.shape[0] > 1 else 0)
        if first or gains.shape[0] > 1:
            _load_row(gains_i, gains, i if gains.shape[0] > 1 else 0)
        rr = ref[i if ref.shape[0] > 1 else 0]
        # local state
        _load_row(y, x, i)
        _load_row(om, rotor_speed, i)
        _load_row(u_cmd, ucmd, i)
        _load_row(om_cmd, rotor_cmd, i)
        _load_row(cs, cstate, i)
        _load_row(ax, aux, i)
        _load_row(mt, metrics, i)
        sat = sat_flags[i]
        if plant is not None:
            _load_row(zs, plant[0], i)
        terms = False  # whether there are disturbance terms (a kernel with the group flies without)
        if dist is not None:
            kinds, offsets, dprm = dist
            terms = kinds.shape[0] > 0
            _load_row(dp, dprm, i if dprm.shape[0] > 1 else 0)
        lagged = False
        rotor_plant = False  # whether rotors stand between the commanded wrench and the plant
        if rotors is not None:
            mode, mixers, mixer_invs = rotors
            lagged = mode == MODE_ROTORS  # only then do the rotor speeds have dynamics
            rotor_plant = mode != MODE_IDEAL
            if first or mixers.shape[0] > 1 or events is not None:  # like the parameter rows: a shared mixer once
                q = i if mixers.shape[0] > 1 else 0
                for a in range(4):
                    for b in range(4):
                        M[a, b] = mixers[q, a, b]
                        Minv[a, b] = mixer_invs[q, a, b]
        ev_pending = 0  # events not fired yet: none, and the step loop checks nothing
        if events is not None:  # what fired in earlier calls, again, in the order it fired
            ev_trig, ev_set, ev_rotor, ev_t = events
            ev_pending = _replay_events(i, ev_set, ev_rotor, ev_t, p, M, rotors is not None)
        # of y, kept up to date: the plant, the check and the controller share it. Which of
        # the two forms (the same bits) a specialization compiles is decided by argument types
        # (numba prunes the other branch): the faster arrangement for each (_euler_trig_inlined)
        if step_fn is None or events is not None or dist_fn is not None:
            trig = _euler_trig_inlined(y)
        else:
            trig = _euler_trig(y)
        phase, j = k0 % ctrl_every, k0 // ctrl_every  # steps since control sample j (no division per step)
        k_end = k1  # where this call stops: k1, the step of divergence, or a pause for a command
        for k in range(k0, k1):
            if (k & CANCEL_EVERY) == 0 and cancel[0] != 0:  # Ctrl-C: stop here, the caller raises
                k_end = k
                break
            t = k * dt
            if events is not None and ev_pending > 0:  # before the control sample: the plant changes from t on
                ev_pending -= _fire_events(i, t, y, ev_trig, ev_set, ev_rotor, ev_t, p, M, rotors is not None)
            if measurement is not None:
                if delay > 0:
                    for c in range(12):
                        meas_buf[i, k % nb, c] = y[c]
            if phase == 0:
                for a in range(4):
                    for b in range(5):
                        r[a, b] = rr[j, a, b]
                for c in range(4):
                    u_prev[c] = u_cmd[c]
                if step_fn is not None:  # a family's or a user's step, through its pointer
                    if measurement is not None and not exact:
                        _measure(i, k, y, delay, meas_buf, noise_std, has_noise, rng, sm)
                    else:
                        for c in range(12):
                            sm[c] = y[c]
                    # the cos/sin of what it sees: the plant's when it sees the state
                    tr = _euler_trig(sm) if measurement is not None and not exact else trig
                    for c in range(6):
                        tg[c] = tr[c]
                    step_fn(t, sm, r, pn, gains_i, cs, u_cmd, ax, tg)
                # a Python controller's wrench, or a command: numba prunes a branch before typing
                # only on an argument that is None, not on one that is not (a step), so a call
                # with a step passes no sensing group
                if sensing is not None:
                    if source == SOURCE_EXTERNAL:
                        if pending[i] == 0:  # measure, hand it to the caller and wait for its command
                            if measurement is not None:
                                _measure(i, k, y, delay, meas_buf, noise_std, has_noise, rng, sm)
                            else:
                                for c in range(12):
                                    sm[c] = y[c]
                            for c in range(12):
                                meas_out[i, c] = sm[c]
                            pending[i] = 1
                            k_end = k
                            break
                        pending[i] = 0
                        for c in range(4):
                            u_cmd[c] = ext[i, c]
                        for c in range(AUX_SIZE):
                            ax[c] = 0.0
                    elif source != SOURCE_CONTROLLER:  # a command overrides the controller for this call
                        for c in range(AUX_SIZE):
                            ax[c] = 0.0
                        if source == SOURCE_COMMAND_WRENCH or not rotor_plant:
                            for c in range(4):
                                u_cmd[c] = ext[i, c]
                if not (math.isfinite(u_cmd[0]) and math.isfinite(u_cmd[1]) and math.isfinite(u_cmd[2])
                        and math.isfinite(u_cmd[3])):  # the controller's fault, not the plant's
                    status[i] = STATUS_DIVERGED
                    reason[i] = REASON_CONTROL
                    t_div[i] = t
                    k_end = k
                    break
                if rotors is not None:
                    if not rotor_plant:  # ideal actuators in this kernel: the wrench as commanded
                        for c in range(4):
                            u_rot[c] = u_cmd[c]
                    elif sensing is not None and source == SOURCE_COMMAND_ROTORS:
                        sat = 0
                        for c in range(4):
                            om_cmd[c] = min(max(ext[i, c], p[P_WMIN]), p[P_WMAX])
                            if om_cmd[c] != ext[i, c]:
                                sat = 1
                        _wrench_from_speeds(M, om_cmd, u_cmd)
                    else:
                        sat = _allocate(p, Minv, u_cmd, om_cmd, aws)
                    if rotor_plant and not lagged:
                        for c in range(4):
                            om[c] = om_cmd[c]
                _sample_metrics(mt, k, _position_error(y, rr, j), u_cmd, u_prev, ax[AUX_FLAGS], sat, dtc)
            if save_every > 0:
                if k % save_every == 0:
                    _log_sample(i, k // save_every, y, om, u_cmd, u_rot, ax, M, logs, rotors, plant, zs)
            z_before, vz_before = position_W(y)[2], velocity_W(y)[2]  # for the floor's touchdown check
            # classical RK4 with the wrench (or the rotor command) held over the step; one call
            # site of the (inlined) plant derivative, stage by stage. On SO(3) the stages step zs
            # and the disturbances read each stage's Euler view yt (so3_view).
            for c in range(12):  # ya starts as y: the first stage writes y + h/6 k1 (the same addition)
                yt[c] = y[c]
            if plant is not None:
                for c in range(13):
                    zs_t[c] = zs[c]
                    zs_a[c] = zs[c]
            if lagged:
                for c in range(4):
                    om_t[c] = om[c]
                    om_a[c] = om[c]
            # eq. (7)'s T / m of the wrench held over the step, once for the four stages
            t_over_m = u_cmd[0] / p[P_MASS] if rotors is None else 0.0
            for st in range(4):
                ts = t if st == 0 else (t + dt if st == 3 else t + h2)
                if st > 0:
                    if plant is not None:
                        if so3_view:
                            _euler_view_into(zs_t, yt, euler(y)[2])
                    else:
                        if step_fn is None or events is not None or dist_fn is not None:
                            trig = _euler_trig_inlined(yt)
                        else:
                            trig = _euler_trig(yt)
                if dist is not None:
                    if terms:  # else d6 stays zero, as the scratch has it
                        disturbance_into(kinds, offsets, dp, ts, yt, p, d6, dws, Rs)
                if floor is not None:
                    if not terms:
                        for c in range(6):
                            d6[c] = 0.0
                    _contact_into(yt, floor, d6)
                if rotors is not None:
                    if lagged:
                        _wrench_from_speeds(M, om_t, u_rot)
                        _motor_derivative(p, om_t, om_cmd, k_om)
                    elif rotor_plant:
                        _wrench_from_speeds(M, om_cmd, u_rot)
                if dist_fn is not None:  # the user's force and torque, on the wrench the plant receives
                    if not terms and floor is None:
                        for c in range(6):
                            d6[c] = 0.0
                    uprm, ustate = udist
                    for c in range(4):
                        uw[c] = u_cmd[c] if rotors is None else u_rot[c]
                    for c in range(6):
                        uf[c] = 0.0
                    dist_fn(ts, yt, uw, om_t if lagged else om, p, uprm[i if uprm.shape[0] > 1 else 0], ustate[i], uf)
                    add_wrench_into(uf, yt, p, d6)
                wgt = h6 if st == 0 or st == 3 else 2.0 * h6
                nxt = h2 if st < 2 else dt
                if plant is not None:
                    w_eta = _euler_channels_B(yt, d6) if so3_view else (0.0, 0.0, 0.0)
                    _so3_derivative_w_into(zs_t, u_cmd if rotors is None else u_rot, p, d6, w_eta, k_zs)
                    for c in range(13):
                        zs_a[c] += wgt * k_zs[c]
                        zs_t[c] = zs[c] + nxt * k_zs[c]
                else:
                    if rotors is None:
                        _derivative_held_into(yt, trig, t_over_m, u_cmd, p, d6, ky)
                    else:
                        _derivative_trig_into(yt, trig, u_rot, p, d6, ky)
                    for c in range(12):
                        ya[c] = (y[c] if st == 0 else ya[c]) + wgt * ky[c]
                        yt[c] = y[c] + nxt * ky[c]
                if lagged:
                    for c in range(4):
                        om_a[c] += wgt * k_om[c]
                        om_t[c] = om[c] + nxt * k_om[c]
            if plant is not None:
                for c in range(13):
                    zs[c] = zs_a[c]
                _normalize_quaternion(zs)
                _euler_view_into(zs, y, euler(y)[2])
            else:
                for c in range(12):
                    y[c] = ya[c]
            if lagged:
                for c in range(4):
                    om[c] = om_a[c]
            if step_fn is None or events is not None or dist_fn is not None:
                trig = _euler_trig_inlined(y)
            else:
                trig = _euler_trig(y)
            why = _divergence_reason(y, om, bounds, trig[0], trig[2])
            phase += 1
            if phase == ctrl_every:
                phase, j = 0, j + 1
            if why != REASON_NONE:
                status[i] = STATUS_DIVERGED
                reason[i] = why
                t_div[i] = (k + 1) * dt
                k_end = k + 1
                break
            if floor is not None:
                if z_before > floor[F_HEIGHT] and position_W(y)[2] <= floor[F_HEIGHT]:
                    if max(-vz_before, -velocity_W(y)[2]) > floor[F_CRASH]:
                        status[i] = STATUS_CRASHED
                        reason[i] = REASON_CRASH
                        t_div[i] = (k + 1) * dt
                        k_end = k + 1
                        break
        if k0 < k1 and k_end == n_total and status[i] == STATUS_OK:
            # the final state closes the error integral (the table's last row is t = n_total dt)
            last = (n_total - 1) // ctrl_every  # the last control sample
            _final_metrics(mt, _position_error(y, rr, rr.shape[0] - 1), (n_total - last * ctrl_every) * dt)
            if save_every > 0 and n_total % save_every == 0:
                _log_sample(i, n_total // save_every, y, om, u_cmd, u_rot, ax, M, logs, rotors, plant, zs)
        # element loops, not row assignment: a broadcasting setitem costs seconds of compile
        _store_row(x, i, y)
        _store_row(rotor_speed, i, om)
        _store_row(ucmd, i, u_cmd)
        _store_row(rotor_cmd, i, om_cmd)
        _store_row(cstate, i, cs)
        _store_row(aux, i, ax)
        _store_row(metrics, i, mt)
        sat_flags[i] = sat
        if plant is not None:
            _store_row(plant[0], i, zs)
        first = False


def make_scratch(run: tuple, model: tuple, dist: tuple | None) -> Scratch:
    """Every array one vehicle's advance works in (allocated in Python: no compiled allocator
    to compile): rows of parameters, gains and running state, RK4 stages, controller,
    disturbance and actuator scratch, the SO(3) stages. Reused vehicle after vehicle."""
    e = np.empty
    n_dist = 1 if dist is None else dist[2].shape[1]
    return Scratch(
        p=e(PACKED_SIZE), pn=e(PACKED_SIZE), gains=e(model[2].shape[1]),
        y=e(12), om=e(4), u_cmd=e(4), om_cmd=e(4),
        cs=e(run[4].shape[1]), ax=e(AUX_SIZE), mt=e(M_SIZE),
        yt=e(12), om_t=e(4), ky=e(12), ya=e(12), k_om=np.zeros(4), om_a=e(4),
        d6=np.zeros(6), u_rot=e(4),  # d6 zero: a flight without disturbances never writes it
        sm=e(12), u_prev=e(4), r=e((4, 5)),
        dp=e(n_dist), dws=e(DIST_SCRATCH), Rs=e((3, 3)),
        M=e((4, 4)), Minv=e((4, 4)), aws=e(ALLOC_SCRATCH),
        zs=e(Z_SIZE), zs_t=e(Z_SIZE), zs_a=e(Z_SIZE), k_zs=e(Z_SIZE),
        tg=e(6), uf=e(6), uw=e(4),
    )


_LOCAL = threading.local()  # one cached scratch per calling thread for the serial path


def _serial_scratch(run: tuple, model: tuple, dist: tuple | None) -> tuple:
    key = (run[4].shape[1], model[2].shape[1], 1 if dist is None else dist[2].shape[1])
    cache = getattr(_LOCAL, "scratch", None)
    if cache is None or cache[0] != key:
        cache = (key, make_scratch(run, model, dist))
        _LOCAL.scratch = cache
    cache[1].d6[:] = 0.0  # a flight with neither disturbances nor floor reads it as zero
    return cache[1]


_POOL: tuple[int, ThreadPoolExecutor] | None = None  # (pid that made it, pool)
CHUNKS_PER_THREAD = 8  # load balancing across threads (a chunk costs a few microseconds to start)
SERIAL_WORK = 4096  # vehicle-steps below which one thread is faster than the pool's hand-offs
# vehicle-steps below which one vehicle (nothing to share between threads) flies in the calling
# thread: a short wait before Ctrl-C is seen (one 10 s flight), for no hand-off
SERIAL_WORK_ONE = 2**20
CANCEL_EVERY = 4095  # the loop reads the cancel flag every CANCEL_EVERY + 1 steps (a mask)


def _threads() -> int:
    return max(1, int(numba.config.NUMBA_NUM_THREADS))


def runs_in_caller(work: int, n: int) -> bool:
    """Whether a call of ``work`` vehicle-steps over ``n`` vehicles runs in the calling thread
    (no hand-off to the pool): below SERIAL_WORK, or below SERIAL_WORK_ONE when only one
    thread would work (both kernels' rule)."""
    return work < SERIAL_WORK or (work < SERIAL_WORK_ONE and min(_threads(), n) == 1)


def pool(workers: int) -> ThreadPoolExecutor:
    """The worker threads of both kernels, at least ``workers`` of them. A pool inherited
    through fork has no threads in the child: a new one is made there."""
    global _POOL
    if _POOL is None or _POOL[0] != os.getpid() or _POOL[1]._max_workers < workers:
        _POOL = (os.getpid(), ThreadPoolExecutor(max_workers=max(workers, _threads()), thread_name_prefix="quadlaw"))
    return _POOL[1]


def run_in_pool(calls: list[tuple], workers: int, cancel: np.ndarray) -> None:
    """Run each call ``(fn, *args)`` in the worker pool and wait for all of them. On an error,
    or a Ctrl-C in the waiting thread, raise the cancel flag (the loops read it), wait for the
    calls already running to stop, lower the flag and re-raise the first error."""
    futures = [pool(workers).submit(*c) for c in calls]
    try:
        for f in futures:
            f.result()
    except BaseException:
        cancel[0] = 1
        for f in futures:
            f.cancel()
        for f in futures:
            if not f.cancelled():
                try:
                    f.result()
                except BaseException:  # noqa: BLE001 - the first error is the one raised
                    pass
        cancel[0] = 0
        raise


def run_batch(
    k0: int, k1: int, n_total: int, dt: float, ctrl_every: int, save_every: int,
    run: tuple, outcome: tuple, model: tuple, sensing: tuple, logs: tuple,
    dist: tuple | None = None, rotors: tuple | None = None,
    step_fn: object | None = None, floor: np.ndarray | None = None, plant: tuple | None = None,
    measurement: tuple | None = None, dist_fn: object | None = None, udist: tuple | None = None,
    events: tuple | None = None, work: int | None = None, entry: object | None = None,
) -> None:
    """Advance every running vehicle from step k0 to k1 (time k dt); see the module docstring.

    Groups of arrays (N vehicles):

    * run: per-vehicle running state, updated in place: x (N, 12), rotor_speed, rotor_cmd,
      ucmd (N, 4), cstate (N, C), aux (N, AUX_SIZE), sat_flags (N,) int64, metrics (N, M_SIZE),
      k_start (N,) int64: the batch step at which each vehicle's own clock reads 0 (its time,
      reference sample, disturbances and end are at step k - k_start; 0 but for restarted rows);
    * outcome: status, reason (N,) int64, t_div (N,) float and cancel (1,) int64 (non-zero:
      stop as soon as possible; set by ``run_batch`` itself on KeyboardInterrupt);
    * model: plant_p, ctrl_p (N or 1, PACKED_SIZE), gains (N or 1, G), ref (N or 1, K + 1,
      4, 5) at the K control samples and, last, at t = n_total dt; bounds (4,);
    * sensing: where the command comes from when it is not the controller's step: ext (N, 4)
      the external wrench or command, pending (N,) int64 (1: measured, waiting for ext),
      meas_out (N, 12) the measurement handed out, source (SOURCE_EXTERNAL or a
      SOURCE_COMMAND_*); None exactly when step_fn is given (SOURCE_CONTROLLER), so that the
      controller's kernel compiles no other source;
    * logs: (log_x, log_ucmd, log_uapp, log_w, log_aux), each (N, n_save, ...), written every
      save_every steps (save_every = 0: none).

    Optional groups, None when not used (then compiled out):

    * dist: (kinds, offsets, prm (N or 1, L)) of :mod:`quadlaw.disturbances._kernel` (no terms:
      a flight under the rotor plant without disturbances passes it so; ``Simulation``);
    * rotors: (MODE_ROTORS or MODE_ROTORS_INSTANT, mixers, their inverses (P, 4, 4)) of
      :func:`rotor_group` (None: ideal actuators), or MODE_IDEAL (ideal actuators in the
      kernel that has the group: a flight with disturbances passes it so);
    * step_fn: the controller's compiled step as a function pointer (a family's
      ``step_function()`` or a user's, :mod:`quadlaw.control.step`); None: no controller
      (a Python controller's or a command's wrench through ``ext``; a command overriding a
      compiled controller passes None too: the controller's kernel compiles only its step);
    * floor: the ground plane (``options.Floor.packed``, F_* offsets);
    * plant: the SO(3) plant (:mod:`quadlaw.plant.so3`): (zs (N, 13) its states, log_q (N, S, 4)
      and log_w (N, S, 3), the logged quaternions and body rates); None: the Euler plant;
    * measurement: what the controller sees when it is not the state: (delay in steps,
      meas_buf (N, delay + 1, 12), noise_std (12,), the noise generators' counters (N,)
      uint64); None: no delay and no noise (the controller sees the state itself).
    * dist_fn, udist: a user's disturbance (:mod:`quadlaw.disturbances.user`) as a function
      pointer, and (prm (N or 1, P), dstate (N, S)) its parameter rows and own state; called
      at every RK4 stage after the built-in terms and the floor, its force and torque added
      to their channel accelerations (None: none, compiled out).
    * events: (trig (E, 3) [EV_* kind, state index, value], set (N or 1, E, PACKED_SIZE) the
      plant parameters each event sets (NaN: unchanged), rotor (E, 4) each rotor's thrust
      scale (1: unchanged; the plant's mixer column, not the allocation's), t (N, E) s each
      vehicle's firing times, NaN until fired, written here): checked at the start of every
      step, before the control sample (:mod:`quadlaw.sim.events`).

    ``entry``: :func:`compiled_entry` for these argument types (skips numba's dispatch, whose type
    matching grows with the argument count; the Python-controller path calls once a period).
    ``work``: vehicle-steps this call will run (default N (k1 - k0)); below SERIAL_WORK (or
    SERIAL_WORK_ONE when only one thread would work) the call runs in the calling thread.
    Otherwise the vehicles are split into contiguous chunks,
    CHUNKS_PER_THREAD per worker thread (``NUMBA_NUM_THREADS``), which the threads take in
    turn, so that a thread whose vehicles diverged early takes more of the rest. The compiled
    code releases the GIL, and vehicles never interact, so the result does not depend on the
    number of threads or chunks.
    """
    if (step_fn is None) == (sensing is None):
        raise ValueError("run_batch: a step_fn goes with sensing None (the step is the only source), and only it")
    n = run[0].shape[0]
    workers = min(_threads(), n)
    args = KernelArgs(k0, k1, n_total, dt, ctrl_every, save_every, run, outcome, model, sensing, logs, dist, rotors,
                      step_fn, floor, plant, measurement, dist_fn, udist, events)
    if work is None:
        work = n * (k1 - k0)
    serial = runs_in_caller(work, n)
    scratch = _serial_scratch(run, model, dist) if serial else make_scratch(run, model, dist)
    if entry is None:
        entry = _entry(args, scratch, n)
    if serial:
        entry(0, n, *args, scratch)
        return
    # Longer work runs off the main thread, even for one vehicle, so that Ctrl-C reaches the
    # main thread at once: it raises the cancel flag, which the loop reads between vehicles and
    # every CANCEL_EVERY + 1 steps, waits for the threads to stop and re-raises.
    chunks = min(n, workers * CHUNKS_PER_THREAD)
    edges = [n * c // chunks for c in range(chunks + 1)]
    scratches = [scratch] + [make_scratch(run, model, dist) for _ in range(chunks - 1)]  # one per concurrent chunk
    run_in_pool([(entry, edges[c], edges[c + 1], *args, scratches[c]) for c in range(chunks)], workers, outcome.cancel)


_ENTRIES: dict = {}  # fingerprint of _run_range's argument types -> its compiled entry point


def _entry(args: KernelArgs, scratch: Scratch, n: int) -> object:
    """The compiled ``_run_range`` for these arguments' types, compiled (announced) or loaded
    first if need be, remembered by the arguments' fingerprint: a warm call costs a few
    microseconds, not numba's dispatch (a controller step's pointer is an argument numba
    cannot fingerprint, so its dispatcher would type every argument on every call)."""
    full = (0, n, *args, scratch)
    key = fingerprint(_run_range, full)
    found = _ENTRIES.get(key) if key is not None else None
    if found is not None:
        return found
    step_fn, dist_fn = args.step_fn, args.dist_fn
    what = kernel_variant(args.dist, args.rotors, step_fn, args.floor, args.plant, args.measurement, dist_fn,
                          args.events)
    if dist_fn is not None and hasattr(dist_fn, "prepare"):
        dist_fn.prepare()
    if step_fn is not None and hasattr(step_fn, "prepare"):
        # the controller's step compiles (or loads) on its own, announced; on an empty cache
        # with an idle core, in a worker process while the kernel compiles here
        if not compile_first(step_fn, _run_range, full, what):
            step_fn.prepare()
    ensure_compiled(_run_range, full, what)
    found = compiled_entry(*args) or _run_range  # plain Python under NUMBA_DISABLE_JIT
    if key is not None and found is not _run_range:
        _ENTRIES[key] = found
    return found


class PreparedCall(NamedTuple):
    """A ``run_batch`` call whose arguments, but its step range, are fixed: the calls one
    Simulation makes period after period (a step a period, the Python path, commands;
    :func:`run_prepared`)."""

    entry: Any
    """The compiled ``_run_range`` for these arguments' types (``_entry``; plain Python under
    ``NUMBA_DISABLE_JIT``)."""
    args: KernelArgs
    """``run_batch``'s arguments; k0 and k1 are replaced at each call."""
    scratch: Scratch
    """A scratch of this call's own, for its serial calls: no other flight writes its d6."""


def prepare(args: KernelArgs) -> PreparedCall:
    """The prepared form of run_batch's call ``args``, whose types a call of :func:`run_batch`
    has compiled (or loaded) before: its entry point found by their fingerprint."""
    scratch = make_scratch(args.run, args.model, args.dist)
    return PreparedCall(_entry(args, scratch, args.run.x.shape[0]), args, scratch)


def run_prepared(call: PreparedCall, k0: int, k1: int, work: int) -> None:
    """``run_batch`` of ``call``'s arguments from step k0 to k1 (``work`` vehicle-steps): in the
    calling thread as run_batch's thresholds say, with no type lookup and no argument records
    built; through run_batch otherwise (its threads)."""
    args = call.args
    n = args.run.x.shape[0]
    if runs_in_caller(work, n):
        call.entry(0, n, k0, k1, *args[2:], call.scratch)
    else:
        run_batch(k0, k1, *args[2:], work=work, entry=call.entry)


def rotor_group(mode: int, plant_p: np.ndarray) -> Rotors:
    """The rotors group for ``run_batch``: the mode and each plant row's mixer and inverse
    (under MODE_IDEAL, which uses neither, one row of zeros: nothing to compute or compile)."""
    if mode == MODE_IDEAL:
        return Rotors(mode, np.zeros((1, 4, 4)), np.zeros((1, 4, 4)))
    mixers = np.empty((plant_p.shape[0], 4, 4))
    inverses = np.empty_like(mixers)
    for q in range(plant_p.shape[0]):
        _mixer_into(plant_p[q], mixers[q])
        _inverse4_into(mixers[q], inverses[q])
    return Rotors(mode, mixers, inverses)


@njit_hot
def _log_sample(
    i: int, j: int, y: np.ndarray, om: np.ndarray, u_cmd: np.ndarray, u_rot: np.ndarray, ax: np.ndarray,
    M: np.ndarray, logs: tuple, rotors, plant, zs: np.ndarray,
) -> None:
    """Log row j of vehicle i: the applied wrench is the rotors' (from their speeds om, written
    to u_rot) under the rotor plant, the commanded one otherwise; on SO(3) also the attitude."""
    if rotors is not None and rotors[0] != MODE_IDEAL:
        _wrench_from_speeds(M, om, u_rot)
        _log(i, j, y, om, u_cmd, u_rot, ax, logs)
    else:
        _log(i, j, y, om, u_cmd, u_cmd, ax, logs)
    if plant is not None:
        _log_so3(i, j, zs, plant)


@njit_borrow
def _log_so3(i: int, j: int, zs: np.ndarray, plant: tuple) -> None:
    """Log row j of vehicle i on SO(3): the quaternion q_WB and the body rates w_B."""
    log_q, log_w = plant[1], plant[2]
    for c in range(4):
        log_q[i, j, c] = zs[Z_QUATERNION + c]
    for c in range(3):
        log_w[i, j, c] = zs[Z_BODY_RATE + c]


def compiled_entry(*args: object) -> object | None:
    """The compiled ``_run_range`` for ``(i0, i1, *args of run_batch, scratch)``'s types, or
    None (not compiled yet, or numba disabled)."""
    try:
        call = KernelArgs(*args)
        types = tuple(_run_range.typeof_pyval(a) for a in (0, 0, *args, make_scratch(call.run, call.model, call.dist)))
        return _run_range.overloads[types].entry_point
    except (AttributeError, KeyError):
        return None


@njit_hot
def _log(
    i: int, j: int, y: np.ndarray, rotor_speed: np.ndarray, ucmd: np.ndarray, uapp: np.ndarray,
    aux: np.ndarray, logs: tuple,
) -> None:
    """Write log row j of vehicle i: state, commanded and applied wrench, rotor speeds, aux."""
    log_x, log_ucmd, log_uapp, log_w, log_aux = logs
    for c in range(12):
        log_x[i, j, c] = y[c]
    for c in range(4):
        log_ucmd[i, j, c] = ucmd[c]
        log_uapp[i, j, c] = uapp[c]
        log_w[i, j, c] = rotor_speed[c]
    for c in range(aux.shape[0]):
        log_aux[i, j, c] = aux[c]
