"""The SO(3) plant on the struct-of-arrays kernel (quadlaw.sim.vector.so3_plant) against the
scalar kernel's SO(3) plant, the reference: agreement to 1e-9 m and to the bit (the state log,
the quaternions and body rates, statuses, reasons, times, metrics) on the step, the circle and
fig. 7; a vehicle's bits alone (the scalar kernel) and in batches of 3, 8 and 9 at 1 and 2
threads; divergence and a controller's fault as on the scalar kernel; its RK4 stage and its
Euler view vectorized."""

from __future__ import annotations

import numba
import numpy as np
import pytest
from test_vector_kernel import CIRCLE, FIG7, STEP, _arrays, _same  # the Euler plant's flights, compared alike
from test_vector_kernel import _fly as _fly_euler

import quadlaw
from quadlaw.disturbances import SinusoidDelta, StateSineDelta
from quadlaw.plant.so3 import euler_state, so3_state
from quadlaw.sim import _kernel as K
from quadlaw.sim.vector import kernel as VK
from quadlaw.sim.vector import probes, routing, so3_plant
from quadlaw.sim.vector.block import F_ALIVE, F_TRIG, F_Y, F_Z, F_ZA, new_block


def _fly(monkeypatch, vector: bool, *args, **kwargs):
    """simulate(*args, plant="so3", **kwargs) on the vector kernel (vector) or the scalar one,
    checking which flew it."""
    return _fly_euler(monkeypatch, vector, *args, plant="so3", **kwargs)


def _x0(n: int, seed: int = 26) -> np.ndarray:
    """n vehicles near the circle's start, tilted and turning: every part of the view is exercised."""
    rng = np.random.default_rng(seed)
    x0 = np.zeros((n, 12))
    x0[:, :3] = rng.uniform(-0.5, 0.5, (n, 3)) + (1.0, 0.0, 0.0)
    x0[:, 3:6] = rng.uniform(-0.3, 0.3, (n, 3))
    x0[:, 9:12] = rng.uniform(-1.0, 1.0, (n, 3))
    return x0


@pytest.mark.parametrize("controller,preset,reference,disturbance,duration", [
    ("se3", "crazyflie", STEP, None, 4.0), ("se3", "paper", CIRCLE, None, 5.0),
    ("se3", "paper", FIG7, StateSineDelta(), 10.0),
    ("fl-pd", "paper", STEP, None, 4.0), ("fl-pd", "crazyflie", CIRCLE, None, 5.0),
    ("fl-pd", "paper", FIG7, StateSineDelta(), 10.0),
    ("pid", "paper", STEP, None, 4.0), ("pid", "crazyflie", CIRCLE, None, 5.0),
    ("fl-smc", "paper", FIG7, StateSineDelta(), 10.0),
    # Euler-channel terms (R_omega delta_eta from each stage's view) and a sine of the yaw rate
    ("fl-pd", "paper", CIRCLE, [SinusoidDelta(channel="phi", amplitude=0.5, t_on=0.5),
                                StateSineDelta(channel="theta", variable="psid", amplitude=0.3)], 3.0),
])
def test_agrees_with_the_scalar_so3_plant_to_the_bit(monkeypatch, controller, preset, reference, disturbance, duration):
    params = quadlaw.preset(preset)
    x0 = _x0(9)
    kw = dict(duration=duration, initial_state=x0, save_every=5)
    scalar = _fly(monkeypatch, False, params, controller, reference, disturbance, **kw)
    vector = _fly(monkeypatch, True, params, controller, reference, disturbance, **kw)
    assert np.all(vector.success) and vector.quaternion is not None
    a, b = _arrays(scalar), _arrays(vector)
    assert a.keys() == b.keys() and {"quaternion", "body_rate"} <= a.keys()
    assert np.max(np.abs(a["state"][..., :3] - b["state"][..., :3])) < 1e-9  # m, the whole log
    for name, x in a.items():
        if x.dtype.kind == "f":
            np.testing.assert_allclose(b[name], x, rtol=1e-9, atol=1e-9, equal_nan=True, err_msg=name)
        else:
            assert np.array_equal(b[name], x), name
    assert scalar.summary() == vector.summary()
    # both kernels do the same operations (plant/so3.euler_view, the lanes' trig): the same bits
    assert [k for k in a if not _same(a[k], b[k])] == []
    # the logged attitude is the quaternion whose Euler view is the logged state
    view = euler_state(np.concatenate([b["state"][..., :3], b["quaternion"], b["state"][..., 6:9], b["body_rate"]], -1))
    np.testing.assert_allclose(view[..., 3:5], b["state"][..., 3:5], atol=1e-12)


