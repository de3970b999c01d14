"""The fixed-step RK4 loop: exact solutions, conservation laws and convergence order."""

from __future__ import annotations

import numpy as np
import pytest

import quadlaw
from quadlaw.references import Hover

from test_model import rotation_and_derivatives, vee


def _spin_state(rates_deg=(40.0, -25.0, 60.0)):
    s = np.zeros(12)
    s[2] = 100.0
    s[3:6] = np.radians([10.0, -15.0, 30.0])
    s[9:12] = np.radians(rates_deg)
    return s


def _momentum_and_energy(states, J):
    L, E = [], []
    for s in states:
        R, Rd, _ = rotation_and_derivatives(s[3:6], s[9:12], np.zeros(3))
        w = vee(R.T @ Rd)
        L.append(R @ J @ w)
        E.append(0.5 * w @ J @ w)
    return np.array(L), np.array(E)


def test_free_fall_is_exact(paper, constant_wrench):
    s0 = np.zeros(12)
    s0[2], s0[6], s0[8] = 500.0, 1.0, 2.0
    res = quadlaw.simulate(
        paper, constant_wrench([0, 0, 0, 0]), Hover(), duration=2.0, initial_state=s0, save_every=10,
        bounds=quadlaw.DivergenceBounds(speed=100.0),
    )
    t = res.t
    z = 500.0 + 2.0 * t - 0.5 * paper.g * t**2
    assert res.success[0]
    assert np.allclose(res.state[0, :, 2], z, rtol=0, atol=1e-9)
    assert np.allclose(res.state[0, :, 0], t, atol=1e-12)


@pytest.mark.parametrize("vehicle", ["paper", "asymmetric"])
def test_torque_free_body_conserves_momentum_and_energy(vehicle, request, constant_wrench):
    p = request.getfixturevalue(vehicle)
    res = quadlaw.simulate(
        p, constant_wrench([0, 0, 0, 0]), Hover(), duration=2.0, initial_state=_spin_state(),
        save_every=20, bounds=quadlaw.DivergenceBounds(speed=100.0),
    )
    states = res.state[0]
    assert np.abs(np.cos(states[:, 3])).min() > 0.5  # far from the Euler singularity
    L, E = _momentum_and_energy(states, np.array(p.inertia))
    assert np.abs(L - L[0]).max() / np.linalg.norm(L[0]) < 1e-9
    assert np.abs(E - E[0]).max() / E[0] < 1e-9
    # not trivially constant: the body really tumbles
    assert np.ptp(states[:, 5]) > 0.5


def test_rk4_error_shrinks_16x_when_dt_halves(asymmetric, constant_wrench):
    ctrl = constant_wrench([asymmetric.hover_thrust * 1.05, 2e-4, -3e-4, 1e-4])
    s0 = _spin_state((120.0, -80.0, 150.0))
    kw = dict(duration=1.0, initial_state=s0, save_every=0)
    ref = quadlaw.simulate(asymmetric, ctrl, Hover(), dt=1.0 / 8000, **kw).final_state[0]
    errs = []
    for dt in (1 / 125, 1 / 250, 1 / 500):
        x = quadlaw.simulate(asymmetric, ctrl, Hover(), dt=dt, **kw).final_state[0]
        errs.append(np.abs(x - ref).max())
    ratios = [errs[0] / errs[1], errs[1] / errs[2]]
    assert all(abs(r - 16.0) <= 1.5 for r in ratios), (errs, ratios)


def test_matches_adaptive_scipy_reference(paper):
    from quadlaw.references import Circle
    from quadlaw.sim.accuracy import simulate_adaptive

    ctrl = quadlaw.make_controller("fl-pd")
    ts, xs = simulate_adaptive(paper, ctrl, Circle(), duration=0.25)
    res = quadlaw.simulate(paper, ctrl, Circle(), duration=0.25)
    assert np.abs(res.state[0] - xs).max() < 1e-9
