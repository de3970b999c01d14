"""Tests of quadlaw.metrics against analytic responses and python-control."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from quadlaw.errors import ParameterError
from quadlaw.metrics import (
    StepInfo,
    chattering_index,
    control_effort,
    iae,
    max_error,
    rmse,
    step_info,
    time_fraction,
    time_true,
    tracking_metrics,
)

CASES = [(z, w) for z in (0.2, 0.5, 0.7) for w in (1.0, 3.0)]


def second_order(t, zeta, wn):
    wd = wn * math.sqrt(1 - zeta**2)
    return 1 - np.exp(-zeta * wn * t) * (
        np.cos(wd * t) + zeta / math.sqrt(1 - zeta**2) * np.sin(wd * t)
    )


def settle_horizon(zeta, wn, thr=0.02):
    """Time after which the envelope stays inside the band (|y-1| <= env)."""
    return math.log(1 / (thr * math.sqrt(1 - zeta**2))) / (zeta * wn)


# ----------------------------------------------------------------------------- step_info
@pytest.mark.parametrize("zeta,wn", CASES)
def test_second_order_analytic(zeta, wn):
    dt = 1e-4
    t_env = settle_horizon(zeta, wn)
    t = np.arange(0.0, 1.3 * t_env + 1.0, dt)
    y = second_order(t, zeta, wn)
    info = step_info(t, y, y_final=1.0)
    wd = wn * math.sqrt(1 - zeta**2)

    mp = 100 * math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2))
    assert info.overshoot == pytest.approx(mp, rel=1e-3)
    assert info.peak_time == pytest.approx(math.pi / wd, abs=2 * dt)
    assert info.peak == pytest.approx(1 + mp / 100, rel=1e-6)
    assert info.undershoot == 0.0
    assert info.settled

    # rise time: y is monotone on [0, pi/wd]
    f = lambda s, lev: float(second_order(np.array(s), zeta, wn)) - lev  # noqa: E731
    t10 = brentq(f, 0.0, math.pi / wd, args=(0.1,), xtol=1e-12)
    t90 = brentq(f, 0.0, math.pi / wd, args=(0.9,), xtol=1e-12)
    assert info.rise_time == pytest.approx(t90 - t10, abs=1e-6)

    # settling time: last root of |y - 1| - 0.02, located on a grid 10x finer, then brentq
    g = lambda s: abs(float(second_order(np.array(s), zeta, wn)) - 1) - 0.02  # noqa: E731
    tf = np.arange(0.0, t_env + 1.0, dt / 10)
    gf = np.abs(second_order(tf, zeta, wn) - 1) - 0.02
    k = int(np.flatnonzero(gf > 0)[-1])
    ts_exact = brentq(g, tf[k], tf[k + 1], xtol=1e-12)
    assert info.settling_time == pytest.approx(ts_exact, abs=2 * dt)
    assert info.steady_state_error == pytest.approx(abs(1 - y[-1]))


def test_first_order():
    tau, dt = 0.7, 1e-3
    t = np.arange(0.0, 10 * tau, dt)
    y = 1 - np.exp(-t / tau)
    info = step_info(t, y, y_final=1.0)
    assert info.overshoot == 0.0
    assert info.undershoot == 0.0
    assert info.rise_time == pytest.approx(tau * math.log(9), abs=1e-6)
    assert info.settling_time == pytest.approx(tau * math.log(50), abs=1e-6)
    assert info.settled


def test_time_offset_and_initial_value():
    """Times are measured from t[0]; levels are relative to y_initial."""
    tau, dt = 0.5, 1e-3
    s = np.arange(0.0, 8.0, dt)
    info = step_info(s + 3.0, 2.0 + 3.0 * (1 - np.exp(-s / tau)), y_final=5.0)
    assert info.rise_time == pytest.approx(tau * math.log(9), abs=1e-6)
    assert info.settling_time == pytest.approx(tau * math.log(50), abs=1e-6)
    assert info.overshoot == 0.0


def test_never_rises_and_zero_step():
    t = np.linspace(0.0, 1.0, 101)
    info = step_info(t, 0.5 * t, y_final=1.0, y_initial=0.0)
    assert math.isnan(info.rise_time)
    assert math.isnan(info.settling_time)
    assert not info.settled
    assert info.steady_state_error == pytest.approx(0.5)
    flat = step_info(t, np.ones_like(t))
    assert isinstance(flat, StepInfo)
    assert math.isnan(flat.overshoot) and math.isnan(flat.rise_time)
    assert math.isnan(flat.settling_time) and math.isnan(flat.peak_time)


def test_never_leaves_band():
    t = np.linspace(0.0, 1.0, 11)
    y = np.array([0.0] + [1.0] * 10)
    info = step_info(t, y, y_final=1.0, y_initial=0.0)
    # leaves the band on the first segment: crosses |e| = 0.02 at 0.98 of it
    assert info.settling_time == pytest.approx(0.098)
    info2 = step_info(t, np.full(11, 1.005), y_final=1.0, y_initial=0.0)
    assert info2.settling_time == 0.0 and info2.settled


def test_undershoot_nonminimum_phase():
    t = np.linspace(0.0, 20.0, 20001)
    # -1 + 1: tf([-1, 1], [1, 1, 1]) dips negative first
    import control

    _, y = control.step_response(control.tf([-1, 1], [1, 1, 1]), T=t)
    ours = step_info(t, y, y_final=1.0, y_initial=0.0)
    ref = control.step_info(y, T=t, yfinal=1.0)
    assert ours.undershoot == pytest.approx(ref["Undershoot"], abs=0.05)
    assert ours.undershoot > 20
    assert ours.overshoot == pytest.approx(ref["Overshoot"], abs=0.05)


@pytest.mark.parametrize(
    "zeta,wn,dt,yfinal",
    [(0.2, 1.0, 0.01, 1.0), (0.5, 3.0, 0.005, 1.0), (0.7, 2.0, 0.02, None), (0.35, 1.5, 0.01, None)],
)
def test_against_python_control(zeta, wn, dt, yfinal):
    control = pytest.importorskip("control")
    sys = control.tf([wn**2], [1, 2 * zeta * wn, wn**2])
    t = np.arange(0.0, 1.5 * settle_horizon(zeta, wn) + 2.0, dt)
    resp = control.step_response(sys, T=t)
    y = np.asarray(resp.outputs).ravel()
    ref = control.step_info(y, T=resp.time, yfinal=yfinal)
    ours = step_info(resp.time, y, y_final=yfinal, y_initial=0.0)
    assert ours.overshoot == pytest.approx(ref["Overshoot"], abs=0.05)
    assert ours.rise_time == pytest.approx(ref["RiseTime"], abs=dt)
    assert ours.settling_time == pytest.approx(ref["SettlingTime"], abs=dt)
    assert ours.peak_time == pytest.approx(ref["PeakTime"], abs=dt)
    assert ours.peak == pytest.approx(ref["Peak"], rel=1e-9)


@pytest.mark.parametrize("zeta,wn", [(0.2, 1.0), (0.5, 3.0)])
def test_negative_step_mirrors_positive(zeta, wn):
    t = np.arange(0.0, 1.3 * settle_horizon(zeta, wn), 1e-3)
    y = second_order(t, zeta, wn)
    pos = step_info(t, y, y_final=1.0)
    neg = step_info(t, 1.0 - y, y_final=0.0)  # step from 1 down to 0
    assert neg.overshoot == pytest.approx(pos.overshoot, rel=1e-12)
    assert neg.overshoot > 1.0
    assert neg.rise_time == pytest.approx(pos.rise_time, abs=1e-12)
    assert neg.settling_time == pytest.approx(pos.settling_time, abs=1e-12)
    assert neg.peak_time == pos.peak_time
    assert neg.peak == pytest.approx(1.0 - pos.peak)
    # and a negative step from 0 to -2
    neg2 = step_info(t, -2.0 * y, y_final=-2.0)
    assert neg2.overshoot == pytest.approx(pos.overshoot, rel=1e-12)


# ----------------------------------------------------------------------------- error metrics
def test_rmse_constant_and_vector():
    t = np.linspace(0.0, 3.0, 31)
    assert rmse(t, np.full(31, -2.5)) == pytest.approx(2.5)
    e = np.tile([3.0, 4.0, 0.0], (31, 1))
    assert rmse(t, e) == pytest.approx(5.0)
    assert max_error(t, e) == pytest.approx(5.0)
    assert iae(t, e) == pytest.approx(15.0)


def test_rmse_sine_and_iae_abs_sine():
    w = 2.5
    period = 2 * math.pi / w
    t = np.linspace(0.0, 3 * period, 30001)
    assert rmse(t, np.sin(w * t)) == pytest.approx(1 / math.sqrt(2), rel=1e-6)
    t1 = np.linspace(0.0, period, 20001)
    assert iae(t1, np.sin(w * t1)) == pytest.approx(4 / w, rel=1e-6)
    assert max_error(t1, np.sin(w * t1)) == pytest.approx(1.0, rel=1e-6)


def test_windows():
    t = np.linspace(0.0, 4.0, 401)
    e = np.where(t < 1.0, 10.0, 0.5)
    assert rmse(t, e, t_start=1.0) == pytest.approx(0.5)
    assert max_error(t, e, t_start=1.5, t_end=3.0) == pytest.approx(0.5)
    assert iae(t, e, t_start=2.0, t_end=3.0) == pytest.approx(0.5)
    # window ends between samples: the signal is interpolated there
    tc = np.array([0.0, 1.0, 2.0])
    assert iae(tc, np.array([0.0, 2.0, 2.0]), t_start=0.5, t_end=1.5) == pytest.approx(
        0.5 * (1.0 + 2.0) * 0.5 + 2.0 * 0.5
    )
    # sine over whole periods inside a longer record
    w = 2 * math.pi
    t2 = np.linspace(0.0, 5.0, 50001)
    assert rmse(t2, np.sin(w * t2), t_start=1.0, t_end=3.0) == pytest.approx(1 / math.sqrt(2), rel=1e-6)
    assert math.isnan(rmse(t, e, t_start=2.0, t_end=2.0))
    assert iae(t, e, t_start=2.0, t_end=2.0) == 0.0


def test_non_uniform_sampling():
    rng = np.random.default_rng(0)
    tu = np.linspace(0.0, 4.0, 40001)
    tn = np.unique(np.concatenate(([0.0, 4.0], rng.uniform(0.0, 4.0, 30000))))
    f = lambda s: np.exp(-s) * np.cos(3 * s) + 0.2 * s  # noqa: E731
    ru, rn = rmse(tu, f(tu)), rmse(tn, f(tn))
    assert rn == pytest.approx(ru, rel=1e-4)
    assert iae(tn, f(tn), 0.5, 3.5) == pytest.approx(iae(tu, f(tu), 0.5, 3.5), rel=1e-4)
    # a naive per-sample mean would be biased by clustering the samples
    tc = np.concatenate((np.linspace(0.0, 1.0, 1001), np.linspace(1.01, 2.0, 11)))
    ec = np.where(tc <= 1.0, 1.0, 3.0)
    assert rmse(tc, ec) == pytest.approx(math.sqrt((1.0 + 0.01 * 5.0 + 0.99 * 9.0) / 2.0))


def test_tracking_metrics():
    t = np.linspace(0.0, 2.0, 201)
    ref = np.column_stack((np.sin(t), np.cos(t), t))
    pos = ref + np.array([0.0, 0.3, 0.4])
    m = tracking_metrics(t, pos, ref)
    assert set(m) == {"rmse", "iae", "max_error"}
    assert m["rmse"] == pytest.approx(0.5)
    assert m["iae"] == pytest.approx(1.0)
    assert m["max_error"] == pytest.approx(0.5)
    with pytest.raises(ParameterError, match="reference_position"):
        tracking_metrics(t, pos, ref[:, :2])


# ----------------------------------------------------------------------------- commands
def test_control_effort():
    t = np.linspace(0.0, 1.0, 1001)
    u = np.column_stack((3.0 * np.ones_like(t), 4.0 * np.ones_like(t)))
    peak, r = control_effort(t, u)
    assert peak == pytest.approx(5.0) and r == pytest.approx(5.0)
    peak, r = control_effort(t, -2.0 * np.sin(2 * math.pi * t))
    assert peak == pytest.approx(2.0, rel=1e-5) and r == pytest.approx(math.sqrt(2.0), rel=1e-6)


@pytest.mark.parametrize("a,f", [(1.0, 1.0), (0.5, 3.0), (2.0, 7.0)])
def test_chattering_square_wave(a, f):
    n_periods = 5
    t = np.linspace(0.0, n_periods / f, 100001)
    u = a * np.sign(np.cos(2 * math.pi * f * t))
    assert chattering_index(t, u) == pytest.approx(4 * a * f, rel=1e-9)
    # vector: per-component variations add
    uv = np.column_stack((u, -u, np.ones_like(u)))
    assert chattering_index(t, uv) == pytest.approx(8 * a * f, rel=1e-9)


def test_chattering_constant_and_window():
    t = np.linspace(0.0, 2.0, 201)
    assert chattering_index(t, np.full(201, 4.2)) == 0.0
    ramp = 3.0 * t
    assert chattering_index(t, ramp) == pytest.approx(3.0)
    assert chattering_index(t, ramp, t_start=0.505, t_end=1.505) == pytest.approx(3.0)


def test_time_true_and_fraction():
    t = np.linspace(0.0, 10.0, 1001)
    flag = (t >= 2.0) & (t < 5.0)
    assert time_true(t, flag) == pytest.approx(3.0)
    assert time_fraction(t, flag) == pytest.approx(0.3)
    assert time_fraction(t, flag, t_start=2.0, t_end=4.0) == pytest.approx(1.0)
    assert time_fraction(t, flag, t_start=4.0, t_end=6.0) == pytest.approx(0.5)
    # non-uniform: a long true interval with few samples weighs by time
    tn = np.array([0.0, 0.1, 0.2, 0.3, 10.0])
    fn = np.array([0, 0, 0, 1, 0])
    assert time_fraction(tn, fn) == pytest.approx(0.97)
    # (K, d) flags: any component
    f2 = np.column_stack((flag, np.zeros_like(flag)))
    assert time_true(t, f2) == pytest.approx(3.0)
    with pytest.raises(ParameterError, match="flag"):
        time_true(t, flag[:-1])


# ----------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("fn", [rmse, iae, max_error, chattering_index, control_effort])
def test_bad_t(fn):
    e = np.zeros(4)
    with pytest.raises(ParameterError, match="t must be strictly increasing"):
        fn(np.array([0.0, 1.0, 1.0, 2.0]), e)
    with pytest.raises(ParameterError, match="t must be strictly increasing"):
        fn(np.array([0.0, 2.0, 1.0, 3.0]), e)
    with pytest.raises(ParameterError, match="t must be finite"):
        fn(np.array([0.0, np.nan, 1.0, 2.0]), e)
    with pytest.raises(ParameterError, match="t must be a non-empty 1-D"):
        fn(np.zeros((4, 1)), e)
    name = "u" if fn in (chattering_index, control_effort) else "error"
    with pytest.raises(ParameterError, match=rf"^{name} must have len\(t\) = 4"):
        fn(np.arange(4.0), np.zeros(5))
    with pytest.raises(ParameterError, match=rf"^{name} must have shape"):
        fn(np.arange(4.0), np.zeros((4, 2, 2)))


def test_bad_window_and_step_args():
    t = np.arange(5.0)
    with pytest.raises(ParameterError, match="t_start"):
        rmse(t, np.zeros(5), t_start=-1.0)
    with pytest.raises(ParameterError, match="t_end"):
        rmse(t, np.zeros(5), t_end=9.0)
    with pytest.raises(ParameterError, match="t_end must be >= t_start"):
        rmse(t, np.zeros(5), t_start=3.0, t_end=2.0)
    with pytest.raises(ParameterError, match="t_start must be finite"):
        iae(t, np.zeros(5), t_start=float("nan"))
    with pytest.raises(ParameterError, match=r"^y must have"):
        step_info(t, np.zeros(6))
    with pytest.raises(ParameterError, match=r"^y must have shape"):
        step_info(t, np.zeros((5, 2)))
    with pytest.raises(ParameterError, match="settling_threshold"):
        step_info(t, t, settling_threshold=0.0)
    with pytest.raises(ParameterError, match="rise_limits"):
        step_info(t, t, rise_limits=(0.9, 0.1))
    with pytest.raises(ParameterError, match="t must be strictly increasing"):
        step_info(t[::-1], t)


def test_nonfinite_signal_is_data():
    t = np.arange(5.0)
    e = np.array([0.0, 1.0, np.nan, 1.0, 0.0])
    assert math.isnan(rmse(t, e))
    info = step_info(t, e, y_final=1.0)
    assert math.isnan(info.overshoot) and not info.settled
