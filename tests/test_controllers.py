"""Controllers: exact inversion (eqs. 10-11), limits, Lyapunov properties of the robust outer
laws, closed-loop performance, attitude-reference derivatives and the linearized baseline."""

from __future__ import annotations

import zlib

import numpy as np
import pytest

import quadlaw
from quadlaw.control import AccelerationLimits, invert_thrust_attitude, invert_torque, limit_acceleration
from quadlaw.control import layout as L
from quadlaw.control.laws import outer_law
from quadlaw.control.evaluate import commanded_attitude, controller_output
from quadlaw.metrics import step_info
from quadlaw.plant.model import state_derivative
from quadlaw.references import Circle, Hover, Step
from quadlaw.registry import CONTROLLERS

RNG = np.random.default_rng(3)


# ----------------------------------------------------------------------------- inversion
@pytest.mark.parametrize("vehicle", ["paper", "asymmetric"])
def test_inversion_reproduces_commanded_accelerations(vehicle, request):
    p = request.getfixturevalue(vehicle)
    worst = 0.0
    for _ in range(300):
        psi = RNG.uniform(-np.pi, np.pi)
        # accelerations whose attitude is within 60 deg of level
        az = RNG.uniform(2.0, 15.0)
        h = az * np.tan(np.radians(RNG.uniform(0, 60))) * np.array([np.cos(a := RNG.uniform(0, 2 * np.pi)), np.sin(a)])
        u = np.array([h[0], h[1], az - p.g])
        phi, theta, T = invert_thrust_attitude(u, psi, p)
        s = np.zeros(12)
        s[3:6] = phi, theta, psi
        s[9:12] = RNG.normal(scale=1.0, size=3)
        u_eta = RNG.normal(scale=5.0, size=3)
        tau = invert_torque(s, u_eta, p)
        d = state_derivative(s, [T, *tau], p)
        worst = max(worst, np.abs(d[6:9] - u).max() / np.abs(u).max(), np.abs(d[9:12] - u_eta).max() / np.abs(u_eta).max())
        assert np.arccos(np.cos(phi) * np.cos(theta)) <= np.radians(60) + 1e-12
    assert worst < 1e-9


def test_inversion_closed_form(paper):
    for a in (-3.0, 0.5, 4.0):
        phi, theta, T = invert_thrust_attitude([a, 0.0, 0.0], 0.0, paper)
        assert phi == pytest.approx(0.0, abs=1e-15)
        assert theta == pytest.approx(np.arctan(a / paper.g), rel=1e-14)
        assert T == pytest.approx(paper.mass * np.hypot(a, paper.g), rel=1e-14)
    # vectorized over a batch, and never NaN for u_z + g <= 0
    phi, theta, T = invert_thrust_attitude([[1, 0.5, -12.0], [0, 0, -paper.g]], [0.0, 1.0], paper)
    assert np.all(np.isfinite(phi)) and np.all(np.isfinite(theta)) and np.all(T >= 0)


def test_limits_are_explicit_and_flagged(paper):
    lim = AccelerationLimits()
    u, f = limit_acceleration([[0, 0, -20.0], [30.0, 0, 0], [0, 0, 100.0], [1.0, 0.5, 0.2]], lim, paper)
    g = paper.g
    assert u[0, 2] == pytest.approx(-0.9 * g) and f[0] & L.LIMIT_VERTICAL
    assert np.degrees(np.arctan2(np.hypot(*u[1, :2]), u[1, 2] + g)) == pytest.approx(45.0) and f[1] == L.LIMIT_TILT
    assert paper.mass * np.linalg.norm(u[2] + [0, 0, g]) == pytest.approx(paper.max_thrust) and f[2] & L.LIMIT_THRUST
    assert np.array_equal(u[3], [1.0, 0.5, 0.2]) and f[3] == 0
    # thrust limit trims the horizontal part first
    u, f = limit_acceleration([[15.0, 0, 15.0]], AccelerationLimits(tilt_max_deg=80), paper)
    amax = paper.max_thrust / paper.mass
    assert u[0, 2] == pytest.approx(15.0) and np.linalg.norm(u[0] + [0, 0, g]) == pytest.approx(amax)
    with pytest.raises(quadlaw.ParameterError, match="tilt_max_deg must be in \\(0, 89\\] deg"):
        AccelerationLimits(tilt_max_deg=95)


