"""Diverged and crashed runs are counted apart: no summary averages their NaN metrics into a
number that looks like a result, and no summary lets them drag a mean towards 0."""

from __future__ import annotations

import types

import numpy as np
import pandas as pd
import pytest

import quadlaw
from quadlaw.studies.report import summary as study_summary
from quadlaw.studies.tune import cost_of


@pytest.fixture(scope="module")
def mixed():
    """Vehicle 0 flies, 1 tips over at once, 2 hits the floor too fast."""
    x0 = np.zeros((3, 12))
    x0[:, 2] = 1.0
    x0[1, 9] = 100.0
    x0[2, 2], x0[2, 8] = 0.05, -6.0
    res = quadlaw.simulate(quadlaw.preset("paper"), "fl-pd", quadlaw.references.Hover(position=(0, 0, 1)),
                           duration=1.0, initial_state=x0, save_every=0, floor=True)
    assert list(res.status) == ["ok", "diverged", "crashed"]
    return res


def test_result_summary_means_are_over_the_vehicles_ok(mixed):
    text = mixed.summary()
    assert "3 vehicle(s), 1 diverged, 1 crashed" in text
    assert "(over the 1 vehicle(s) ok)" in text
    row = next(line for line in text.splitlines() if line.split()[:1] == ["rmse"])
    mean, lo, hi = (float(v) for v in row.split()[2:5])
    assert mean == lo == hi == pytest.approx(mixed.metrics["rmse"][0], rel=1e-3)
    assert np.isnan(mixed.metrics["rmse"][1:]).all()  # the stopped vehicles carry NaN, not 0


def test_study_summary_and_tuning_cost_count_diverged_runs_apart():
    df = pd.DataFrame({
        "controller": ["a"] * 4,
        "status": ["ok", "ok", "diverged", "crashed"],
        "reason": ["none", "none", "tilt", "crash"],
        "success": [True, True, False, False],
        "rmse": [0.2, 0.4, np.nan, np.nan],
    })
    study = types.SimpleNamespace(metrics=("rmse",), confidence=0.95)
    row = study_summary(df, study).iloc[0]
    assert row["runs"] == 4 and row["diverged"] == 2 and row["successes"] == 2
    assert row["rmse_median"] == pytest.approx(0.3)  # over the two survivors only
    cost, terms = cost_of(df, {"rmse": 1.0, "diverged": 10.0})
    assert terms["rmse"] == pytest.approx(0.3) and terms["diverged"] == pytest.approx(0.5)
    assert cost == pytest.approx(0.3 + 10.0 * 0.5)
