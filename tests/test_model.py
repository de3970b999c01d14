"""The corrected Euler-angle model (eqs. 1-7) against an independent rotation-matrix
Newton-Euler formulation written here from elementary rotations (imports nothing from the
package but the functions under test)."""

from __future__ import annotations

import numpy as np
import pytest

import quadlaw
from quadlaw.plant.model import (
    euler_rate_bias,
    euler_rate_matrix,
    euler_rate_matrix_inverse,
    linearize_hover,
    rotation,
    state_derivative,
)

RNG = np.random.default_rng(20261212)


# ---------------------------------------------------------------- independent reference
def _rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _ry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _dk(f, a, k):
    """k-th derivative (k = 0, 1, 2) of an elementary rotation f at angle a: on the rotating
    2x2 block d^k/da^k [c, -s; s, c](a) = [c, -s; s, c](a + k pi/2); the fixed entry goes to 0."""
    if k == 0:
        return f(a)
    moving = np.abs(f(0.3) - f(1.1)) > 0
    return np.where(moving, f(a + k * np.pi / 2), 0.0)


def rotation_and_derivatives(eta, eta_d, eta_dd):
    """R = Rz(psi) Rx(phi) Ry(theta) and its first two time derivatives (product rule)."""
    phi, theta, psi = eta
    fs = [(_rz, psi, eta_d[2], eta_dd[2]), (_rx, phi, eta_d[0], eta_dd[0]), (_ry, theta, eta_d[1], eta_dd[1])]
    M0, M1, M2 = [], [], []
    for f, a, ad, add in fs:
        M0.append(f(a))
        M1.append(ad * _dk(f, a, 1))
        M2.append(add * _dk(f, a, 1) + ad * ad * _dk(f, a, 2))
    A0, B0, C0 = M0
    A1, B1, C1 = M1
    A2, B2, C2 = M2
    R = A0 @ B0 @ C0
    Rd = A1 @ B0 @ C0 + A0 @ B1 @ C0 + A0 @ B0 @ C1
    Rdd = (
        A2 @ B0 @ C0 + A0 @ B2 @ C0 + A0 @ B0 @ C2
        + 2 * (A1 @ B1 @ C0 + A1 @ B0 @ C1 + A0 @ B1 @ C1)
    )
    return R, Rd, Rdd


def vee(S):
    return np.array([S[2, 1], S[0, 2], S[1, 0]])


def random_state(max_angle_deg=60.0):
    s = np.zeros(12)
    s[0:3] = RNG.normal(size=3)
    s[3:6] = np.radians(RNG.uniform(-max_angle_deg, max_angle_deg, size=3))
    s[5] = RNG.uniform(-np.pi, np.pi)
    s[6:9] = RNG.normal(size=3)
    s[9:12] = RNG.normal(scale=2.0, size=3)
    return s


def test_elementary_derivatives_are_right():
    a, h = 0.4, 1e-6
    for f in (_rx, _ry, _rz):
        fd = (f(a + h) - f(a - h)) / (2 * h)
        assert np.allclose(_dk(f, a, 1), fd, atol=1e-9)
        fd2 = (f(a + h) - 2 * f(a) + f(a - h)) / h**2
        assert np.allclose(_dk(f, a, 2), fd2, atol=1e-4)