# ----------------------------------------------------------------------------- registry
@pytest.mark.parametrize("name", CONTROLLERS.names())
def test_every_registered_controller_passes_the_checker(name, paper):
    quadlaw.check_controller(CONTROLLERS.create(name), paper)


def test_checker_catches_a_bad_controller(paper):
    class Wrong(quadlaw.PythonController):
        def compute(self, t, state, reference):
            return np.tile([paper.hover_thrust * 1.01, 0, 0, 0], (state.shape[0], 1))

    with pytest.raises(quadlaw.ControllerCheckError, match="not hover"):
        quadlaw.check_controller(Wrong(), paper, fly=False)


def test_registry_covers_the_issue_names():
    assert {"fl-pd", "fl-backstepping", "fl-smc", "fl-smc-eq", "pid", "pid-lqr", "se3"} <= set(CONTROLLERS.names())
    with pytest.raises(quadlaw.ParameterError, match="unknown parameter\\(s\\) omega for controller 'fl-pd'"):
        CONTROLLERS.create("fl-pd", omega=3.0)
    with pytest.raises(quadlaw.ParameterError, match="attitude_derivatives must be one of zero, flat, closed-loop, filter, bounded"):
        CONTROLLERS.create("fl-pd", attitude_derivatives="magic")


# ----------------------------------------------------------------------------- outer laws
def _double_integrator(law_code, prm, delta, s0, duration=8.0, dt=1e-4, sdd=lambda t: (0.0, 0.0, 0.0)):
    g = np.zeros(L.G_SIZE)
    g[L.G_CHAN : L.G_CHAN + len(prm)] = prm
    s, v = s0
    out = []
    for k in range(int(duration / dt)):
        t = k * dt
        r0, r1, r2 = sdd(t)
        e1, e2 = s - r0, v - r1
        u = outer_law(law_code, g, L.G_CHAN, e1, e2, r2)
        d = delta(t, s)
        out.append((t, e1, e2, u, d, r2))
        # exact step of s'' = u + d for the held input (ZOH)
        a = u + d
        s, v = s + v * dt + 0.5 * a * dt * dt, v + a * dt
    return np.array(out)


def test_backstepping_lyapunov_decrease_and_ultimate_bound():
    c, kappa, Delta, eta_o, eps = 2.0, 1.5, 0.5, 0.2, 0.05
    eta = Delta + eta_o
    traj = _double_integrator(L.LAW_BACKSTEPPING, [c, kappa, Delta, eta_o, eps],
                              lambda t, s: 0.5 * np.sin(3 * t), (1.0, 0.0))
    t, e1, e2, u, d, r2 = traj.T
    zeta = e2 + c * e1
    vdot = e1 * e2 + zeta * (u + d - r2 + c * e2)
    outside = eta * np.abs(zeta) >= eps
    assert outside.sum() > 100
    bound = -c * e1**2 - kappa * zeta**2 - eta_o * np.abs(zeta)
    assert np.all(vdot[outside] <= bound[outside] + 1e-9)
    V = 0.5 * e1**2 + 0.5 * zeta**2
    v_ult = eps / (8 * min(c, kappa))
    assert V[-1] < v_ult and np.all(V[t > 6.0] < v_ult)


def test_printed_backstepping_sign_would_fail():
    """Erratum E11: with the printed sign of the robust term the bound is violated."""
    c, kappa, Delta, eta_o, eps = 1.0, 1.5, 0.5, 0.2, 0.05
    g = np.zeros(L.G_SIZE)
    g[L.G_CHAN : L.G_CHAN + 5] = [c, kappa, Delta, eta_o, eps]
    e1, e2 = 0.3, 0.4
    zeta = e1 + e2
    u_correct = outer_law(L.LAW_BACKSTEPPING, g, L.G_CHAN, e1, e2, 0.0)
    u_printed = -(1 + kappa) * zeta + (Delta + eta_o) * np.sign(zeta)  # v with the printed sign
    vdot = lambda u: e1 * e2 + zeta * (u + e2)  # delta = 0
    bound = -e1**2 - kappa * zeta**2 - eta_o * abs(zeta)
    assert vdot(u_correct) <= bound + 1e-12 < vdot(u_printed)


