"""quadlaw.gradient: the symbolic fl-pd step is the compiled one, the symbolic flight is the
simulator's, and its gradient matches central differences of the simulator to 1e-6."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

ca = pytest.importorskip("casadi")

import quadlaw
from quadlaw.control.evaluate import controller_output
from quadlaw.gradient import rmse_gradient
from quadlaw.references import Step
from quadlaw.symbolic import control as SC

RTOL = 1e-6


@pytest.mark.parametrize("mode", SC.STATELESS_DERIVATIVES)
def test_symbolic_fl_pd_step_is_the_compiled_step(mode):
    rng = np.random.default_rng(7)
    p = quadlaw.preset("hummingbird", inertia=((3.65e-3, 1e-4, -2e-4), (1e-4, 3.68e-3, 1e-4), (-2e-4, 1e-4, 7.03e-3)))
    ctrl = quadlaw.make_controller("fl-pd", attitude_derivatives=mode)
    G = ctrl.spec(p, 1e-3)
    x, r = ca.SX.sym("x", 12), ca.SX.sym("r", 4, 5)
    pn, gs = ca.SX.sym("pn", 30), ca.SX.sym("g", G.size)
    f = ca.Function("u", [x, r, pn, gs], [SC.wrench(x, r, pn, gs, SC.check_gains(G))])
    n = 1000
    X = np.zeros((n, 12))
    X[:, :3] = rng.normal(size=(n, 3)) * 2
    X[:, 3:6] = rng.uniform(-0.8, 0.8, (n, 3))
    X[:, 6:] = rng.normal(size=(n, 6))
    R = rng.normal(size=(n, 4, 5)) * 2
    U, aux = controller_output(ctrl, p, X, R)
    S = np.array(f.map(n)(X.T, np.hstack(list(R)), p.packed, G)).T
    assert float((np.abs(S - U) / np.maximum(1.0, np.abs(U).max(axis=1, keepdims=True))).max()) <= 1e-12
    flags = aux[:, 3].astype(int)
    for piece in (1, 2, 4):  # every limit's piece (vertical floor, tilt, thrust) and the free one
        assert np.mean(flags & piece != 0) > 0.05, piece
    assert np.mean(flags == 0) > 0.05


@pytest.fixture(scope="module")
def case():
    """A mismatched plant (fixed nominal), a tilted spinning start, a 3-axis step, 500 Hz control."""
    nominal = quadlaw.preset("paper")
    plant = dataclasses.replace(nominal, mass=0.55, inertia=((5.5e-3, 2e-4, 0.0), (2e-4, 5.0e-3, 1e-4), (0.0, 1e-4, 9e-3)))
    ctrl = quadlaw.make_controller("fl-pd", omega_position=2.0, omega_attitude=12.0, damping=0.9)
    x0 = np.zeros(12)
    x0[3], x0[4], x0[11] = 0.1, -0.05, 0.3
    kw = {"reference": Step(end=(1.0, 0.0, 0.5)), "duration": 2.0, "control_rate": 500.0, "nominal": nominal}
    g = rmse_gradient([plant, nominal], ctrl, initial_state=x0, **kw)
    return nominal, plant, ctrl, x0, kw, g


def _rmse(vehicle, ctrl, x0, kw) -> float:
    kw = dict(kw)
    ref = kw.pop("reference")
    return float(quadlaw.simulate(vehicle, ctrl, ref, initial_state=x0, save_every=0, **kw).metrics["rmse"][0])


def _central(fn, v: float, h: float) -> float:
    return (fn(v + h) - fn(v - h)) / (2.0 * h)


def test_the_symbolic_flight_is_the_simulators(case):
    *_, g = case
    assert g.status == ("ok", "ok")
    assert g.agreement <= 1e-12
    assert g.final_state_gap <= 1e-12


def test_gradient_wrt_gains_matches_central_differences(case):
    nominal, plant, ctrl, x0, kw, g = case
    for i, vehicle in enumerate((plant, nominal)):
        for f in ("omega_position", "omega_attitude", "damping"):
            v = getattr(ctrl, f)
            fd = _central(lambda a, f=f, veh=vehicle: _rmse(veh, dataclasses.replace(ctrl, **{f: a}), x0, kw), v, 1e-4 * v)
            assert g.d_gains[f][i] == pytest.approx(fd, rel=RTOL), (i, f)


def test_gradient_wrt_initial_state_matches_central_differences(case):
    _, plant, ctrl, x0, kw, g = case
    for j in (0, 2, 3, 5, 7, 10):
        def f(a, j=j):
            x = x0.copy()
            x[j] = a
            return _rmse(plant, ctrl, x, kw)

        fd = _central(f, x0[j], 1e-4)
        assert g.d_initial_state[0, j] == pytest.approx(fd, rel=RTOL), j


def test_gradient_wrt_vehicle_parameters_matches_central_differences(case):
    _, plant, ctrl, x0, kw, g = case
    fd = _central(lambda m: _rmse(dataclasses.replace(plant, mass=m), ctrl, x0, kw), plant.mass, 1e-4 * plant.mass)
    assert g.d_mass[0] == pytest.approx(fd, rel=RTOL)
    assert abs(g.d_mass[0]) > 0.1
    J, h = plant.J, 1e-4 * plant.J[0, 0]
    for (a, b) in ((0, 0), (2, 2), (0, 1), (1, 2)):
        def f(v, a=a, b=b):
            Jv = J.copy()
            Jv[a, b] = Jv[b, a] = v
            return _rmse(dataclasses.replace(plant, inertia=Jv), ctrl, x0, kw)

        d = g.d_inertia[0, a, b] + (g.d_inertia[0, b, a] if a != b else 0.0)
        assert d == pytest.approx(_central(f, J[a, b], h), rel=RTOL), (a, b)


def test_refuses_what_it_does_not_cover():
    p = quadlaw.preset("paper")
    with pytest.raises(quadlaw.ParameterError, match="controller must be an fl-pd"):
        rmse_gradient(p, quadlaw.make_controller("pid"), duration=1.0)
    with pytest.raises(quadlaw.ParameterError, match="not its ablations"):
        rmse_gradient(p, quadlaw.make_controller("fl-pd", ablate=("coriolis",)), duration=1.0)
    with pytest.raises(quadlaw.ParameterError, match="duration must be a whole number"):
        rmse_gradient(p, duration=0.0105, control_rate=100.0)


# -- flight_gradient: the other cascades, a disturbance, the other running metrics ----------------
from quadlaw.disturbances.random import BandLimitedRandomDelta
from quadlaw.gradient import GAIN_FIELDS, METRICS, flight_gradient
from quadlaw.sim.flight import Flight

H = 1e-6  # relative step of the differences: below the distance to the flight's next switch
PID_FIELDS = ("omega_position", "omega_attitude", "damping", "integrator_ratio")


def _field(ctrl, vehicle, name):
    v = getattr(ctrl, name)
    return getattr(ctrl.bandwidths(vehicle), name) if v is None else v


@pytest.fixture(scope="module", params=["pid", "pid-tilt", "pid-ff"])
def pid_case(request):
    """A small-angle cascade (integral action, angle clamp or band, its derivative modes) on a
    mismatched plant under the band-limited random disturbance, 2 s at 500 Hz."""
    nominal = quadlaw.preset("paper")
    plant = dataclasses.replace(nominal, mass=0.55, inertia=nominal.J * 0.9)
    ctrl = {"pid": quadlaw.make_controller("pid"),
            "pid-tilt": quadlaw.make_controller("pid", angle_clamp="tilt", angle_limit=20.0),
            "pid-ff": quadlaw.make_controller("pid-ff")}[request.param]
    kw = {"reference": Step(end=(1.5, -0.5, 1.0)), "disturbance": BandLimitedRandomDelta(channel="x", amplitude=1.0),
          "duration": 2.0, "control_rate": 500.0, "nominal": nominal, "seed": 11, "save_every": 0}
    g = flight_gradient(Flight([plant], ctrl, **kw), {m: 1.0 for m in METRICS}, PID_FIELDS)
    return plant, nominal, ctrl, kw, g


def _metric(vehicle, ctrl, kw, name, **over):
    return float(quadlaw.simulate(Flight([vehicle], ctrl, **{**kw, **over})).metrics[name][0])


def test_symbolic_pid_flights_are_the_simulators(pid_case):
    *_, g = pid_case
    assert g.status == ("ok",)
    assert g.agreement <= 1e-12
    assert g.final_state_gap <= 1e-12


@pytest.mark.parametrize("metric", ["rmse", "iae", "rms_torque", "rms_thrust", "chattering_tau", "final_error"])
def test_pid_gradient_wrt_fields_matches_central_differences(pid_case, metric):
    plant, nominal, ctrl, kw, _ = pid_case
    g = flight_gradient(Flight([plant], ctrl, **kw), metric, PID_FIELDS, check=False)
    for f in PID_FIELDS:
        v = _field(ctrl, nominal, f)
        fd = _central(lambda a, f=f: _metric(plant, dataclasses.replace(ctrl, **{f: a}), kw, metric), v, H * v)
        assert g.d_fields[f][0] == pytest.approx(fd, rel=RTOL, abs=1e-9), f


def test_weighted_objective_is_the_sum_of_its_gradients(pid_case):
    plant, _, ctrl, kw, _ = pid_case
    a = flight_gradient(Flight([plant], ctrl, **kw), "rmse", PID_FIELDS, check=False)
    b = flight_gradient(Flight([plant], ctrl, **kw), "rms_torque", PID_FIELDS, check=False)
    c = flight_gradient(Flight([plant], ctrl, **kw), {"rmse": 1.0, "rms_torque": 0.5}, PID_FIELDS, check=False)
    for f in PID_FIELDS:
        assert c.d_fields[f][0] == pytest.approx(a.d_fields[f][0] + 0.5 * b.d_fields[f][0], rel=1e-12)
    assert c.objective[0] == pytest.approx(a.objective[0] + 0.5 * b.objective[0], rel=1e-14)


def test_pid_gradient_wrt_initial_state_and_plant_matches_central_differences(pid_case):
    plant, nominal, ctrl, kw, _ = pid_case
    fl = Flight([plant], ctrl, **kw)
    g = flight_gradient(fl, "rmse", (), check=False)
    x0 = np.array(quadlaw.Simulation(fl).state[0])
    for j in (0, 4, 8):
        def f(a, j=j):
            x = x0.copy()
            x[j] = a
            return _metric(plant, ctrl, kw, "rmse", initial_state=x)

        assert g.d_initial_state[0, j] == pytest.approx(_central(f, x0[j], 1e-6), rel=RTOL, abs=1e-9), j
    fd = _central(lambda m: _metric(dataclasses.replace(plant, mass=m), ctrl, kw, "rmse"), plant.mass, H * plant.mass)
    assert g.d_mass[0] == pytest.approx(fd, rel=RTOL)
    fd = _central(lambda m: _metric(plant, ctrl, kw, "rmse", nominal=dataclasses.replace(nominal, mass=m)),
                  nominal.mass, H * nominal.mass)
    assert g.d_nominal_mass[0] == pytest.approx(fd, rel=RTOL)


def test_flight_gradient_refuses_what_it_does_not_cover():
    p = quadlaw.preset("paper")
    with pytest.raises(quadlaw.ParameterError, match="controller must be a built-in cascade"):
        flight_gradient(Flight(p, quadlaw.make_controller("nmpc"), Step(end=(1.0, 0.0, 0.0)), duration=0.1))
    with pytest.raises(quadlaw.ParameterError, match="actuators must be 'ideal'"):
        flight_gradient(Flight(p, "fl-pd", Step(end=(1.0, 0.0, 0.0)), duration=0.1, actuators="rotors"))
    with pytest.raises(quadlaw.ParameterError, match="objective: unknown or non-differentiable metric 'n_limited'"):
        flight_gradient(Flight(p, "fl-pd", Step(end=(1.0, 0.0, 0.0)), duration=0.1), "n_limited")
    with pytest.raises(quadlaw.ParameterError, match="fields: 'nope' is not a field of fl-pd"):
        flight_gradient(Flight(p, "fl-pd", Step(end=(1.0, 0.0, 0.0)), duration=0.1), "rmse", ("nope",))
    with pytest.raises(quadlaw.ParameterError, match="depend on the state"):
        flight_gradient(Flight(p, "fl-pd", Step(end=(1.0, 0.0, 0.0)), quadlaw.disturbances.StateSineDelta(),
                               duration=0.1))


@pytest.mark.parametrize("name, options", [
    ("se3", {}), ("fl-backstepping", {}), ("fl-smc-eq", {}), ("fl-smc", {"attitude_derivatives": "bounded"}),
    ("fl-pd", {"attitude_derivatives": "filter"}), ("pid-lqr", {}),
])
def test_other_controllers_flights_and_gradients(name, options):
    """se3, the robust FL laws, the filter mode and the LQR-tuned PID: the symbolic flight is the
    simulator's, and d rmse / d field matches central differences of the simulator."""
    nominal = quadlaw.preset("paper")
    plant = dataclasses.replace(nominal, mass=0.55, inertia=nominal.J * 0.9)
    ctrl = quadlaw.make_controller(name, **options)
    kw = {"reference": Step(end=(1.5, -0.5, 1.0)), "disturbance": BandLimitedRandomDelta(channel="x", amplitude=1.0),
          "duration": 1.0, "control_rate": 500.0, "nominal": nominal, "seed": 11, "save_every": 0}
    g = flight_gradient(Flight([plant], ctrl, **kw), "rmse", ("omega_position", "omega_attitude"))
    assert g.status == ("ok",) and g.agreement <= 1e-12 and g.final_state_gap <= 1e-12
    for f in ("omega_position", "omega_attitude"):
        v = _field(quadlaw.make_controller("fl-pd"), nominal, f) if getattr(ctrl, f) is None else getattr(ctrl, f)
        fd = _central(lambda a, f=f: _metric(plant, dataclasses.replace(ctrl, **{f: a}), kw, "rmse"), v, 1e-7 * v)
        assert g.d_fields[f][0] == pytest.approx(fd, rel=RTOL), f