@pytest.mark.parametrize("vehicle", ["paper", "asymmetric"])
def test_model_matches_newton_euler(vehicle, request):
    """eq. (7) with A and the Coriolis term equals J w' = tau - w x J w, R' = R hat(w)."""
    p = request.getfixturevalue(vehicle)
    J = np.array(p.inertia)
    worst = 0.0
    for _ in range(200):
        s = random_state(60.0)
        u = np.array([RNG.uniform(0, 12), *RNG.normal(scale=0.05, size=3)])
        ds = state_derivative(s, u, p)
        eta, eta_d, eta_dd = s[3:6], s[9:12], ds[9:12]
        R, Rd, Rdd = rotation_and_derivatives(eta, eta_d, eta_dd)
        w = vee(R.T @ Rd)
        w_dot_model = vee(Rd.T @ Rd + R.T @ Rdd)  # d/dt (R^T R') with the model's eta''
        w_dot_ref = np.linalg.solve(J, u[1:] - np.cross(w, J @ w))
        worst = max(worst, np.abs(w_dot_model - w_dot_ref).max() / max(1.0, np.abs(w_dot_ref).max()))
        acc_ref = -p.g * np.array([0, 0, 1.0]) + R @ np.array([0, 0, u[0] / p.mass])
        assert np.allclose(ds[6:9], acc_ref, rtol=1e-12, atol=1e-12)
        assert np.array_equal(ds[0:6], s[6:12])
    assert worst < 1e-9, worst


def test_body_rate_map_and_bias():
    """w = vee(R^T R') = R_omega eta' (eq. 3) and w' = R_omega eta'' + A (eqs. 4-5)."""
    for _ in range(100):
        s = random_state(60.0)
        eta, eta_d = s[3:6], s[9:12]
        eta_dd = RNG.normal(size=3)
        R, Rd, Rdd = rotation_and_derivatives(eta, eta_d, eta_dd)
        Rw = euler_rate_matrix(eta[0], eta[1])
        assert np.allclose(vee(R.T @ Rd), Rw @ eta_d, rtol=1e-12, atol=1e-12)
        A = euler_rate_bias(s)
        assert np.allclose(vee(Rd.T @ Rd + R.T @ Rdd), Rw @ eta_dd + A, rtol=1e-11, atol=1e-11)
        assert np.allclose(euler_rate_matrix_inverse(eta[0], eta[1]) @ Rw, np.eye(3), atol=1e-12)
        assert np.isclose(np.linalg.det(Rw), np.cos(eta[0]))


def test_rotation_is_orthonormal_and_matches_elementary():
    ang = RNG.uniform(-np.pi, np.pi, size=(50, 3))
    R = rotation(ang[:, 0], ang[:, 1], ang[:, 2])
    assert R.shape == (50, 3, 3)
    assert np.allclose(R @ np.swapaxes(R, -1, -2), np.eye(3), atol=1e-14)
    assert np.allclose(np.linalg.det(R), 1.0)
    for k in range(50):
        assert np.allclose(R[k], _rz(ang[k, 2]) @ _rx(ang[k, 0]) @ _ry(ang[k, 1]), atol=1e-14)
    # broadcasting over leading batch axes
    assert rotation(np.zeros((2, 5)), 0.1, 0.2).shape == (2, 5, 3, 3)


def test_sign_conventions_cannot_be_swapped(paper):
    """Signs an R / R^T swap would break (errata E4-E5)."""
    T = paper.hover_thrust
    s = np.zeros(12)
    s[4] = 0.2  # theta > 0
    assert state_derivative(s, [T, 0, 0, 0], paper)[6] > 0.1  # x'' > 0
    s = np.zeros(12)
    s[3] = 0.2  # phi > 0
    assert state_derivative(s, [T, 0, 0, 0], paper)[7] < -0.1  # y'' < 0
    s = np.zeros(12)
    s[4], s[5] = 0.2, np.pi / 2  # pitched and yawed 90 deg: the push turns from x to y
    d = state_derivative(s, [T, 0, 0, 0], paper)
    assert d[7] > 0.1 and abs(d[6]) < 1e-12
    # body torques: +tau_phi increases phi at level attitude
    d = state_derivative(np.zeros(12), [T, 1e-3, 0, 0], paper)
    assert d[9] > 0 and abs(d[10]) < 1e-15


def test_hover_is_an_exact_equilibrium(paper, asymmetric):
    for p in (paper, asymmetric):
        s = np.zeros(12)
        s[0:3], s[5] = [1.0, -2.0, 3.0], 0.7
        assert np.array_equal(state_derivative(s, [p.hover_thrust, 0, 0, 0], p), np.zeros(12))