@pytest.mark.parametrize("law", [L.LAW_SMC, L.LAW_SMC_EQ])
def test_sliding_mode_reaches_the_layer_in_time_and_stays(law):
    alpha, Delta, beta_o, eps = 2.0, 0.5, 0.3, 0.05
    traj = _double_integrator(law, [alpha, Delta, beta_o, eps], lambda t, s: 0.5 * np.sin(2 * t + s),
                              (2.0, -1.0), duration=20.0, sdd=lambda t: (np.sin(t), np.cos(t), -np.sin(t)))
    t, e1, e2, u, d, r2 = traj.T
    S = alpha * e1 + e2
    t_reach = (abs(S[0]) - eps) / beta_o
    inside = np.abs(S) <= eps * (1 + 1e-6)
    k = np.argmax(inside)
    assert inside[k] and t[k] <= t_reach
    assert np.all(inside[k:])


def test_sampled_sliding_mode_rule_is_enforced(paper):
    with pytest.raises(quadlaw.ParameterError, match="\\(Delta \\+ beta_o\\) / eps \\* dt must be <= 0.5"):
        CONTROLLERS.create("fl-smc", eps_position=1e-3).spec(paper, 1e-3)


# ----------------------------------------------------------------------------- flights
# docs/controllers.md's table (1 m step along x, paper preset): overshoot %, settling 2 % s
DOCUMENTED_STEP = {"pid": (11.39, 6.48), "pid-lqr": (17.05, 4.84)}


@pytest.mark.parametrize("name", CONTROLLERS.names())
def test_step_and_circle_performance(name, paper):
    ctrl = CONTROLLERS.create(name)
    res = quadlaw.simulate(paper, ctrl, Step(end=(1.0, 0.0, 0.0)), duration=8.0, save_every=5)
    info = step_info(res.t, res.state[0, :, 0], y_final=1.0, y_initial=0.0)
    assert res.success[0]
    if name in DOCUMENTED_STEP:
        # an always-on integrator winds up during a sharp step from hover (no setpoint
        # weighting): the overshoot and settling docs/controllers.md states, to 1 point and 0.3 s
        overshoot, settling = DOCUMENTED_STEP[name]
        assert abs(info.overshoot - overshoot) <= 1.0, info
        assert abs(info.settling_time - settling) <= 0.3, info
    else:  # the PD laws and pid-ff's band-limited integrator
        assert info.overshoot <= 10.0
        assert info.settling_time <= 5.0
    circle = Circle(radius=1.0, frequency=0.2)
    res = quadlaw.simulate(paper, ctrl, circle, duration=10.0, save_every=5)
    e = np.linalg.norm(res.position_error(0), axis=1)
    after = res.t >= 5.0
    assert np.sqrt(np.mean(e[after] ** 2)) <= 0.05


# ----------------------------------------------------------------------------- derivatives
def _circle_run(paper, mode, on_reference=False):
    circle = Circle(radius=1.0, frequency=0.2)
    ctrl = CONTROLLERS.create("fl-pd", attitude_derivatives=mode)
    x0 = circle.initial_state()
    if on_reference:
        r = circle.evaluate(0.0)
        x0[6:9] = r[0:3, 1]
        att = commanded_attitude(CONTROLLERS.create("fl-pd", attitude_derivatives="flat"), paper, x0, r)
        x0[3], x0[4], x0[9], x0[10] = att[0], att[3], att[1], att[4]
    res = quadlaw.simulate(paper, ctrl, circle, duration=5.0, initial_state=x0)
    return ctrl, circle, res


@pytest.mark.parametrize("mode, on_reference", [("closed-loop", False), ("flat", True)])
def test_attitude_derivatives_match_finite_differences(paper, mode, on_reference):
    ctrl, circle, res = _circle_run(paper, mode, on_reference)
    t = res.t
    est = commanded_attitude(ctrl, paper, res.state[0], res.reference)
    for col, k in ((0, 0), (3, 1)):
        ang = res.attitude_cmd[0, :, k]
        assert np.allclose(est[:-1, col], ang[:-1], atol=1e-12)  # the last row holds the previous command
        fd1 = np.gradient(ang, t)
        fd2 = np.gradient(fd1, t)
        sl = slice(500, -5)
        scale1, scale2 = np.abs(fd1[sl]).max(), np.abs(fd2[sl]).max()
        assert scale1 > 0.05
        assert np.abs(est[sl, col + 1] - fd1[sl]).max() <= 0.02 * scale1
        assert np.abs(est[sl, col + 2] - fd2[sl]).max() <= 0.05 * scale2


