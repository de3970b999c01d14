"""The stepping object: stepped in any chunks it equals ``simulate`` bit for bit; a command
overrides exactly the periods it is given for; the Python path sees the compiled path's
measurement (noise and delay draws); reset replays; results of a partial run."""

from __future__ import annotations

import numpy as np
import pytest

import quadlaw
from quadlaw.control.evaluate import controller_output
from quadlaw.disturbances import BandLimitedRandomDelta, StateSineDelta
import quadlaw.plant.actuators
from quadlaw.references import Circle, Step

LOGGED = ("t", "state", "wrench_cmd", "wrench_applied", "rotor_speed", "attitude_cmd", "limit_flags", "reference")


def _assert_same(a: quadlaw.SimResult, b: quadlaw.SimResult) -> None:
    for name in LOGGED + ("final_state", "t_diverged", "reason"):
        x, y = getattr(a, name), getattr(b, name)
        assert (x is None) == (y is None), name
        if x is not None:
            assert np.array_equal(x, y, equal_nan=True), name
    assert list(a.status) == list(b.status) and a.message == b.message
    for k in a.metrics:
        assert np.array_equal(a.metrics[k], b.metrics[k], equal_nan=True), k


@pytest.fixture(scope="module")
def batch_case(paper):
    """A batch with everything that carries state between calls: noise and delay, random
    disturbances, lagged rotors, control at 250 Hz, different vehicles, one that diverges."""
    vehicles = [paper, paper.scaled(mass=1.2), paper.scaled(inertia=0.8)]
    x0 = np.zeros((3, 12))
    x0[2, 9] = 40.0  # spun up in roll: it tips over within the first periods
    return dict(
        vehicle=vehicles, controller="fl-backstepping", reference=Circle(radius=0.5, frequency=0.3),
        disturbance=[BandLimitedRandomDelta(amplitude=0.5), StateSineDelta(channel="z", variable="x")],
        duration=0.4, control_rate=250.0, actuators="rotors", initial_state=x0, save_every=3, seed=7,
        measurement=quadlaw.Measurement(position_std=2e-3, angle_std=1e-3, rate_std=1e-2, delay=3e-3),
    )


def _simulation(case: dict) -> quadlaw.Simulation:
    kw = dict(case)
    return quadlaw.Simulation(kw.pop("vehicle"), kw.pop("controller"), kw.pop("reference"), kw.pop("disturbance"), **kw)


@pytest.mark.parametrize("chunks", ["periods", "uneven"])
def test_stepping_equals_simulate_bit_for_bit(batch_case, chunks):
    whole = quadlaw.simulate(**batch_case)
    assert list(whole.status) == ["ok", "ok", "diverged"]
    sim = _simulation(batch_case)
    sizes = iter([1, 7, 2, 13, 5, 3] * 100)
    while not sim.done:
        sim.step(1 if chunks == "periods" else next(sizes))
    assert sim.t == pytest.approx(0.4)
    _assert_same(whole, sim.result())


def test_reset_replays_and_reseeds(batch_case):
    sim = _simulation(batch_case)
    first = sim.run().result()
    sim.reset()
    _assert_same(first, sim.run().result())
    sim.reset(seed=8)
    other = sim.run().result()
    assert not np.array_equal(other.final_state[0], first.final_state[0])
    _assert_same(other, quadlaw.simulate(**{**batch_case, "seed": 8}))
    state = np.zeros(12)
    state[0] = 0.3
    assert np.array_equal(sim.reset(state=state)[1], state) and sim.t == 0.0


def test_partial_result_holds_what_has_run(paper):
    sim = quadlaw.Simulation(paper, "fl-pd", Step(end=(1, 0, 0)), duration=1.0, save_every=10)
    full = quadlaw.simulate(paper, "fl-pd", Step(end=(1, 0, 0)), duration=1.0, save_every=10)
    sim.step(250)
    part = sim.result()
    assert sim.t == pytest.approx(0.25) and part.t[-1] < sim.t and part.t.size == 25
    assert np.array_equal(part.state, full.state[:, :25])
    assert np.array_equal(part.final_state, sim.state)
    with pytest.raises(ValueError):
        sim.state[0, 0] = 1.0  # read-only view
    sim.run()
    _assert_same(full, sim.result())
    with pytest.raises(quadlaw.ParameterError, match="reached its duration"):
        sim.step()


