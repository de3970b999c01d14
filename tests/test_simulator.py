"""The batched simulator: batches equal single runs, compiled equals uncompiled, divergence is
data, determinism, logging choices, files and argument errors."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import quadlaw
from quadlaw import metrics as qmetrics
from quadlaw.control.evaluate import controller_output
from quadlaw.disturbances import SinusoidDelta, StateSineDelta
from quadlaw.references import Circle, Hover, Step

ROOT = Path(__file__).resolve().parents[1]


def test_batch_equals_loop_of_single_runs(paper):
    rng = np.random.default_rng(1)
    n = 6
    x0 = np.zeros((n, 12))
    x0[:, 0:3] = rng.normal(scale=0.3, size=(n, 3))
    plants = [paper.scaled(mass=f, inertia=f) for f in rng.uniform(0.8, 1.2, n)]
    refs = [Step(end=tuple(rng.normal(size=3))) for _ in range(n)]
    dist = [StateSineDelta(), SinusoidDelta(channel="x", amplitude=0.3)]
    kw = dict(duration=2.0, nominal=paper, disturbance=dist, save_every=5)
    batch = quadlaw.simulate(plants, "fl-backstepping", refs, initial_state=x0, **kw)
    for i in range(n):
        one = quadlaw.simulate(plants[i], "fl-backstepping", refs[i], initial_state=x0[i], **kw)
        assert np.allclose(batch.state[i], one.state[0], rtol=0, atol=1e-12)
        assert np.allclose(batch.wrench_cmd[i], one.wrench_cmd[0], rtol=0, atol=1e-12)
        for k in batch.metrics:
            assert np.allclose(batch.metrics[k][i], one.metrics[k][0], atol=1e-12)


def test_same_seed_same_bits_and_noise_uses_seed(paper):
    meas = quadlaw.Measurement(position_std=0.01, angle_std=0.002)
    kw = dict(duration=1.0, measurement=meas, save_every=0, n_vehicles=4)
    a = quadlaw.simulate(paper, "fl-pd", Hover(), seed=7, **kw)
    b = quadlaw.simulate(paper, "fl-pd", Hover(), seed=7, **kw)
    c = quadlaw.simulate(paper, "fl-pd", Hover(), seed=8, **kw)
    assert np.array_equal(a.final_state, b.final_state)
    assert not np.array_equal(a.final_state, c.final_state)
    assert len({tuple(row) for row in a.final_state.round(12)}) == 4  # vehicles get their own noise
    # one vehicle replayed alone from its recorded seed gives the same bits
    one = quadlaw.simulate(paper, "fl-pd", Hover(), seed=[a.seed_sequence(2)], duration=1.0,
                           measurement=meas, save_every=0)
    assert np.array_equal(one.final_state[0], a.final_state[2])


def test_divergence_is_reported_and_the_batch_goes_on(paper):
    x0 = np.zeros((3, 12))
    x0[1, 3] = np.radians(80.0)  # rolled hard, spinning fast: no controller recovers this
    x0[1, 9] = 30.0
    res = quadlaw.simulate(paper, "fl-pd", Hover(), duration=2.0, initial_state=x0)
    assert list(res.status) == ["ok", "diverged", "ok"]
    assert res.message[1].startswith("diverged at t = ")
    assert "because" in res.message[1]
    assert 0 < res.t_diverged[1] < 0.5
    assert np.isnan(res.t_diverged[0])
    assert np.all(np.isfinite(res.final_state))
    k = int(res.t_diverged[1] / 1e-3)
    assert np.all(np.isnan(res.state[1, k + 2 :]))
    assert np.all(np.isfinite(res.state[0]))
    assert "1 diverged" in res.summary()


@pytest.mark.parametrize(
    "bounds, word",
    [
        (quadlaw.DivergenceBounds(distance=0.5), "distance"),
        (quadlaw.DivergenceBounds(speed=0.2), "speed"),
        (quadlaw.DivergenceBounds(tilt_deg=5.0), "tilt"),
    ],
)
def test_each_bound_is_configurable(paper, bounds, word):
    res = quadlaw.simulate(paper, "fl-pd", Step(end=(2, 0, 0)), duration=3.0, bounds=bounds, save_every=0)
    assert res.status[0] == "diverged" and word in res.message[0]


def test_singularity_bound(paper, constant_wrench):
    s0 = np.zeros(12)
    s0[2], s0[9] = 10.0, 3.0  # rolling at 3 rad/s towards phi = 90 deg, open loop
    res = quadlaw.simulate(paper, constant_wrench([paper.hover_thrust, 0, 0, 0]), Hover(), duration=1.0,
                           initial_state=s0, bounds=quadlaw.DivergenceBounds(tilt_deg=180.0))
    assert "Euler singularity" in res.message[0]
    assert res.t_diverged[0] == pytest.approx(np.arccos(0.05) / 3.0, abs=2e-3)


def test_control_rate_is_a_zero_order_hold(paper):
    res = quadlaw.simulate(paper, "fl-pd", Circle(), duration=1.0, control_rate=100.0)
    u = res.wrench_cmd[0, :, 0]
    steps = np.flatnonzero(np.diff(u) != 0) + 1
    assert np.all(steps % 10 == 0)  # the command changes only at control samples
    assert len(steps) >= 90
    with pytest.raises(quadlaw.ParameterError, match="control_rate"):
        quadlaw.simulate(paper, "fl-pd", Circle(), duration=1.0, control_rate=300.0)


@pytest.mark.parametrize("name", ["fl-pd", "fl-backstepping", "se3"])  # no controller state
@pytest.mark.parametrize("delay_steps", [0, 3])
def test_the_controller_sees_the_measured_state(paper, name, delay_steps):
    """Each logged command is the controller's output for the state it was given: the true
    state (whose sin/cos the loop shares with the plant) or the one delay_steps earlier."""
    ctrl = quadlaw.make_controller(name)
    res = quadlaw.simulate(paper, ctrl, Circle(), duration=0.3, save_every=1,
                           measurement=quadlaw.Measurement(delay=delay_steps * 1e-3))
    for k in (0, 1, 5, 57, 150, 299):
        seen = res.state[0, max(k - delay_steps, 0)]
        u, _ = controller_output(ctrl, paper, seen, res.reference[k])
        assert np.allclose(res.wrench_cmd[0, k], u, rtol=1e-13, atol=1e-13), k


@pytest.mark.parametrize("actuators", ["ideal", "rotors"])
def test_a_null_disturbance_changes_nothing(paper, actuators):
    """The loop with the disturbance group (compiled separately) and without it fly alike."""
    kw = dict(duration=1.0, save_every=10, actuators=actuators)
    plain = quadlaw.simulate(paper, "fl-pd", Circle(), **kw)
    nulled = quadlaw.simulate(paper, "fl-pd", Circle(), SinusoidDelta(amplitude=0.0), **kw)
    assert np.array_equal(plain.state, nulled.state)
    assert np.array_equal(plain.wrench_applied, nulled.wrench_applied)


def test_logging_choices(paper):
    full = quadlaw.simulate(paper, "fl-pd", Circle(), duration=1.0, save_every=1)
    thin = quadlaw.simulate(paper, "fl-pd", Circle(), duration=1.0, save_every=10)
    none = quadlaw.simulate(paper, "fl-pd", Circle(), duration=1.0, save_every=0)
    assert full.state.shape == (1, 1001, 12) and thin.state.shape == (1, 101, 12)
    assert np.array_equal(thin.state[0], full.state[0, ::10])
    assert none.state is None and none.t.size == 0
    assert np.array_equal(none.final_state, full.final_state)
    assert np.array_equal(full.state[0, -1], full.final_state[0])
    assert none.metrics["rmse"][0] == full.metrics["rmse"][0]


@pytest.mark.parametrize("control_rate", [None, 100.0])
def test_running_metrics_match_the_logged_series(paper, control_rate):
    """One RMSE definition: the kernel's running sums equal quadlaw.metrics (trapezoid) on a
    log taken at the control samples."""
    save = 1 if control_rate is None else 10
    res = quadlaw.simulate(paper, "fl-pd", Step(end=(1, 0, 0)), duration=3.0, control_rate=control_rate,
                           save_every=save)
    err = res.position_error(0)
    e = np.linalg.norm(err, axis=1)
    assert res.metrics["rmse"][0] == pytest.approx(qmetrics.rmse(res.t, err), rel=1e-12)
    assert res.metrics["iae"][0] == pytest.approx(qmetrics.iae(res.t, err), rel=1e-12)
    assert res.metrics["final_error"][0] == pytest.approx(e[-1], rel=1e-12)
    assert res.metrics["max_error"][0] == pytest.approx(e.max(), rel=1e-12)
    tv = np.abs(np.diff(res.wrench_cmd[0, :-1, 0])).sum() / 3.0
    assert res.metrics["chattering_T"][0] == pytest.approx(tv, rel=1e-9)


def test_save_load_and_pandas(paper, tmp_path):
    res = quadlaw.simulate(paper, "pid", Step(end=(1, 0, 0)), duration=1.0, actuators="rotors",
                           n_vehicles=2, save_every=50)
    path = res.save(tmp_path / "run")
    assert path.suffix == ".npz" and not list(tmp_path.glob("*.tmp*"))
    back = quadlaw.SimResult.load(path)
    for name in ("t", "state", "wrench_cmd", "wrench_applied", "rotor_speed", "final_state"):
        assert np.array_equal(getattr(back, name), getattr(res, name))
    assert back.message == res.message and back.config["controller"] == "pid"
    df = res.to_pandas()
    assert len(df) == 2 * res.t.size
    assert {"vehicle", "t", "x", "psid", "T_cmd", "tau_psi_applied", "omega1", "x_ref"} <= set(df.columns)
    assert res.metrics_frame().shape[0] == 2


def test_python_controller_slow_path_equals_builtin(paper):
    from quadlaw.control.evaluate import controller_output

    builtin = quadlaw.make_controller("fl-pd")

    class Wrapped(quadlaw.PythonController):
        def compute(self, t, state, reference):
            return controller_output(builtin, paper, state, reference)[0]

    a = quadlaw.simulate(paper, builtin, Circle(), duration=0.5, save_every=0)
    b = quadlaw.simulate(paper, Wrapped(), Circle(), duration=0.5, save_every=0)
    assert np.allclose(a.final_state, b.final_state, atol=1e-12)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(dt=-1e-3), "dt must be > 0 s"),
        (dict(duration=0.0), "duration must be > 0 s"),
        (dict(duration=1.0005), "whole number of steps"),
        (dict(actuators="magic"), "actuators must be one of ideal, rotors"),
        (dict(save_every=-1), "save_every must be an int >= 0"),
        (dict(initial_state=np.zeros(11)), r"initial_state must have shape \(12,\)"),
        (dict(initial_state=np.full(12, np.nan)), "initial_state must be finite"),
        (dict(n_vehicles=3, initial_state=np.zeros((2, 12))), "every batched argument must have 1 or N"),
    ],
)
def test_bad_arguments_raise_clear_errors(paper, kwargs, match):
    kw = dict(duration=1.0)
    kw.update(kwargs)
    with pytest.raises(quadlaw.ParameterError, match=match):
        quadlaw.simulate(paper, "fl-pd", Hover(), **kw)


def test_unknown_names_raise(paper):
    with pytest.raises(quadlaw.UnknownNameError, match="unknown controller 'fl-lqr'; known: fl-pd"):
        quadlaw.simulate(paper, "fl-lqr", Hover())
    with pytest.raises(quadlaw.UnknownNameError, match="unknown reference"):
        quadlaw.simulate(paper, "fl-pd", "spiral")


def test_huge_full_logs_are_refused(paper):
    with pytest.raises(quadlaw.ParameterError, match="use save_every=0"):
        quadlaw.simulate(paper, "fl-pd", Hover(), duration=10.0, n_vehicles=10_000, save_every=1)


SCRIPT = textwrap.dedent(
    """
    import json, sys, numpy as np, quadlaw
    from quadlaw.references import Circle
    from quadlaw.disturbances import StateSineDelta
    p = quadlaw.preset("paper")
    out = {}
    for ctrl in ("fl-pd", "fl-backstepping", "fl-smc", "pid", "se3"):
        for act in ("ideal", "rotors"):
            r = quadlaw.simulate(p, ctrl, Circle(), StateSineDelta(), duration=0.05, actuators=act,
                                 measurement=quadlaw.Measurement(position_std=1e-3, delay=2e-3), save_every=0)
            out[ctrl + act] = r.final_state[0].tolist() + [r.metrics["rmse"][0]]
    json.dump(out, sys.stdout)
    """
)


def test_compiled_path_equals_the_same_source_uncompiled():
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    runs = []
    for disable in ("0", "1"):
        env["NUMBA_DISABLE_JIT"] = disable
        out = subprocess.run([sys.executable, "-c", SCRIPT], env=env, capture_output=True, text=True, check=True)
        runs.append(json.loads(out.stdout))
    for key in runs[0]:
        assert np.allclose(runs[0][key], runs[1][key], rtol=1e-12, atol=1e-12), key


def test_batches_work_in_a_forked_child(paper):
    """The worker-thread pool of the parent does not survive fork; the child makes its own."""
    import multiprocessing as mp

    quadlaw.simulate(paper, "fl-pd", Hover(), duration=0.05, n_vehicles=4, save_every=0)  # parent pool
    ctx = mp.get_context("fork")
    with ctx.Pool(1) as pool:
        out = pool.apply_async(_child_run).get(timeout=120)
    assert out == 4


def _child_run():
    p = quadlaw.preset("paper")
    return int(quadlaw.simulate(p, "fl-pd", Hover(), duration=0.05, n_vehicles=4, save_every=0).success.sum())
