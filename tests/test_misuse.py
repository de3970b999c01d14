"""Misuse refused in one line (issue 23, item 4): each case names the error type and the one
line it must print, and the table runs every case.

Cases that need a flight (a non-finite controller output, a command-only Simulation) check
the outcome they must report as well as the refusal.
"""

from __future__ import annotations

import re
import warnings

import numba
import numpy as np
import pytest

import quadlaw
import quadlaw._compile
import quadlaw.kernels
from quadlaw import ControllerCheckError, ParameterError, Reason
from quadlaw.disturbances import Term
from quadlaw.disturbances.kinds import KINDS, Kind
from quadlaw.references import Hover

VEHICLE = quadlaw.preset("paper")
HOVER = np.array([VEHICLE.hover_thrust, 0.0, 0.0, 0.0])
STATES = np.zeros((2, 12))
REFS = np.broadcast_to(Hover().evaluate(0.0), (2, 4, 5)).copy()
GAINS = quadlaw.Layout("two gains", [quadlaw.Field("kp", 1, "1/s^2"), quadlaw.Field("kv", 1, "1/s")])


@numba.njit
def hover_step(t, state, reference, params, gains, cstate, wrench, aux):
    wrench[0] = params[quadlaw.kernels.P_MASS] * params[quadlaw.kernels.P_G]
    wrench[1], wrench[2], wrench[3] = 0.0, 0.0, 0.0


@numba.njit
def reads_gains_5(t, state, reference, params, gains, cstate, wrench, aux):
    wrench[0] = params[quadlaw.kernels.P_MASS] * params[quadlaw.kernels.P_G] + 0.0 * gains[5]


@numba.njit
def writes_cstate_3(t, state, reference, params, gains, cstate, wrench, aux):
    cstate[3] += 1.0
    wrench[0] = params[quadlaw.kernels.P_MASS] * params[quadlaw.kernels.P_G]


@numba.njit
def nan_thrust(t, state, reference, params, gains, cstate, wrench, aux):
    wrench[0] = np.nan


@numba.njit
def seven_arguments(t, state, reference, params, gains, cstate, wrench):
    wrench[0] = 1.0


@numba.njit
def does_not_type(t, state, reference, params, gains, cstate, wrench, aux):
    wrench[0] = state.no_such_attribute


def _unknown_kind():
    Term(99, np.zeros((1, 3)))


def _short_row():
    Term(KINDS.by_name("world-force").code, np.zeros((1, 2)))


def _registered_late():
    KINDS.register(Kind(99, "mine", GAINS, lambda *a: None))


def _gains_against_layout():
    quadlaw.UserController(hover_step, np.zeros(3), layout=GAINS)


def _gains_function_against_layout():
    c = quadlaw.UserController(hover_step, lambda p, dt: np.zeros(5), layout=GAINS)
    quadlaw.simulate(VEHICLE, c, duration=0.01)


def _gains_overrun():
    quadlaw.UserController(reads_gains_5, np.zeros(2)).check_bounds(VEHICLE, STATES, REFS)


def _state_overrun():
    quadlaw.UserController(writes_cstate_3, np.zeros(1), state_size=2).check_bounds(VEHICLE, STATES, REFS)


def _state_overrun_in_debug_flight():
    c = quadlaw.UserController(writes_cstate_3, np.zeros(1), state_size=2, debug=True)
    quadlaw.simulate(VEHICLE, c, duration=0.01)


def _check_controller_bounds():
    quadlaw.check_controller(quadlaw.UserController(reads_gains_5, np.zeros(2)), fly=False)


def _wrong_signature():
    quadlaw.UserController(seven_arguments, np.zeros(1))


def _does_not_compile():
    quadlaw.simulate(VEHICLE, quadlaw.UserController(does_not_type, np.zeros(1)), duration=0.01)


def _non_finite_in_check():
    quadlaw.check_controller(quadlaw.UserController(nan_thrust, np.zeros(1)), fly=False)


def _simulate_without_controller():
    quadlaw.simulate(VEHICLE, None, duration=0.01)


def _command_only_without_command():
    quadlaw.Simulation(VEHICLE, None, duration=0.01).step()


def _event(**kw):
    return lambda: quadlaw.Event(**kw)


def _rotor_event_without_rotors():
    quadlaw.simulate(VEHICLE, "fl-pd", duration=0.01, events=quadlaw.Event(at=0.0, rotor=(1, 0.5)))