def test_a_batch_in_threads_is_the_batch_in_one_thread():
    """Three vehicles (two shapes of flight: different nominal mass does not change the shape)
    in CasADi's threaded map: the same numbers as one thread, and as each vehicle alone."""
    p = quadlaw.preset("paper")
    vehicles = [p, dataclasses.replace(p, mass=0.5), dataclasses.replace(p, mass=0.45)]
    kw = {"reference": Step(end=(1.0, 0.5, 0.0)), "duration": 0.5, "control_rate": 500.0, "save_every": 0}
    fl = Flight(vehicles, "pid", **kw)
    one = flight_gradient(fl, "iae", ("omega_position",), check=False, threads=1)
    two = flight_gradient(fl, "iae", ("omega_position",), check=False, threads=2)
    np.testing.assert_array_equal(one.d_fields["omega_position"], two.d_fields["omega_position"])
    np.testing.assert_array_equal(one.d_initial_state, two.d_initial_state)
    alone = flight_gradient(Flight(vehicles[2], "pid", **kw), "iae", ("omega_position",), check=False)
    assert alone.d_fields["omega_position"][0] == one.d_fields["omega_position"][2]
    with pytest.raises(quadlaw.ParameterError, match="threads must be an int >= 1 or None"):
        flight_gradient(fl, "iae", threads=0)