def test_divergence_and_the_controller_s_fault_as_on_the_scalar_kernel(monkeypatch):
    """Tipped and spinning vehicles pass the tilt bound, one passes the speed bound, one's
    wrench is not finite at t = 0 (Reason.CONTROL); the rest fly: the same statuses, reasons,
    times and bits (a stopped lane keeps its state, quaternion and log)."""
    n = 19
    x0 = np.zeros((n, 12))
    x0[:, 0] = 1.0
    x0[::3, 3], x0[::3, 9] = np.radians(84.0), 20.0
    x0[1::5, 6] = 50.0 - 1e-7
    x0[:, 2] = np.linspace(0.0, 0.3, n)
    x0[4, 10] = x0[4, 11] = 1e160  # rad/s: se3's gyroscopic term overflows
    params = quadlaw.preset("crazyflie")
    scalar = _fly(monkeypatch, False, params, "se3", CIRCLE, duration=1.0, initial_state=x0)
    vector = _fly(monkeypatch, True, params, "se3", CIRCLE, duration=1.0, initial_state=x0)
    reasons = set(np.asarray(scalar.reason).tolist())
    assert {quadlaw.Reason.TILT, quadlaw.Reason.SPEED, quadlaw.Reason.CONTROL} <= reasons
    assert not np.all(scalar.diverged)
    assert np.array_equal(scalar.status, vector.status) and np.array_equal(scalar.reason, vector.reason)
    assert np.array_equal(scalar.t_diverged, vector.t_diverged, equal_nan=True)
    assert scalar.message == vector.message
    a, b = _arrays(scalar), _arrays(vector)
    assert [k for k in a if not _same(a[k], b[k])] == []


def test_a_vehicle_has_its_bits_alone_and_in_batches_of_3_8_9_at_1_and_2_threads(monkeypatch):
    """N = 1 flies on the scalar kernel, N = 3, 8, 9 on the vector kernel (a padded block, a
    full one, one and a lane): the first and the last vehicle's state log, quaternions and body
    rates are the same bits everywhere, at 1 and 2 threads, chunked over the threads."""
    monkeypatch.setattr(K, "SERIAL_WORK", 0)  # chunks over threads even for these short flights
    monkeypatch.setattr(K, "SERIAL_WORK_ONE", 0)
    monkeypatch.setattr(routing, "ENABLED", True)
    x0 = _x0(9, seed=3)
    params = quadlaw.preset("crazyflie")
    runs = {}
    for threads in (1, 2):
        monkeypatch.setattr(numba.config, "NUMBA_NUM_THREADS", threads)
        monkeypatch.setattr(K, "_POOL", None)
        try:
            for n in (1, 3, 8, 9):
                r = quadlaw.simulate(params, "fl-pd", CIRCLE, duration=0.5, initial_state=x0[:n], plant="so3")
                runs[threads, n] = (r.state, r.quaternion, r.body_rate)
            alone = quadlaw.simulate(params, "fl-pd", CIRCLE, duration=0.5, initial_state=x0[-1:], plant="so3")
            runs[threads, "last"] = (alone.state, alone.quaternion, alone.body_rate)
        finally:
            if K._POOL is not None:
                K._POOL[1].shutdown(wait=True)
    first = runs[1, 1]
    assert np.all(np.isfinite(first[0])) and np.ptp(first[0][0, :, 3]) > 0.1  # it flew, and rolled
    for key, arrays in runs.items():
        if key[1] == "last":
            for got, ref in zip(arrays, runs[1, 9]):
                assert np.array_equal(got[0], ref[8]), key
            continue
        n = key[1]
        for got, ref, ref9 in zip(arrays, first, runs[1, 9]):
            assert np.array_equal(got[0], ref[0]), key
            assert np.array_equal(got[n - 1], ref9[n - 1]), key


def test_stepping_in_chunks_gives_the_bits_of_one_call(monkeypatch):
    monkeypatch.setattr(routing, "ENABLED", True)
    params = quadlaw.preset("crazyflie")
    x0 = _x0(11)
    one = quadlaw.simulate(params, "se3", CIRCLE, duration=0.5, initial_state=x0, plant="so3")
    sim = quadlaw.Simulation(params, "se3", CIRCLE, duration=0.5, initial_state=x0, plant="so3")
    while not sim.done:
        sim.step(7)
    a, b = _arrays(one), _arrays(sim.result())
    assert [k for k in a if not _same(a[k], b[k])] == []
    assert np.array_equal(sim.so3_state[:, 3:7], one.quaternion[:, -1])