MISUSE = {
    "unknown kind code": (_unknown_kind, ParameterError, r"Term kind must be a registered disturbance kind code \(1 \(constant\), .*\), got 99"),
    "row shorter than its kind's head": (_short_row, ParameterError, r"Term prm of kind 'world-force' must have shape \(1 or n_vehicles, >= 4\), got \(1, 2\)"),
    "kind registered at run time": (_registered_late, ParameterError, r"disturbance kind 'mine' \(code 99\) cannot be registered at run time: disturbance_into has no compiled branch"),
    "gains against the declared layout": (_gains_against_layout, ParameterError, r"gains of controller 'user' must have 2 entries \(layout 'two gains': kp, kv\), got 3"),
    "gains function against the layout": (_gains_function_against_layout, ParameterError, r"gains of controller 'user' must have 2 entries .*, got 5"),
    "gains read past their end": (_gains_overrun, ParameterError, r"the step of controller 'user' indexes gains\[5\] out of range: gains has 2 entries"),
    "state written past state_size": (_state_overrun, ParameterError, r"the step of controller 'user' indexes cstate\[3\] out of range: cstate has 2 entries \(state_size\)"),
    "debug mode before a flight": (_state_overrun_in_debug_flight, ParameterError, r"indexes cstate\[3\] out of range: cstate has 2 entries \(state_size\)"),
    "check_controller's debug mode": (_check_controller_bounds, ControllerCheckError, r"the step of controller 'user' indexes gains\[5\] out of range"),
    "step missing an argument": (_wrong_signature, ParameterError, r"step 'seven_arguments' must take 8 arguments \(t, state, reference, params, gains, cstate, wrench, aux\) .*got 7"),
    "step that does not compile": (_does_not_compile, ParameterError, r"step 'does_not_type' does not compile as \(t, state, .*\): void\(.*\): Unknown attribute 'no_such_attribute'"),
    "non-finite output in the check": (_non_finite_in_check, ControllerCheckError, r"the step of controller 'user' writes a non-finite wrench \[nan, 0.0, 0.0, 0.0\]"),
    "simulate with controller=None": (_simulate_without_controller, ParameterError, r"controller=None \(commands only\) is for quadlaw.Simulation"),
    "command-only step without a command": (_command_only_without_command, ParameterError, r"this Simulation has no controller \(controller=None\): step\(\) needs command="),
    "event without a trigger": (_event(set={"mass": 1.0}), ParameterError, r"event 'event': give exactly one trigger, at \(s\) or when \('z < 0.1'\)"),
    "event with a bad state trigger": (_event(when="height < 1", set={"mass": 1.0}), ParameterError, r"event when must be '<state> < value' or '<state> > value' with a state of x, y, z, .*got 'height < 1'"),
    "event setting an unknown field": (_event(at=1.0, set={"weight": 1.0}), ParameterError, r"event set: 'weight' is not a QuadParams field"),
    "event setting the rotor geometry": (_event(at=1.0, scale={"k_thrust": 0.5}), ParameterError, r"event scale: 'k_thrust' is fixed for the flight .* rotor=\(index, factor\)"),
    "event rotor out of range": (_event(at=1.0, rotor=(4, 0.5)), ParameterError, r"event rotor must be \(index 0-3, thrust factor in \[0, 1\]\), got \(4, 0.5\)"),
    "event that changes nothing": (_event(at=1.0), ParameterError, r"event 'at 1 s' changes nothing: give set, scale or rotor"),
    "rotor event under ideal actuators": (_rotor_event_without_rotors, ParameterError, r"event 'at 0 s': a rotor's thrust \(rotor=\) needs actuators='rotors'"),
}


@pytest.mark.parametrize("case", list(MISUSE))
def test_misuse_is_refused_in_one_line(case):
    action, error, line = MISUSE[case]
    with pytest.raises(error) as info:
        action()
    message = str(info.value)
    assert "\n" not in message, message
    assert re.search(line, message), message


def test_the_flights_behind_the_table_fly_when_used_right():
    """The table's steps are refused for their fault only: the same shapes used right fly."""
    ok = quadlaw.UserController(writes_cstate_3, np.zeros(1), state_size=4, debug=True)
    assert quadlaw.simulate(VEHICLE, ok, duration=0.05).success[0]
    quadlaw.UserController(reads_gains_5, np.zeros(6)).check_bounds(VEHICLE, STATES, REFS)
    quadlaw.UserController(hover_step, np.zeros(2), layout=GAINS)


def test_non_finite_controller_output_is_reported_as_such():
    res = quadlaw.simulate(VEHICLE, quadlaw.UserController(nan_thrust, np.zeros(1)), duration=0.1)
    assert res.reason[0] == Reason.CONTROL and res.t_diverged[0] == 0.0
    assert res.message[0] == "diverged at t = 0.000 s because the controller's output (the commanded wrench) is not finite"

    class NanPython(quadlaw.PythonController):
        def compute(self, t, state, reference):
            w = np.tile(HOVER, (state.shape[0], 1))
            w[:, 0] = np.nan if t >= 0.05 else w[:, 0]
            return w

    res = quadlaw.simulate(VEHICLE, NanPython(), duration=0.1)
    assert res.reason[0] == Reason.CONTROL and res.t_diverged[0] == pytest.approx(0.05)