# -- the forward lane loops (wrt="fields"): the reverse sweep's numbers, in groups of 8 ----------
lanes = pytest.importorskip("quadlaw.symbolic.lanes")
needs_cc = pytest.mark.skipif(lanes.compiler() is None, reason="no C compiler for the lane loops")


@needs_cc
def test_forward_lanes_are_the_reverse_sweep(pid_case):
    """The fields' forward sensitivities in C over 8 lanes against CasADi's reverse sweep
    (pid_case's g, every metric), and against central differences of the simulator."""
    plant, nominal, ctrl, kw, g = pid_case
    fl = Flight([plant], ctrl, **kw)
    f = flight_gradient(fl, {m: 1.0 for m in METRICS}, PID_FIELDS, check=True, wrt="fields")
    assert f.method == "forward" and g.method == "reverse"
    assert f.d_gains is None and f.d_initial_state is None and f.d_mass is None
    assert f.agreement <= 1e-12 and f.final_state_gap <= 1e-12
    assert f.objective[0] == pytest.approx(g.objective[0], rel=1e-13)
    for name in PID_FIELDS:
        assert f.d_fields[name][0] == pytest.approx(g.d_fields[name][0], rel=1e-10, abs=1e-12), name
    r = flight_gradient(fl, "rmse", PID_FIELDS, check=False, wrt="fields")
    for name in ("omega_position", "integrator_ratio"):
        v = _field(ctrl, nominal, name)
        fd = _central(lambda a, n=name: _metric(plant, dataclasses.replace(ctrl, **{n: a}), kw, "rmse"), v, H * v)
        assert r.d_fields[name][0] == pytest.approx(fd, rel=RTOL, abs=1e-9), name