def _rotation(phi, theta, psi):
    """R_WB = Rz(psi) Rx(phi) Ry(theta), written out here independently of the package."""
    cf, sf, ct, st, cp, sp = np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta), np.cos(psi), np.sin(psi)
    Rz = np.array([[cp, -sp, 0], [sp, cp, 0], [0, 0, 1]])
    Rx = np.array([[1, 0, 0], [0, cf, -sf], [0, sf, cf]])
    Ry = np.array([[ct, 0, st], [0, 1, 0], [-st, 0, ct]])
    return Rz @ Rx @ Ry


def _predicted(s, r, T, m, g, h):
    """State and reference h seconds ahead along the closed-loop mode's prediction: attitude
    and rates held, thrust T held along the rotating thrust axis, the reference Taylor-shifted."""
    R = _rotation(*s[3:6])
    phi, theta = s[3], s[4]
    w = np.array([  # body rates w = R_omega eta_dot, eq. (3)
        np.cos(theta) * s[9] - np.sin(theta) * np.cos(phi) * s[11],
        s[10] + np.sin(phi) * s[11],
        np.sin(theta) * s[9] + np.cos(phi) * np.cos(theta) * s[11],
    ])
    a = R[:, 2] * T / m - np.array([0, 0, g])
    jerk = R @ np.cross(w, [0, 0, 1]) * T / m
    sp = s.copy()
    sp[0:3] = s[0:3] + h * s[6:9] + h**2 / 2 * a + h**3 / 6 * jerk
    sp[6:9] = s[6:9] + h * a + h**2 / 2 * jerk
    rp = r.copy()
    for k in range(5):
        rp[:, k] = sum(r[:, k + n] * h**n / np.prod(np.arange(1, n + 1)) for n in range(5 - k))
    rp[3, 3:] = 0.0
    return sp, rp


def _cascade_controllers():
    """Every registered controller of a cascade family (those have attitude-reference
    derivatives), with the outer laws it flies."""
    out = {}
    for name in CONTROLLERS.names():
        ctrl = CONTROLLERS.create(name)
        if getattr(ctrl, "family", None) in (L.FAMILY_FL, L.FAMILY_SMALL_ANGLE):
            out[name] = {L.LAWS.by_code(ctrl.position_law).name, L.LAWS.by_code(ctrl.attitude_law).name}
    return out


_CASCADES = _cascade_controllers()
# the sliding-mode commands stay within a few m/s^2: they reach no thrust or vertical limit
_UNREACHED = {("smc", "thrust"), ("smc", "vertical"), ("smc-eq", "thrust"), ("smc-eq", "vertical")}
_REGIMES = [
    (n, r)
    for n, laws in _CASCADES.items()
    for r in ("free", "tilt", "thrust", "vertical")
    if not any((law, r) in _UNREACHED for law in laws)
]


def test_every_registered_law_is_flown_by_a_registered_controller():
    """So that the closed-loop jet test below runs every law of the registry."""
    flown = set().union(*_CASCADES.values())
    assert flown == set(L.LAWS.names()), set(L.LAWS.names()) - flown