def test_one_compile_and_one_notice_per_step_function(monkeypatch):
    heard: list[str] = []
    monkeypatch.setattr(quadlaw._compile, "LISTENERS", [heard.append])

    @numba.njit
    def fresh_step(t, state, reference, params, gains, cstate, wrench, aux):
        wrench[0] = params[quadlaw.kernels.P_MASS] * params[quadlaw.kernels.P_G]

    for _ in range(3):
        c = quadlaw.UserController(fresh_step, np.zeros(1))
        assert quadlaw.simulate(VEHICLE, c, duration=0.01).success[0]
    notices = [ln for ln in heard if "fresh_step" in ln]
    assert notices == ["compiling the step 'fresh_step' of a UserController (once per process)"], heard
    assert quadlaw.UserController(fresh_step, np.zeros(2)).function is c.function


def _unboxed_at_once(function, threads: int = 4) -> set[int]:
    """The addresses ``threads`` threads get by unboxing ``function`` at the same moment, as the
    loop's worker threads do when a flight's kernel is already compiled for its type."""
    import threading

    start, got = threading.Barrier(threads), []

    def unbox():
        start.wait()
        got.append(function.__wrapper_address__())

    workers = [threading.Thread(target=unbox) for _ in range(threads)]
    for w in workers:
        w.start()
    for w in workers:
        w.join()
    return set(got)


def test_threads_unboxing_one_new_function_compile_and_announce_it_once(monkeypatch):
    heard: list[str] = []
    monkeypatch.setattr(quadlaw._compile, "LISTENERS", [heard.append])
    lay = quadlaw.Layout("push", [quadlaw.Field("f", 1, "N")])

    @numba.njit(nogil=True)
    def racing_push(t, state, wrench, rotor_speed, vehicle, params, dstate, out):
        out[0] = params[0]

    @numba.njit
    def racing_step(t, state, reference, params, gains, cstate, wrench, aux):
        wrench[0] = params[quadlaw.kernels.P_MASS] * params[quadlaw.kernels.P_G]

    for function, name in [(quadlaw.UserDisturbance(racing_push, lay, dict(f=0.1)).function, "racing_push"),
                           (quadlaw.UserController(racing_step, np.zeros(1)).function, "racing_step")]:
        assert len(_unboxed_at_once(function)) == 1
        assert [ln for ln in heard if name in ln and ln.startswith("compiling")] == [
            f"compiling {function.what} (once per process)"], heard


def test_a_plain_notice_is_one_write(capsys, monkeypatch):
    """Two threads' notices never run together on one line: each line is one write."""
    monkeypatch.setattr(quadlaw._compile, "LISTENERS", [])
    monkeypatch.setattr(quadlaw._compile.LOG, "hasHandlers", lambda: False)
    writes: list[str] = []
    import sys

    monkeypatch.setattr(sys.stderr, "write", writes.append)
    quadlaw._compile.say("compiled in 0.2 s")
    assert writes == ["quadlaw: compiled in 0.2 s\n"]


def test_command_only_simulation_flies_the_commands():
    """controller=None: a constant thrust 1.1 m g from rest lifts z by 0.05 g t^2 (RK4 is exact
    on this quadratic), and the result names no controller's gains."""
    sim = quadlaw.Simulation(VEHICLE, None, duration=0.2, save_every=0)
    sim.step(100, command=[1.1 * VEHICLE.hover_thrust, 0.0, 0.0, 0.0])
    t = sim.t
    assert t == pytest.approx(0.1)
    assert sim.state[0, 2] == pytest.approx(0.05 * VEHICLE.g * t * t, rel=1e-9)
    assert np.all(sim.state[0, [0, 1, 3, 4, 5]] == 0.0)


def test_kind_names_are_kebab_case_and_old_names_warn():
    for kind in KINDS:
        assert re.fullmatch(r"[a-z0-9]+(-[a-z0-9]+)*", kind.name), kind.name
    for old, new in [("wind drag", "wind-drag"), ("sum of sines", "sum-of-sines"), ("world force", "world-force"),
                     ("body torque", "body-torque")]:
        with pytest.warns(DeprecationWarning, match=f"use '{new}'"):
            assert KINDS.by_name(old) is KINDS.by_name(new)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        KINDS.by_name("state-sine")