@needs_cc
def test_forward_batch_of_more_than_eight_is_each_vehicle_alone():
    """Eleven vehicles (a full group of 8 and a padded one, two threads): each vehicle's
    numbers are the reverse sweep's of that vehicle, and threads change nothing."""
    p = quadlaw.preset("paper")
    vehicles = [dataclasses.replace(p, mass=0.42 + 0.01 * k) for k in range(11)]
    kw = {"reference": Step(end=(1.0, 0.5, 0.0)), "duration": 0.4, "control_rate": 500.0, "save_every": 0,
          "nominal": p}
    fl = Flight(vehicles, "fl-pd", **kw)
    one = flight_gradient(fl, ("rmse", "peak_torque"), GAIN_FIELDS, check=False, wrt="fields", threads=1)
    two = flight_gradient(fl, ("rmse", "peak_torque"), GAIN_FIELDS, check=False, wrt="fields", threads=2)
    rev = flight_gradient(fl, ("rmse", "peak_torque"), GAIN_FIELDS, check=False, method="reverse")
    for name in GAIN_FIELDS:
        np.testing.assert_array_equal(one.d_fields[name], two.d_fields[name])
        np.testing.assert_allclose(one.d_fields[name], rev.d_fields[name], rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(one.objective, rev.objective, rtol=1e-13)
    assert len(set(np.round(one.objective, 12))) == 11  # the lanes are eleven different flights


def test_method_and_wrt_are_checked(monkeypatch):
    fl = Flight(quadlaw.preset("paper"), "fl-pd", Step(end=(1.0, 0.0, 0.0)), duration=0.1, save_every=0)
    with pytest.raises(quadlaw.ParameterError, match="wrt must be 'all' or names of fields"):
        flight_gradient(fl, wrt="everything")
    with pytest.raises(quadlaw.ParameterError, match="method must be 'auto', 'forward' or 'reverse'"):
        flight_gradient(fl, method="adjoint")
    with pytest.raises(quadlaw.ParameterError, match="'forward' differentiates controller fields only"):
        flight_gradient(fl, method="forward")
    g = flight_gradient(fl, "rmse", GAIN_FIELDS, check=False, wrt=("fields", "initial_state"))
    assert g.method == "reverse" and g.d_initial_state is not None and g.d_gains is None
    monkeypatch.setattr(lanes, "compiler", lambda: None)  # a machine without a C compiler
    g = flight_gradient(fl, "rmse", GAIN_FIELDS, check=False, wrt="fields")
    assert g.method == "reverse" and g.d_fields["damping"].shape == (1,)
    with pytest.raises(quadlaw.ParameterError, match="'forward' needs a C compiler"):
        flight_gradient(fl, "rmse", GAIN_FIELDS, wrt="fields", method="forward")


def test_a_draws_disturbance_is_kept_for_the_next_call(monkeypatch):
    """The stage disturbances of a vehicle's terms are computed once per terms and clock (a
    tuner differentiates the same draws at every evaluation): the kept samples are the computed
    ones, and the least recently used go beyond the byte budget."""
    from quadlaw import gradient as G

    rng = np.random.default_rng(2)
    dist = BandLimitedRandomDelta(channel="y", amplitude=1.0)
    flight = Flight([quadlaw.preset("paper")] * 2, "pid", Step(end=(1.0, 0.0, 0.0)), dist, duration=0.2, seed=4)
    _, (kinds, offsets, prm) = G._start(flight)
    times = np.sort(rng.uniform(0.0, 0.2, 301))
    monkeypatch.setattr(G, "_DISTURBANCES", type(G._DISTURBANCES)())
    first = G._disturbance_samples(kinds, offsets, prm[0], times, (100, 1, 1e-3))
    np.testing.assert_array_equal(first, G._stage_disturbances(kinds, offsets, prm[0], times))
    assert np.count_nonzero(np.any(first != 0, axis=1)) == 1 and len(G._DISTURBANCES) == 1
    again = G._disturbance_samples(kinds, offsets, prm[0], times, (100, 1, 1e-3))
    np.testing.assert_array_equal(again, first)
    assert len(G._DISTURBANCES) == 1
    G._disturbance_samples(kinds, offsets, prm[1], times, (100, 1, 1e-3))  # another draw
    G._disturbance_samples(kinds, offsets, prm[0], times, (100, 2, 1e-3))  # another clock
    assert len(G._DISTURBANCES) == 3
    monkeypatch.setattr(G, "DISTURBANCE_CACHE_BYTES", 2 * times.size * 8)
    G._disturbance_samples(kinds, offsets, prm[1], times, (100, 3, 1e-3))
    assert len(G._DISTURBANCES) == 2


@needs_cc
def test_a_compiler_failure_falls_back_to_the_reverse_sweep(monkeypatch, capsys):
    """A C compiler that fails (here: flags it refuses) is reported in one warning line and the
    reverse sweep answers, with the same numbers; method="forward" raises instead."""
    from quadlaw import gradient as G

    fl = Flight(quadlaw.preset("paper"), "fl-pd", Step(end=(1.0, 0.0, 0.0)), duration=0.1, save_every=0)
    ref = flight_gradient(fl, "rmse", GAIN_FIELDS, check=False, method="reverse")
    monkeypatch.setattr(G, "_FORWARD", {})
    monkeypatch.setattr(G, "_WARNED", set())
    monkeypatch.setattr(lanes, "_LOADED", {})
    monkeypatch.setattr(lanes, "FLAGS", (*lanes.FLAGS, "--no-such-flag"))
    g = flight_gradient(fl, "rmse", GAIN_FIELDS, check=False, wrt="fields")
    assert g.method == "reverse" and "forward lane loop is unavailable" in capsys.readouterr().err
    assert g.d_fields["damping"][0] == pytest.approx(ref.d_fields["damping"][0], rel=1e-12)
    g = flight_gradient(fl, "rmse", GAIN_FIELDS, check=False, wrt="fields")  # not compiled again, not warned again
    assert g.method == "reverse" and capsys.readouterr().err == ""
    with pytest.raises(RuntimeError, match="the C compiler failed on the lane loop"):
        flight_gradient(fl, "rmse", GAIN_FIELDS, check=False, wrt="fields", method="forward")