def test_command_overrides_exactly_those_periods(paper):
    """Periods 5-7 flown with a given wrench, the rest by fl-pd: the same bits as a Python
    controller that returns fl-pd's output except in those periods."""
    ref, builtin = Step(end=(0.5, 0.2, 0.1)), quadlaw.make_controller("fl-pd")
    command = np.array([[paper.hover_thrust * 1.1, 1e-3, -2e-3, 5e-4]])
    sim = quadlaw.Simulation(paper, builtin, ref, duration=0.02)
    sim.step(5)
    sim.step(3, command=command)
    sim.run()
    got = sim.result()

    class Scripted(quadlaw.PythonController):
        def compute(self, t, state, reference):
            if 5 <= round(t / 1e-3) < 8:
                return command.copy()
            return controller_output(builtin, paper, state, reference)[0]

    want = quadlaw.simulate(paper, Scripted(), ref, duration=0.02)
    assert np.array_equal(got.wrench_cmd[0, 5:8], np.repeat(command, 3, axis=0))
    assert not np.array_equal(got.wrench_cmd[0, 8], command[0])
    assert np.array_equal(got.state, want.state) and np.array_equal(got.wrench_cmd[:, :-1], want.wrench_cmd[:, :-1])


def test_rotor_speed_command(paper):
    """Under the rotor plant a command is rotor speeds: applied through the motor lag, clipped
    to the rotors' range, and logged as the wrench they make."""
    sim = quadlaw.Simulation(paper, "fl-pd", "hover", duration=0.2, actuators="rotors")
    w = np.full((1, 4), paper.hover_rotor_speed * 1.05)
    w[0, 0] = 2 * paper.rotor_speed_max  # clipped
    sim.step(100, command=w)
    res = sim.run().result()
    clipped = np.minimum(w[0], paper.rotor_speed_max)
    lag = 1 - np.exp(-0.1 / paper.motor_time_constant)
    expected = paper.hover_rotor_speed + lag * (clipped - paper.hover_rotor_speed)
    assert np.allclose(res.rotor_speed[0, 100], expected, rtol=1e-4)
    assert np.allclose(res.wrench_cmd[0, 50], quadlaw.plant.actuators.wrench_from_rotor_speeds(paper, clipped), rtol=1e-12)
    assert res.metrics["time_saturated"][0] >= 0.1 - 1e-9  # the clipped command counts as saturated


def test_bad_steps_are_refused(paper):
    sim = quadlaw.Simulation(paper, "fl-pd", "hover", duration=0.1, n_vehicles=2)
    for bad, match in ((0, "periods must be an int >= 1"), (1.5, "periods must be an int"), (True, "periods")):
        with pytest.raises(quadlaw.ParameterError, match=match):
            sim.step(bad)
    with pytest.raises(quadlaw.ParameterError, match=r"command must have shape \(2, 4\)"):
        sim.step(command=np.zeros((3, 4)))
    with pytest.raises(quadlaw.ParameterError, match="command must be finite"):
        sim.step(command=np.full(4, np.nan))
    with pytest.raises(quadlaw.ParameterError, match=r"initial_state must have shape \(12,\) or \(2, 12\)"):
        sim.reset(state=np.zeros((3, 12)))


@pytest.mark.parametrize("measurement", [
    quadlaw.Measurement(),
    quadlaw.Measurement(position_std=1e-3, angle_std=2e-3, velocity_std=1e-2, rate_std=3e-2, delay=4e-3),
])
def test_python_path_sees_the_compiled_measurement(paper, measurement, monkeypatch):
    """A Python controller computing fl-pd's law flies the compiled fl-pd's flight bit for bit,
    noise and delay included: it is handed the same draws from the same streams."""
    from quadlaw.sim.vector import routing

    # the scalar kernel, whose libm trig the Python path's controller shares (the vector kernel
    # agrees with it to about 1e-16 m: tests/test_vector_kernel.py)
    monkeypatch.setattr(routing, "ENABLED", False)
    builtin = quadlaw.make_controller("fl-pd")

    class Wrapped(quadlaw.PythonController):
        def compute(self, t, state, reference):
            return controller_output(builtin, paper, state, reference)[0]

    kw = dict(duration=0.3, n_vehicles=3, measurement=measurement, control_rate=500.0, seed=3)
    a = quadlaw.simulate(paper, builtin, Circle(), **kw)
    b = quadlaw.simulate(paper, Wrapped(), Circle(), **kw)
    assert np.array_equal(a.state, b.state) and np.array_equal(a.wrench_cmd, b.wrench_cmd)
    assert np.array_equal(a.state[0], a.state[2]) == measurement.is_ideal  # each vehicle its own draws


