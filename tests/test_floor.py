"""The floor (``floor=True``): off by default; a vehicle takes off from rest on it, lands and
rests; touching down faster than the crash speed is reported as crashed, not diverged."""

from __future__ import annotations

import numpy as np
import pytest

import quadlaw
from quadlaw.references import Circle, Step


def test_a_flight_that_never_touches_it_is_unchanged(paper):
    kw = dict(duration=2.0, initial_state=np.r_[0.0, 0.0, 1.0, np.zeros(9)])
    ref = Circle(radius=0.5, center=(0.0, 0.0, 1.0))
    plain = quadlaw.simulate(paper, "fl-pd", ref, **kw)
    floored = quadlaw.simulate(paper, "fl-pd", ref, floor=True, **kw)
    assert np.array_equal(plain.state, floored.state) and plain.config["floor"] is None


def test_takeoff_from_rest_on_the_floor(paper):
    """At rest on the floor with the hover thrust it stays put; a 1 m step climbs off it."""
    rest = quadlaw.simulate(paper, "fl-pd", "hover", duration=1.0, floor=True)
    assert rest.success[0] and abs(rest.final_state[0, 2]) < 1e-3
    up = quadlaw.simulate(paper, "fl-pd", Step(end=(0.0, 0.0, 1.0)), duration=6.0, floor=True)
    assert up.success[0] and abs(up.final_state[0, 2] - 1.0) < 1e-3
    assert np.all(np.diff(up.state[0, :1500, 2]) >= -1e-9)  # it never sinks on the way up


def test_gentle_landing_rests(paper):
    """From 1 m, a smooth step down to z = 0 lands slower than the crash speed and rests on the
    plane: it sinks only g / wn^2 into the compliant contact and stops."""
    floor = quadlaw.Floor()
    res = quadlaw.simulate(paper, "fl-pd", Step(start=(0, 0, 1.0), end=(0, 0, 0.0), rise_time=2.0), duration=6.0,
                           floor=floor)
    assert res.success[0], res.message[0]
    z, vz = res.state[0, :, 2], res.state[0, :, 8]
    assert np.min(vz) > -floor.crash_speed
    assert abs(res.final_state[0, 2]) < 2 * paper.g / floor.contact_frequency**2 and abs(res.final_state[0, 8]) < 1e-3
    assert z.min() > -2e-3


def test_hard_landing_is_a_crash(paper):
    """Motors off at 5 m: it falls and touches down at about sqrt(2 g 5) = 9.9 m/s."""
    sim = quadlaw.Simulation(paper, "fl-pd", "hover", duration=3.0, floor=True,
                             initial_state=np.r_[0.0, 0.0, 5.0, np.zeros(9)])
    sim.step(3000, command=[0.0, 0.0, 0.0, 0.0])
    res = sim.result()
    assert list(res.status) == ["crashed"] and res.reason[0] == quadlaw.Reason.CRASH
    assert res.crashed[0] and not res.diverged[0] and not res.success[0]
    assert res.t_diverged[0] == pytest.approx(np.sqrt(2 * 5.0 / paper.g), abs=2e-3)
    assert "crashed at t = 1.01" in res.message[0] and "faster than 2 m/s" in res.message[0]
    assert "1 crashed" in res.summary()
    with pytest.raises(quadlaw.DivergedError, match="crashed"):
        res.raise_if_diverged()


def test_floor_arguments_are_checked(paper):
    with pytest.raises(quadlaw.ParameterError, match="crash_speed must be > 0 m/s"):
        quadlaw.Floor(crash_speed=0.0)
    with pytest.raises(quadlaw.ParameterError, match="floor must be True, False, None or a Floor"):
        quadlaw.simulate(paper, "fl-pd", "hover", duration=0.1, floor="yes")
    with pytest.raises(quadlaw.ParameterError, match=r"contact_frequency \* dt must be <= 0.5"):
        quadlaw.simulate(paper, "fl-pd", "hover", duration=0.1, floor=quadlaw.Floor(contact_frequency=1e3))


def test_a_flight_after_a_floored_one_is_unchanged(paper):
    """The serial path reuses its scratch arrays: the contact accelerations of a flight on the
    floor must not leak into the next flight, which has neither floor nor disturbances."""
    fresh = quadlaw.simulate(paper, "fl-pd", "hover", duration=0.003, save_every=1)
    quadlaw.simulate(paper, "fl-pd", Step(start=(0, 0, 0.0), end=(0, 0, -1.0)), duration=0.003, floor=True)
    again = quadlaw.simulate(paper, "fl-pd", "hover", duration=0.003, save_every=1)
    assert np.array_equal(fresh.state, again.state)