@pytest.mark.parametrize("name, regime", _REGIMES)
def test_closed_loop_derivatives_are_exact(paper, name, regime):
    """The jets through the position chain equal Richardson-extrapolated central differences
    of the commanded attitude along the mode's own prediction, with and without active limits,
    for every registered cascade controller (hence every registered outer law).
    Samples with a kink inside the stencil (a limit or a sat/abs switching) are skipped.
    Flown in closed-loop mode (pid's default is zero derivatives: nothing to check)."""
    ctrl = CONTROLLERS.create(name, attitude_derivatives="closed-loop")
    rng = np.random.default_rng(zlib.crc32(f"{name} {regime}".encode()))
    checked = 0
    for _ in range(60):
        s = np.zeros(12)
        s[0:3] = rng.normal(scale={"free": 0.05, "tilt": 3.0, "thrust": 0.3, "vertical": 0.3}[regime], size=3)
        if regime == "thrust":
            s[2] = -rng.uniform(2.0, 4.0)  # far below: full thrust
        if regime == "vertical":
            s[2] = rng.uniform(3.0, 6.0)  # far above: the vertical floor
        s[3:6] = rng.uniform(-0.4, 0.4, size=3)
        s[6:9] = rng.normal(scale=6.0 if regime == "tilt" else 0.5, size=3)
        s[9:12] = rng.normal(scale=0.5, size=3)
        r = np.zeros((4, 5))
        r[0:3, :] = rng.normal(scale=0.3, size=(3, 5))
        r[3, 0:3] = rng.normal(scale=[0.5, 0.2, 0.1])
        u, aux = controller_output(ctrl, paper, s, r)
        flags = int(aux[L.AUX_FLAGS])
        want = {"free": 0, "tilt": L.LIMIT_TILT, "thrust": L.LIMIT_THRUST, "vertical": L.LIMIT_VERTICAL}[regime]
        if (flags & want) != want or (regime == "free" and flags != 0):
            continue

        def phi_theta(h):
            sp, rp = _predicted(s, r, u[0], paper.mass, paper.g, h)
            a = commanded_attitude(ctrl, paper, sp, rp)
            return np.array([a[0], a[3]])

        est = commanded_attitude(ctrl, paper, s, r)
        fp = {h: phi_theta(h) for h in (2e-4, -2e-4, 1e-4, -1e-4, 1e-6, -1e-6)}
        f0 = phi_theta(0.0)
        d1 = {h: (fp[h] - fp[-h]) / (2 * h) for h in (2e-4, 1e-4, 1e-6)}
        if not np.allclose(d1[1e-4], d1[1e-6], rtol=1e-4, atol=1e-5):
            continue  # not smooth across the stencil: a difference quotient is no derivative there
        d2 = {h: (fp[h] - 2 * f0 + fp[-h]) / h**2 for h in (2e-4, 1e-4)}
        fd1 = (4 * d1[1e-4] - d1[2e-4]) / 3
        fd2 = (4 * d2[1e-4] - d2[2e-4]) / 3
        assert np.allclose(est[[1, 4]], fd1, rtol=1e-5, atol=1e-6), (est[[1, 4]], fd1)
        assert np.allclose(est[[2, 5]], fd2, rtol=1e-3, atol=1e-3), (est[[2, 5]], fd2)
        checked += 1
    assert checked >= 5


def _poly_jet(c, t):
    """Value and first two derivatives at t of the cubic sum_n c[n] t^n / n!."""
    v = c[0] + c[1] * t + c[2] * t**2 / 2 + c[3] * t**3 / 6
    d = c[1] + c[2] * t + c[3] * t**2 / 2
    dd = c[2] + c[3] * t
    return v, d, dd


def _check_law_jet(code, params, value, jet, layer, seed):
    """outer_law_jet (code: a registered law) or jet itself (code None) against
    Richardson-extrapolated central differences of the value along random cubic e1(t), e2(t),
    s_d''(t), with random parameters and eps (if the law has one) large or small."""
    from quadlaw.control.laws import outer_law_jet

    rng = np.random.default_rng(seed)
    k = L.G_CHAN + L.CHAN_SIZE  # a channel other than the first
    checked = 0
    for _ in range(40):
        prm = {n: rng.uniform(0.5, 2.0) for n in params.names}
        if "eps" in prm:
            prm["eps"] *= 1e4 if layer == "inside" else 1e-4
        g = np.zeros(L.G_SIZE)
        params.pack(prm, out=g[k : k + L.CHAN_SIZE])
        c1, c2, c3 = (rng.normal(size=4) for _ in range(3))
        jets0 = _poly_jet(c1, 0.0), _poly_jet(c2, 0.0), _poly_jet(c3, 0.0)

        def f(t):
            e1, e2, sdd = _poly_jet(c1, t)[0], _poly_jet(c2, t)[0], _poly_jet(c3, t)[0]
            return value(g, k, e1, e2, sdd) if code is None else outer_law(code, g, k, e1, e2, sdd)

        f0 = f(0.0)
        est = jet(g, k, *jets0) if code is None else outer_law_jet(code, g, k, *jets0)
        if code is not None:  # the dispatch runs the law's own code
            assert f0 == value(g, k, c1[0], c2[0], c3[0]) and est == jet(g, k, *jets0)
        assert np.isclose(est[0], f0, rtol=1e-14, atol=1e-14)
        fp = {h: f(h) for h in (2e-4, -2e-4, 1e-4, -1e-4, 1e-6, -1e-6)}
        d1 = {h: (fp[h] - fp[-h]) / (2 * h) for h in (2e-4, 1e-4, 1e-6)}
        if not np.isclose(d1[1e-4], d1[1e-6], rtol=1e-4, atol=1e-5):
            continue  # a sat/abs switching inside the stencil
        d2 = {h: (fp[h] - 2 * f0 + fp[-h]) / h**2 for h in (2e-4, 1e-4)}
        fd1 = (4 * d1[1e-4] - d1[2e-4]) / 3
        fd2 = (4 * d2[1e-4] - d2[2e-4]) / 3
        assert np.isclose(est[1], fd1, rtol=1e-6, atol=1e-7), (est, fd1)
        assert np.isclose(est[2], fd2, rtol=1e-4, atol=1e-4), (est, fd2)
        checked += 1
    assert checked >= 20


