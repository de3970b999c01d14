"""Results you can look at: SimResult.plot, quadlaw.compare, the short repr, the notebook
HTML and the summary with units."""

from __future__ import annotations

import base64
import re

import numpy as np
import pytest

import quadlaw
from quadlaw.references import Circle, Step
from quadlaw.report import controller_color
from quadlaw.report.plots import SIGNALS, panels_of


@pytest.fixture(scope="module")
def batch(paper):
    x0 = np.zeros((2, 12))
    x0[1, 3], x0[1, 9] = np.radians(80.0), 30.0  # tips over at once
    return quadlaw.simulate(paper, "fl-pd", Circle(radius=0.5), duration=0.5, initial_state=x0)


@pytest.fixture(scope="module")
def step_results(paper):
    return [quadlaw.simulate(paper, c, Step(end=(4.6, 0, 0)), duration=1.0) for c in ("fl-pd", "pid")]


def _lines(ax):
    return [ln for ln in ax.get_lines() if not ln.get_label().startswith("_") or ln.get_label() == "_commanded"]


def test_plot_draws_the_logged_series(batch):
    fig = batch.plot()
    axes = fig.axes
    assert len(axes) == panels_of(SIGNALS) == 13
    x = batch.state[0]
    by_label = {ln.get_label(): ln for ln in axes[0].get_lines()}
    assert np.array_equal(by_label["vehicle"].get_ydata(), x[:, 0])
    assert np.array_equal(by_label["reference"].get_ydata(), batch.reference_of(0)[:, 0, 0])
    att = {ln.get_label(): ln for ln in axes[7].get_lines()}  # theta
    assert np.allclose(att["vehicle"].get_ydata(), np.degrees(x[:, 4]))
    assert np.allclose(att["commanded"].get_ydata(), np.degrees(batch.attitude_cmd[0, :, 1]), equal_nan=True)
    thrust = {ln.get_label(): ln for ln in axes[9].get_lines()}
    assert np.array_equal(thrust["vehicle"].get_ydata(), batch.wrench_applied[0, :, 0])
    assert [t.get_text() for t in fig.legends[0].get_texts()] == ["vehicle", "reference", "commanded"]
    assert "(m)" in axes[0].get_ylabel() and "(N m)" in axes[-1].get_ylabel()


def test_plot_marks_the_divergence_and_overlays_into_given_axes(batch):
    fig = batch.plot(("position", "thrust"), vehicle=1)
    assert len(fig.axes) == 4
    vlines = [ln for ln in fig.axes[0].get_lines() if np.ptp(ln.get_xdata()) == 0]
    assert vlines and vlines[0].get_xdata()[0] == pytest.approx(batch.t_diverged[1])
    assert "diverged at t = " in fig.get_suptitle()
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert f"diverged at t = {batch.t_diverged[1]:.3g} s" in legend
    crosses = [ln for ln in fig.axes[0].get_lines() if ln.get_marker() == "x"]
    x = batch.state[1, :, 0]
    assert crosses and crosses[0].get_ydata()[0] == x[np.flatnonzero(np.isfinite(x))[-1]]
    again = batch.plot(("position", "thrust"), vehicle=0, ax=fig.axes)
    assert again is fig and len(fig.axes) == 4
    single = batch.plot("thrust", ax=fig.axes[3])
    assert single is fig


def test_plot_refuses_bad_input(batch, paper):
    with pytest.raises(quadlaw.ParameterError, match="allowed: position, error, attitude, thrust, torque"):
        batch.plot(("position", "speed"))
    with pytest.raises(quadlaw.ParameterError, match="vehicle"):
        batch.plot(vehicle=2)
    with pytest.raises(quadlaw.ParameterError, match="ax must be 3"):
        batch.plot("position", ax=batch.plot("thrust").axes)
    bare = quadlaw.simulate(paper, "fl-pd", "hover", duration=0.05, save_every=0)
    with pytest.raises(quadlaw.ParameterError, match="save_every=0"):
        bare.plot()
    with pytest.raises(quadlaw.ParameterError, match="save_every=0"):
        quadlaw.compare([bare])


def test_compare_one_colour_per_controller(step_results):
    fig = quadlaw.compare(step_results, signals=("position", "error"))
    assert len(fig.axes) == 6
    lines = {ln.get_label(): ln for ln in fig.axes[0].get_lines()}
    assert lines["fl-pd"].get_color() == controller_color("fl-pd")
    assert lines["pid"].get_color() == controller_color("pid")
    assert np.array_equal(lines["pid"].get_ydata(), step_results[1].state[0, :, 0], equal_nan=True)  # it diverges
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert legend[:3] == ["fl-pd", "reference", "pid"]
    twice = quadlaw.compare([step_results[0], step_results[0]], signals="error")
    labels = [ln.get_label() for ln in twice.axes[0].get_lines()]
    assert labels[:2] == ["fl-pd", "fl-pd #2"]
    named = quadlaw.compare({"a": step_results[0], "b": step_results[1]}, signals="thrust")
    assert [t.get_text() for t in named.legends[0].get_texts()][:2] == ["a", "b"]
    with pytest.raises(quadlaw.ParameterError, match="labels"):
        quadlaw.compare(step_results, labels=["only one"])
    with pytest.raises(quadlaw.ParameterError, match="results"):
        quadlaw.compare([])


def test_repr_is_short(batch, paper):
    text = repr(batch)
    assert "\n" not in text and len(text) < 160
    assert "2 vehicle(s)" in text and "fl-pd" in text and "1 diverged" in text
    bare = quadlaw.simulate(paper, "pid", "hover", duration=0.05, save_every=0, n_vehicles=4)
    assert "4 vehicle(s)" in repr(bare) and "save_every=0" in repr(bare)


def test_repr_html_has_status_metrics_with_units_and_a_png(batch, paper):
    html = batch._repr_html_()
    assert "1 diverged" in html and "vehicle 1: diverged at t = " in html
    assert "<td>rmse</td><td>m</td>" in html and "<td>iae</td><td>m s</td>" in html
    png = base64.b64decode(re.search(r"data:image/png;base64,([A-Za-z0-9+/=]+)", html).group(1))
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    bare = quadlaw.simulate(paper, "fl-pd", "hover", duration=0.05, save_every=0)
    assert "<img" not in bare._repr_html_() and "rmse" in bare._repr_html_()


def test_summary_keeps_its_first_lines_and_adds_metrics_with_units(batch):
    lines = batch.summary().splitlines()
    assert lines[0] == "2 vehicle(s), 1 diverged"
    assert lines[1] == f"  vehicle 1: {batch.message[1]}"
    assert lines[2] == "fl-pd, 0.5 s, dt 1 ms, ideal actuators"
    rmse = next(l for l in lines if l.split()[:1] == ["rmse"])
    assert rmse.split()[1] == "m" and float(rmse.split()[2]) == pytest.approx(batch.metrics["rmse"][0], rel=1e-3)
    assert any(l.split()[:3] == ["iae", "m", "s"] for l in lines)