def test_the_so3_stages_stay_vectorized():
    register, lanes = probes.vector_width()
    if lanes < 4:
        pytest.skip("no 256-bit vector unit on this CPU")
    # the stage about 143 zmm instructions on 8 lanes, the end of the step (renormalisation and
    # the view's arguments, then the Euler view: asin, 2 atan2, 3 sincos, the blends of a
    # stopped lane) about 400, by the first ranges about 250, a stage's view about 320, the
    # whole step as the kernel calls it (T/m, the stages, both ends and the monitor) about 950;
    # the same counts on ymm (a lane loop is one vector body, run 2 or 4 times over a block);
    # scalar code would show hundreds of ...sd instead
    for name, least in (("so3: rk4 stage", 110), ("so3: end of step (normalise, Euler view)", 300),
                        ("so3: end of step, first ranges", 190),
                        ("so3: the stage's Euler view", 240), ("so3: rk4 step (kernel: T/m, 4 stages, end, monitor)", 700)):
        ops = probes.count_ops(probes.assembly(name))
        wide = ops[register]
        assert wide >= least, (name, ops)
        assert ops["scalar"] <= wide // 20, (name, ops)


@numba.njit(error_model="numpy", _nrt=False, cache=False)
def _both_ends(w, wf, flags) -> None:
    """The end of a step on block w by the full forms and on its copy wf by the first-range
    forms; flags[l] = end_arguments' verdict on lane l."""
    for l in range(so3_plant.L):
        flags[l] = so3_plant.end_arguments(w, l)
        so3_plant.end_arguments(wf, l)
    for l in range(so3_plant.L):
        so3_plant.end(w, l)
        so3_plant.end_first_ranges(wf, l)


def test_the_end_s_first_ranges_give_the_full_forms_bits_wherever_the_lane_is_in_them():
    """Attitudes on both sides of every first-range bound (|R21| about 0.5, the atan2 quotients
    about 7/16 with either sign of their denominators, yaw and the previous yaw about
    YAW_FIRST_RANGE and pi), quaternions off the unit sphere by rounding-size amounts, stopped
    lanes: on every flying lane end_arguments counts in, end_first_ranges gives end's bits
    (z, y, trig); both verdicts occur."""
    rng = np.random.default_rng(7)
    L = so3_plant.L
    m = 4000  # blocks
    n = m * L
    angles = np.column_stack([rng.uniform(-0.65, 0.65, n), rng.uniform(-0.55, 0.55, n), rng.uniform(-0.55, 0.55, n)])
    flip = rng.random(n) < 0.1  # theta or psi beyond pi/2: a negative denominator
    angles[flip, 1] += np.pi
    flip = rng.random(n) < 0.1
    angles[flip, 2] -= np.pi
    y = np.zeros((n, 12))
    y[:, 3:6] = angles
    z = so3_state(y)
    z[:, 3:7] *= 1.0 + rng.uniform(-1e-12, 1e-12, (n, 1))
    z[:, 10:13] = rng.uniform(-3.0, 3.0, (n, 3))
    psi_prev = angles[:, 2] + rng.uniform(-3.2, 3.2, n)  # the unwrap's floor 0, -1 or 1
    alive = rng.random(n) > 0.05
    counted = 0
    wrong = []
    for b in range(m):
        w = new_block()
        s = slice(b * L, (b + 1) * L)
        for c in range(13):
            w[(F_ZA + c) * L:(F_ZA + c + 1) * L] = z[s, c]
        w[(F_Y + 5) * L:(F_Y + 6) * L] = psi_prev[s]
        w[F_ALIVE * L:(F_ALIVE + 1) * L] = alive[s]
        wf, flags = w.copy(), np.zeros(L, dtype=np.int64)
        _both_ends(w, wf, flags)
        for l in np.flatnonzero((flags == 1) & alive[s]):
            counted += 1
            for f, size in ((F_Z, 13), (F_Y, 12), (F_TRIG, 6)):
                if w[f * L + l:(f + size) * L:L].tobytes() != wf[f * L + l:(f + size) * L:L].tobytes():
                    wrong.append((b, l, f))
    assert wrong == []
    assert 0.2 * n < counted < 0.8 * n  # both verdicts, many times each
