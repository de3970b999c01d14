"""quadlaw.roc (region-of-convergence maps on the batched simulator) and
quadlaw.control.linear (hover margins with python-control)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import quadlaw
from quadlaw import roc
from quadlaw.control.linear import hover_analysis
from quadlaw.references import Step
from quadlaw.registry import CONTROLLERS


@pytest.fixture(scope="module")
def paper():
    return quadlaw.preset("paper")


def test_step_map_cells_are_single_flights(paper):
    m = roc.step_map(paper, "fl-pd", "fl-pd", sizes=[0.5, 4.0], elevations=[0.0, 60.0], duration=4.0, tolerance=0.05)
    assert m.survived.shape == (2, 2) and m.rows.tolist() == [0.5, 4.0]
    for i, s in enumerate(m.rows):
        for j, el in enumerate(m.cols):
            e = math.radians(el)
            r = quadlaw.simulate(paper, "fl-pd", Step(end=(s * math.cos(e), 0.0, s * math.sin(e))), duration=4.0,
                                 save_every=0)
            assert bool(r.diverged[0]) == bool(m.diverged[i, j])
            assert bool(m.survived[i, j]) == bool(r.success[0] and r.metrics["final_error"][0] < 0.05)


def test_initial_condition_map_and_refinement(paper):
    m = roc.initial_condition_map(paper, "pid", "pid", tilts=[0.0, 40.0], speeds=[0.0, 5.0], duration=3.0)
    assert m.survived[0, 0] and m.kind == "initial"
    r = roc.refine_boundary(m, paper, CONTROLLERS.create("pid"), rounds=1, points=2)
    assert r.boundary.shape == (2,)


def test_hover_analysis_is_stable_with_margins(paper):
    for name in ("fl-pd", "pid", "pid-ff", "se3"):
        a = hover_analysis(CONTROLLERS.create(name), paper, name)
        assert a.stable, name
        assert len(a.loops) == 4 and all(m.phase_margin > 30.0 for m in a.loops), name
        assert all(m.delay_margin > 0.005 for m in a.loops), name
    # fl-pd's closed loop at hover has its design poles: -omega_pos (position), -omega_att (attitude)
    a = hover_analysis(CONTROLLERS.create("fl-pd"), paper)
    assert np.isclose(a.slowest_pole.real, -2.5, atol=1e-4)
    # pid's integrals add three states, with the placed pole at -omega_pos / 5
    p = hover_analysis(CONTROLLERS.create("pid"), paper)
    assert p.poles.size == 15 and np.isclose(p.slowest_pole.real, -0.5, atol=1e-4)
