"""The second plant, the rigid body on SO(3) (``plant="so3"``): the same motion as the Euler
plant where both exist, conservation when torque-free, and a 360-degree roll the Euler plant
cannot fly."""

from __future__ import annotations

import numpy as np
import pytest

import quadlaw
from quadlaw.model import rotation
from quadlaw.plant_so3 import euler_state, so3_state
from quadlaw.references import Circle, Hover, Step


def _rotation_q(q: np.ndarray) -> np.ndarray:
    qw, qx, qy, qz = np.moveaxis(q, -1, 0)
    rows = [
        [1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qw * qz), 2 * (qx * qz + qw * qy)],
        [2 * (qx * qy + qw * qz), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qw * qx)],
        [2 * (qx * qz - qw * qy), 2 * (qy * qz + qw * qx), 1 - 2 * (qx * qx + qy * qy)],
    ]
    return np.moveaxis(np.array(rows), (0, 1), (-2, -1))


def test_state_conversions_are_exact_inverses():
    """The quaternion of Z-X-Y angles gives eq. (1)'s R_WB; body rates are eq. (3); and the
    Euler view of the converted state is the state (away from phi = +-90 deg)."""
    rng = np.random.default_rng(4)
    y = rng.normal(size=(64, 12))
    y[:, 3:5] = rng.uniform(-1.4, 1.4, (64, 2))
    y[:, 5] = rng.uniform(-3.1, 3.1, 64)
    z = so3_state(y)
    assert np.allclose(np.linalg.norm(z[:, 3:7], axis=1), 1.0, atol=1e-15)
    assert np.allclose(_rotation_q(z[:, 3:7]), rotation(y[:, 3], y[:, 4], y[:, 5]), atol=1e-14)
    assert np.allclose(euler_state(z), y, atol=1e-11)


@pytest.mark.parametrize("reference", [Step(end=(1.0, 0.0, 0.0)), Circle(radius=1.0, frequency=0.2)])
def test_agrees_with_the_euler_plant(paper, reference):
    kw = dict(duration=10.0, dt=1e-3, save_every=10)
    euler = quadlaw.simulate(paper, "fl-pd", reference, **kw)
    so3 = quadlaw.simulate(paper, "fl-pd", reference, plant="so3", **kw)
    assert np.max(np.abs(so3.state[0, :, :3] - euler.state[0, :, :3])) <= 1e-9
    assert so3.quaternion.shape == (1, 1001, 4) and so3.body_rate.shape == (1, 1001, 3)
    assert euler.quaternion is None and so3.config["plant"] == "so3"
    df = so3.to_pandas()
    assert {"qw", "qx", "qy", "qz", "phi", "theta", "psi", "p_body"} <= set(df.columns)


def test_torque_free_conservation(asymmetric):
    """No thrust, no torque, a tumbling asymmetric body: kinetic energy and the world-frame
    angular momentum drift by at most 1e-10 relative over 10 s; the quaternion stays unit."""
    x0 = np.zeros(12)
    x0[2], x0[9:12] = 100.0, (3.0, -2.0, 4.0)
    bounds = quadlaw.DivergenceBounds(tilt_deg=180.0, speed=1e3, distance=1e4)
    sim = quadlaw.Simulation(asymmetric, "fl-pd", "hover", duration=10.0, plant="so3", initial_state=x0, bounds=bounds)
    sim.step(10_000, command=[0.0, 0.0, 0.0, 0.0])
    res = sim.result()
    assert res.success[0]
    J, w, q = asymmetric.J, res.body_rate[0], res.quaternion[0]
    energy = 0.5 * np.einsum("si,ij,sj->s", w, J, w)
    momentum = np.einsum("sij,jk,sk->si", _rotation_q(q), J, w)
    assert np.max(np.abs(energy / energy[0] - 1)) <= 1e-10
    assert np.max(np.linalg.norm(momentum - momentum[0], axis=1)) / np.linalg.norm(momentum[0]) <= 1e-10
    assert np.max(np.abs(np.linalg.norm(q, axis=1) - 1)) <= 1e-14
    assert np.max(np.abs(w[-1])) > 1.0  # it really tumbled


def test_a_360_degree_roll_and_its_recovery(paper):
    """A roll flip commanded by step(command=...): torque +tau then -tau for t1 = sqrt(2 pi Jxx /
    tau) each turns the body once. On SO(3) it flies and se3 brings the vehicle back to within
    0.5 m of its hover point; the Euler plant stops at its singularity."""
    tau = 0.5
    n1 = int(round(np.sqrt(2 * np.pi * paper.J[0, 0] / tau) / 1e-3))
    x0 = np.zeros(12)
    x0[2] = 5.0
    results = {}
    for plant in ("so3", "euler"):
        sim = quadlaw.Simulation(paper, "se3", Hover(position=(0.0, 0.0, 5.0)), duration=6.0, plant=plant,
                                 initial_state=x0, bounds=quadlaw.DivergenceBounds(tilt_deg=180.0))
        sim.step(500)
        sim.step(n1, command=[paper.hover_thrust, tau, 0.0, 0.0])
        sim.step(n1, command=[paper.hover_thrust, -tau, 0.0, 0.0])
        results[plant] = sim.run().result()
    so3, euler = results["so3"], results["euler"]
    assert so3.success[0]
    turned = np.sum(so3.body_rate[0, :, 0]) * 1e-3  # the roll angle the body turned through
    assert turned == pytest.approx(2 * np.pi, abs=0.01)
    assert np.linalg.norm(so3.final_state[0, :3] - [0.0, 0.0, 5.0]) < 0.5
    assert np.nanmax(np.linalg.norm(so3.state[0, 3000:, :3] - [0.0, 0.0, 5.0], axis=1)) < 0.5
    assert euler.reason[0] == quadlaw.Reason.SINGULAR


def test_plant_option_is_checked(paper):
    with pytest.raises(quadlaw.ParameterError, match="plant must be one of euler, so3"):
        quadlaw.simulate(paper, "fl-pd", "hover", duration=0.1, plant="quaternion")