def test_python_path_stepped_period_by_period_with_commands(paper, monkeypatch):
    """A Python controller stepped one period at a time (each call measures ahead at its end),
    with commands in between, flies the compiled controller's flight with the same commands
    bit for bit, noise and delay included: a command undoes the measurement taken ahead."""
    from quadlaw.sim.vector import routing

    monkeypatch.setattr(routing, "ENABLED", False)  # the scalar kernel's trig, as above
    builtin = quadlaw.make_controller("fl-pd")

    class Wrapped(quadlaw.PythonController):
        def compute(self, t, state, reference):
            return controller_output(builtin, paper, state, reference)[0]

    command = np.array([paper.hover_thrust * 1.05, 1e-3, -1e-3, 0.0])
    kw = dict(duration=0.06, n_vehicles=2, control_rate=500.0, seed=5, save_every=1,
              measurement=quadlaw.Measurement(position_std=1e-3, rate_std=2e-2, delay=2e-3))
    compiled = quadlaw.Simulation(paper, builtin, Circle(), **kw)
    compiled.step(4)
    compiled.step(3, command=command)
    compiled.run()
    python = quadlaw.Simulation(paper, Wrapped(), Circle(), **kw)
    for _ in range(4):
        python.step()
    python.step(3, command=command)
    while not python.done:
        python.step()
    want, got = compiled.result(), python.result()
    assert list(got.status) == ["ok", "ok"]
    assert np.array_equal(want.state, got.state) and np.array_equal(want.final_state, got.final_state)
    assert np.array_equal(want.wrench_cmd[:, :-1], got.wrench_cmd[:, :-1])  # the last sample: no control
    assert np.array_equal(got.wrench_cmd[0, 8:14], np.repeat(command[None], 6, axis=0))  # 2 steps a period
    assert not np.array_equal(got.state[0], got.state[1])  # each vehicle its own draws


INTERRUPTED = """
import sys, quadlaw
p = quadlaw.preset("paper")
n, duration = int(sys.argv[1]), float(sys.argv[2])
kw = dict(n_vehicles=n, save_every=0, control_rate=10.0)
quadlaw.simulate(p, "fl-pd", "hover", duration=0.5, **kw)
print("flying", flush=True)
try:
    quadlaw.simulate(p, "fl-pd", "hover", duration=duration, **kw)
except KeyboardInterrupt:
    print("interrupted", flush=True)
    raise SystemExit(130)
print("finished", flush=True)
"""


@pytest.mark.parametrize("n, duration", [(4000, 20.0), (1, 20000.0)])
def test_ctrl_c_stops_a_long_run_promptly(tmp_path, n, duration):
    """SIGINT during a long batch (or one long flight) stops the compiled loop: the threads read
    a cancel flag between vehicles and every 4096 steps (the run would take > 5 s)."""
    import os
    import signal
    import subprocess
    import sys
    import time

    script = tmp_path / "interrupted.py"
    script.write_text(INTERRUPTED)
    proc = subprocess.Popen([sys.executable, str(script), str(n), str(duration)], stdout=subprocess.PIPE,
                            text=True, env=os.environ)
    try:
        assert proc.stdout.readline().strip() == "flying"
        time.sleep(0.5)
        t0 = time.perf_counter()
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=60)
        waited = time.perf_counter() - t0
    finally:
        proc.kill()
    assert out.strip() == "interrupted" and proc.returncode == 130
    assert waited < 3.0, f"the run took {waited:.1f} s to stop"