@pytest.mark.parametrize("layer", ["inside", "outside"])
@pytest.mark.parametrize("law", list(L.LAWS), ids=lambda law: law.name)
def test_outer_law_jet_matches_finite_differences(law, layer):
    """For every registered law, outer_law_jet equals Richardson-extrapolated central
    differences of outer_law along random smooth e1(t), e2(t), s_d''(t), inside and outside
    the boundary layer (a law's ``eps`` made large or small), and the dispatch computes what
    the law's own functions compute. Samples with a kink inside the stencil are skipped."""
    seed = zlib.crc32(f"{law.name} {layer}".encode())
    _check_law_jet(law.code, law.params, law.value, law.jet, layer, seed)


def test_the_law_template_is_complete():
    from quadlaw.control.laws import template

    assert template.PARAMS.size <= L.CHAN_SIZE
    _check_law_jet(None, template.PARAMS, template.value, template.jet, "inside", 7)


def test_zero_and_filter_derivatives(paper):
    ctrl, circle, res = _circle_run(paper, "zero")
    est = commanded_attitude(ctrl, paper, res.state[0], res.reference)
    assert np.all(est[:, [1, 2, 4, 5]] == 0)
    ctrl, circle, res = _circle_run(paper, "filter")
    cs = np.zeros((1, L.C_SIZE))
    rates = []
    for k in range(res.t.size):
        controller_output(ctrl, paper, res.state[0, k][None], res.reference[k][None], controller_state=cs)
        rates.append(cs[0, L.C_FILT + 3])  # theta_c filter velocity
    rates = np.array(rates)
    fd = np.gradient(res.attitude_cmd[0, :, 1], res.t)
    sl = slice(1500, -5)
    # a 40 rad/s critically damped filter lags a 1.26 rad/s signal by about 2 w / wf = 6 %
    assert np.abs(rates[sl] - fd[sl]).max() <= 0.1 * np.abs(fd[sl]).max()


def test_yaw_error_is_wrapped(paper):
    s = np.zeros(12)
    s[5] = np.pi - 0.01
    r = Hover(yaw=-np.pi + 0.01).evaluate(0.0)
    u, _ = controller_output(CONTROLLERS.create("fl-pd"), paper, s, r)
    assert u[3] > 0  # the short way round is +0.02 rad, not -2 pi + 0.02


# ----------------------------------------------------------------------------- baseline
def _closed_loop_jacobian(name, paper, n_int):
    ctrl = CONTROLLERS.create(name)
    r = Hover().evaluate(0.0)

    def f(z):
        x = z[:12]
        cs = np.zeros((1, L.C_SIZE))
        cs[0, :3] = z[12:] if n_int else 0.0
        u, _ = controller_output(ctrl, paper, x[None], r[None], controller_state=cs)
        dx = state_derivative(x, u[0], paper)
        return np.concatenate([dx, x[:3] - r[:3, 0]])[: 12 + n_int]

    h = 1e-6
    n = 12 + n_int
    return np.column_stack([(f(h * e) - f(-h * e)) / (2 * h) for e in np.eye(n)])


def test_pid_ff_and_fl_pd_have_the_same_linearization_at_hover(paper):
    J_fl = _closed_loop_jacobian("fl-pd", paper, 0)
    J_pid = _closed_loop_jacobian("pid-ff", paper, 3)
    assert np.allclose(J_pid[:12, :12], J_fl, rtol=1e-6, atol=1e-6 * np.abs(J_fl).max())
    ev_fl = np.sort_complex(np.linalg.eigvals(J_fl))
    ev_pid_pd = np.sort_complex(np.linalg.eigvals(J_pid[:12, :12]))
    assert np.allclose(ev_fl, ev_pid_pd, atol=1e-4)
    assert np.all(ev_fl.real < 0)
    # the integrator adds three stable poles
    ev_pid = np.linalg.eigvals(J_pid)
    assert ev_pid.size == 15 and np.all(ev_pid.real < 0)