def test_disturbance_adds_to_the_six_channels(paper):
    s = random_state(30)
    u = [5.0, 0.01, 0.0, -0.01]
    d = np.array([0.1, -0.2, 0.3, 1.0, -2.0, 3.0])
    assert np.allclose(state_derivative(s, u, paper, d)[6:12] - state_derivative(s, u, paper)[6:12], d, atol=1e-13)


def test_linearize_hover_matches_finite_differences(paper, asymmetric):
    for p in (paper, asymmetric):
        for psi in (0.0, 0.6, -2.0):
            A, B = linearize_hover(p, psi=psi)
            x0 = np.zeros(12)
            x0[5] = psi
            u0 = np.array([p.hover_thrust, 0, 0, 0])
            h = 1e-6
            Afd = np.column_stack([
                (state_derivative(x0 + h * e, u0, p) - state_derivative(x0 - h * e, u0, p)) / (2 * h)
                for e in np.eye(12)
            ])
            Bfd = np.column_stack([
                (state_derivative(x0, u0 + h * e, p) - state_derivative(x0, u0 - h * e, p)) / (2 * h)
                for e in np.eye(4)
            ])
            assert np.allclose(A, Afd, atol=1e-7)
            assert np.allclose(B, Bfd, atol=1e-6 * np.abs(B).max())


def test_singularity_is_reported_not_infinite(paper):
    s = np.zeros((3, 12))
    s[1, 3] = np.pi / 2
    with pytest.raises(quadlaw.EulerSingularityError, match=r"batch index \(1,\).*phi"):
        state_derivative(s, [5.0, 0, 0, 0], paper)
    with pytest.raises(quadlaw.EulerSingularityError):
        euler_rate_matrix_inverse(-np.pi / 2, 0.3)


def test_bad_shapes_are_refused(paper):
    with pytest.raises(quadlaw.ParameterError, match="state must have last axis of length 12"):
        state_derivative(np.zeros(11), [1, 0, 0, 0], paper)
    with pytest.raises(quadlaw.ParameterError, match="wrench"):
        state_derivative(np.zeros(12), [1, 0, 0], paper)
    with pytest.raises(quadlaw.ParameterError, match="params must be a QuadParams"):
        state_derivative(np.zeros(12), [1, 0, 0, 0], {"mass": 1})


def test_non_finite_angles_are_refused():
    with pytest.raises(quadlaw.ParameterError, match="angle must be finite"):
        rotation(np.nan, 0.0, 0.0)


def test_euler_trig_forms_agree_to_the_bit():
    """The scalar kernel's two forms of the state's trig (chosen per specialization) are one
    computation: the same bits on attitudes inside and beyond the unreduced range, and on
    arguments far outside what the plant sees (where both agree, even on a NaN)."""
    from quadlaw.plant.model import _euler_trig, _euler_trig_inlined

    rng = np.random.default_rng(7)
    states = np.zeros((400, 12))
    states[:, 3:6] = rng.uniform(-0.7, 0.7, (400, 3))
    states[100:200, 3:6] = rng.uniform(-40.0, 40.0, (100, 3))
    states[200:, 3:6] = rng.uniform(-1e6, 1e6, (200, 3)) * rng.choice([1e-9, 1.0], (200, 3))
    for k, s in enumerate(states):
        a, b = np.array(_euler_trig(s)), np.array(_euler_trig_inlined(s))
        assert a.tobytes() == b.tobytes(), s[3:6]
        if k >= 200:
            continue
        expect = np.array([np.cos(s[3]), np.sin(s[3]), np.cos(s[4]), np.sin(s[4]), np.cos(s[5]), np.sin(s[5])])
        np.testing.assert_allclose(a, expect, rtol=0, atol=1e-15)
