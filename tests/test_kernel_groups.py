"""One simulation kernel serves every flight with disturbances or the rotor plant: a flight
that uses one of the two groups passes the other empty (no disturbance terms; ideal
actuators, ``MODE_IDEAL``). Its empty groups must fly exactly as the kernel without them."""

from __future__ import annotations

import os

import numpy as np
import pytest

import quadlaw
from quadlaw import _compile
from quadlaw.disturbances.base import combine
from quadlaw.sim import _kernel as K

JIT_OFF = os.environ.get("NUMBA_DISABLE_JIT", "0") not in ("", "0")


def test_flights_with_disturbances_or_rotors_share_one_kernel_and_the_plain_flight_has_its_own():
    vehicle = quadlaw.preset("paper")
    flight = dict(vehicle=vehicle, controller="fl-pd", reference="hover", duration=0.05)
    dist = quadlaw.disturbances.SinusoidDelta()
    keys = {}
    for name, extra in (("plain", {}), ("disturbed", dict(disturbance=dist)), ("rotors", dict(actuators="rotors")),
                        ("both", dict(disturbance=dist, actuators="rotors"))):
        args, what = _compile.kernel_call(dict(flight, **extra))
        keys[name] = _compile.fingerprint(K._run_range, args)
        assert (args[13] is None) == (args[14] is None) == (name == "plain")  # both groups or neither
    assert keys["disturbed"] == keys["rotors"] == keys["both"] != keys["plain"]


@pytest.mark.skipif(JIT_OFF, reason="the kernels are plain Python with NUMBA_DISABLE_JIT=1")
@pytest.mark.parametrize("controller", ["fl-pd", "pid", "se3"])
def test_empty_groups_fly_bit_for_bit_as_the_kernel_without_them(controller):
    """A plain flight (noise, delay, a batch of two) flown through the kernel with both groups,
    each empty, equals the plain kernel's flight in every logged array and metric."""
    vehicle = quadlaw.preset("paper")
    kw = dict(duration=1.0, seed=5, measurement=quadlaw.Measurement(position_std=1e-3, rate_std=1e-3, delay=0.002))
    plain = quadlaw.simulate([vehicle, vehicle], controller, "circle", **kw)
    sim = quadlaw.Simulation([vehicle, vehicle], controller, "circle", **kw)
    sim._dist = combine([], 2, [], [])  # no terms
    sim._mode = K.rotor_group(K.MODE_IDEAL, sim._plant_p)
    assert sim._dist[0].shape == (0,)
    sim.run()
    grouped = sim.result()
    for field in ("state", "wrench_cmd", "wrench_applied", "rotor_speed", "limit_flags", "final_state"):
        np.testing.assert_array_equal(getattr(grouped, field), getattr(plain, field), err_msg=field)
    for name, value in plain.metrics.items():
        np.testing.assert_array_equal(grouped.metrics[name], value, err_msg=name)