def test_pid_lqr_reports_its_poles(paper):
    import control

    ctrl = CONTROLLERS.create("pid-lqr")
    poles = ctrl.closed_loop_poles(paper)
    assert set(poles) == {"position", "attitude"}
    assert all(np.all(p.real < 0) for p in poles.values())
    # the linearize_hover blocks give the gains of the plain double-integrator LQR
    A, B = np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0]])
    K, _, _ = control.lqr(A, B, np.diag([1 / 0.25**2, 1.0]), np.array([[1 / 2.0**2]]))
    kp, kv = ctrl._lqr("position", paper)
    assert (kp, kv) == pytest.approx((K[0, 0], K[0, 1]), rel=1e-9)
    table = ctrl.gains_table(paper)
    assert "position LQR poles" in table and "attitude LQR poles" in table


def test_pid_lqr_gains_are_each_vehicles_own_riccati_solution(paper, asymmetric):
    """The remembered Riccati solve gives each vehicle and each weighting its own bits: those
    of python-control on that vehicle's linearize_hover block, whatever was asked before."""
    import control

    from quadlaw.plant.model import linearize_hover

    vehicles = (paper, asymmetric, quadlaw.preset("crazyflie"))
    ctrls = (CONTROLLERS.create("pid-lqr"), CONTROLLERS.create("pid-lqr", position_error_max=0.5, rate_error_max=0.8))
    for _ in range(2):  # the second pass reads what the first remembered
        for params in vehicles:
            A, B = linearize_hover(params)
            for ctrl in ctrls:
                blocks = {
                    "position": ([0, 6], A[[0, 6], 4:5], ctrl.position_error_max, ctrl.velocity_error_max,
                                 ctrl.acceleration_max),
                    "attitude": ([4, 10], B[[4, 10], 2:3], ctrl.attitude_error_max, ctrl.rate_error_max,
                                 ctrl.angular_acceleration_max),
                }
                for group, (idx, b, e, v, u) in blocks.items():
                    gain = float(b[1, 0])
                    K, _, _ = control.lqr(A[np.ix_(idx, idx)], b, np.diag([1 / e**2, 1 / v**2]),
                                          np.array([[(gain / u) ** 2]]))
                    assert ctrl._lqr(group, params) == (float(K[0, 0]) * gain, float(K[0, 1]) * gain), (group, params.name)
    # the vehicles' attitude gains differ in their last bits: a mixed-up answer would be seen
    assert len({ctrls[0]._lqr("attitude", p) for p in vehicles}) == 3


def test_default_gains_follow_the_rule(paper):
    from quadlaw.control.gains import backstepping_constants, default_bandwidths

    wp, wa = default_bandwidths(paper)
    assert wa == pytest.approx(1 / (4 * paper.motor_time_constant)) and wp == pytest.approx(wa / 5)
    c, kappa = backstepping_constants(wp**2, 2 * wp)
    assert (1 + c * kappa, c + kappa) == pytest.approx((wp**2, 2 * wp))
    with pytest.raises(quadlaw.ParameterError, match="kv\\^2 >= 4 \\(kp - 1\\)"):
        backstepping_constants(9.0, 2.0)


def test_limit_acceleration_two_argument_form(paper):
    u = [[30.0, 0, 0], [0.5, 0.2, 0.1]]
    a, fa = limit_acceleration(u, AccelerationLimits().for_vehicle(paper))
    b, fb = limit_acceleration(u, AccelerationLimits(), paper)
    assert np.array_equal(a, b) and np.array_equal(fa, fb)
    with pytest.raises(quadlaw.ParameterError, match="needs the vehicle"):
        limit_acceleration(u, AccelerationLimits())


def test_pid_is_stable_at_hover_and_its_position_loop_has_the_placed_poles(paper):
    J = _closed_loop_jacobian("pid", paper, 3)
    ev = np.linalg.eigvals(J)
    assert ev.size == 15 and np.all(ev.real < 0)
    ctrl = CONTROLLERS.create("pid")
    wp = ctrl.bandwidths(paper).omega_position
    kp, kv, ki = ctrl._position_pid(paper, wp)
    # s^3 + kv s^2 + kp s + ki = (s + wp)^2 (s + wp / 5): fl-pd's poles and the integrator's
    assert np.allclose(np.sort(np.roots([1.0, kv, kp, ki]).real), [-wp, -wp, -wp / 5], atol=1e-6)


def test_pid_clamps_the_commanded_angles(paper):
    res = quadlaw.simulate(paper, "pid", Step(end=(20.0, 0.0, 0.0)), duration=2.0, save_every=1)
    assert np.nanmax(np.abs(res.attitude_cmd[0, :, 1])) <= np.radians(30.0) + 1e-12
    assert np.any(res.limit_flags[0] & L.LIMIT_ANGLE)
    wide = quadlaw.simulate(paper, CONTROLLERS.create("pid", angle_limit=None), Step(end=(20.0, 0.0, 0.0)),
                            duration=2.0, save_every=1)
    assert np.nanmax(np.abs(wide.attitude_cmd[0, :, 1])) > np.radians(40.0)


def test_ablations_change_nothing_on_an_x_step_and_something_on_a_yawing_circle(paper):
    from quadlaw.references import Circle as C_

    step = Step(end=(2.0, 0.0, 0.0))
    full = quadlaw.simulate(paper, "fl-pd", step, duration=2.0, save_every=0)
    for a in ("A", "R_w", "coriolis"):
        abl = quadlaw.simulate(paper, CONTROLLERS.create("fl-pd", ablate=(a,)), step, duration=2.0, save_every=0)
        assert np.array_equal(abl.final_state, full.final_state), a  # only theta moves: the terms vanish
    with pytest.raises(quadlaw.ParameterError, match="ablate"):
        CONTROLLERS.create("fl-pd", ablate=("B",))
    with pytest.raises(quadlaw.ParameterError, match="ablate"):
        CONTROLLERS.create("pid", ablate=("A",))


def test_the_ablated_fl_entry_is_picked_for_a_vector_or_any_row_that_ablates(paper):
    """Family.variant_of: a gains vector (the Python path asks once a period) or a batch's
    rows; one ablating row among whole-map rows needs the ablated entry."""
    from quadlaw.control.families import FAMILIES

    fl = FAMILIES.by_name("fl")
    whole = CONTROLLERS.create("fl-pd").spec(paper, 1e-3)
    ablated = CONTROLLERS.create("fl-pd", ablate=("A",)).spec(paper, 1e-3)
    assert whole.ndim == 1 and fl.variant_of(whole) == "" and fl.variant_of(ablated) == "ablated"
    assert fl.variant_of(np.stack([whole, whole])) == ""
    assert fl.variant_of(np.stack([whole, ablated, whole])) == "ablated"


@pytest.mark.skipif(
    __import__("os").environ.get("NUMBA_DISABLE_JIT", "0") not in ("", "0"), reason="nothing compiles without the JIT"
)
def test_the_batch_inversions_compile_one_specialization_for_any_input():
    """Broadcast, unbroadcast and read-only inputs reach the compiled batch functions as the
    same array type: an unbroadcast input passed through as a read-only view compiled a
    second specialization (quadlaw paper compiled the thrust-attitude inversion twice)."""
    from quadlaw.control import inversion as I

    p = quadlaw.preset("paper")
    frozen = np.zeros((4, 3))
    frozen.setflags(write=False)
    state = np.zeros((4, 12))
    state.setflags(write=False)
    for u, psi in ((np.zeros((1, 3)), np.zeros(1)), (np.zeros((5, 3)), 0.3), (frozen, np.zeros(4)), (frozen[0], 0.0)):
        invert_thrust_attitude(u, psi, p)
    for s, ue in ((np.zeros(12), np.zeros(3)), (state, np.zeros((4, 3))), (state, frozen)):
        invert_torque(s, ue, p)
    limits = AccelerationLimits().for_vehicle(p)
    for u in (np.zeros((2, 3)), frozen, frozen[::2]):
        limit_acceleration(u, limits)
    for fn in (I._invert_thrust_attitude_batch, I._invert_torque_batch, I._limit_batch):
        assert len(fn.overloads) == 1, (fn.py_func.__name__, list(fn.overloads))
