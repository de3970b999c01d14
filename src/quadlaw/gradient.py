"""Exact gradients of a flight's running metrics through the symbolic closed loop (``quadlaw[mpc]``).

:func:`flight_gradient` differentiates running metrics of a :class:`~quadlaw.sim.flight.Flight`
exactly as the simulator computes them (RK4 steps of ``dt``, the controller sampled every
control period and held, the error's trapezoid over the control samples closed by the final
state, the effort's rectangles), with respect to the controller's fields, its gains vector, the
initial state and the plant's and the controller's vehicle parameters, one vehicle per row of
the batch. :func:`rmse_gradient` is its shortcut for fl-pd's position RMSE.

How: the compiled cascade step (fl-pd, pid, pid-ff: PD laws, the explicit limits, eq. (10) or
the small-angle map, the angle clamp, the position integrals with their anti-windup, eq. (11)
or J u_eta) and the plant written as CasADi expressions (:mod:`quadlaw.symbolic`), one control
period as a function, the flight as its ``mapaccum``, and reverse-mode AD through it (one
sweep for the weighted sum of the metrics asked). When only the controller's fields are asked
(``wrt="fields"``, the tuner's case), the forward sensitivities along d(gains)/d(field) are
carried through the same period function instead, compiled to C over 8 vehicles at once
(:mod:`quadlaw.symbolic.lanes`): one pass for the value and the few directions, no tape.
Every gradient comes with the compiled
simulator's own flight of the same vehicles (``check=True``), and the result reports how far
the two are apart (they are the same computation, to rounding).

What is differentiated, and how:

* the gains vector's continuous entries exactly; a controller field (``omega_position``,
  ``integrator_ratio``, ...) through the chain rule with d(gains)/d(field), the derivative of
  the controller's own ``spec`` (a smooth algebraic map of its fields) by a Richardson-extrapolated
  central difference (truncation below 1e-12 relative: a choice of this module, so that every
  field of every cascade controller is covered without writing its gain rules twice);
* the explicit limits, the a_z clamp of eq. (10), the angle clamp, the integrals' clip and
  their anti-windup switch, |e| and the yaw wrap are differentiated on the piece the flight is
  on: the derivative of a clipped quantity is zero where it is clipped, and a switch (limit on
  or off, integrating or holding) is held where the flight put it. A metric that only counts
  samples (``time_limited``, ``n_limited``) is piecewise constant and is not offered;
* ``max_error`` and the peaks are differentiated at the sample that attains them (at an exact
  tie: the first such sample on the forward path, a share of each on the reverse one), the
  chattering (total variation) on the signs the flight's increments have;
* covered: ideal actuators, the Euler plant, disturbances that depend on time only
  (``constant``, ``step``, ``sinusoid``, the band-limited ``random``; evaluated as the kernel
  does at every RK4 stage and not differentiated), the true state measured, no events, no
  floor; anything else is refused by name.
"""

from __future__ import annotations

import collections
import dataclasses
import hashlib
import math
import sys
import threading
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from . import references as refs
from .control.controllers import FeedbackLinearizationPD, GeometricSE3, _Cascade
from .control.families import cascade as C
from .control.families.base import G_DT, G_FAMILY
from .control.gains import Bandwidths
from .disturbances.kinds import constant, sinusoid, step, sum_of_sines
from .disturbances.kinds.base import SC_AMPLITUDE, SC_OMEGA, SC_PHASE, SC_SIZE
from .errors import ParameterError
from .plant.params import QuadParams

GAIN_FIELDS = ("omega_position", "omega_attitude", "damping")
"""The design fields :func:`rmse_gradient` differentiates (and :func:`flight_gradient`'s default)."""

METRICS = ("rmse", "iae", "max_error", "final_error", "peak_thrust", "rms_thrust", "peak_torque", "rms_torque",
           "chattering_T", "chattering_tau")
"""The running metrics :func:`flight_gradient` differentiates (the simulator's names)."""

WRT = ("fields", "gains", "initial_state", "plant", "nominal")
"""What :func:`flight_gradient` differentiates with respect to (``wrt``)."""

METHODS = ("forward", "reverse", "reverse-jit")
"""The paths of :func:`flight_gradient`: ``forward`` sensitivities along the fields' directions
in C over 8 vehicles (:mod:`quadlaw.symbolic.lanes`; a C compiler), CasADi's ``reverse`` sweep
in its virtual machine, or compiled to C (``reverse-jit``)."""

# The vehicle's physical parameters as the symbolic loop takes them (packed by _packed_of).
PHYS_NAMES = ("mass", "g") + tuple(f"J{i}{j}" for i in range(3) for j in range(3)) + (
    "arm_length", "k_thrust", "k_moment", "frame", "rotor_speed_min", "rotor_speed_max",
    "motor_time_constant", "drag_x", "drag_y", "drag_z",
)
N_PHYS = len(PHYS_NAMES)
_TIME_KINDS = (constant.CODE, step.CODE, sinusoid.CODE, sum_of_sines.CODE)


@dataclasses.dataclass(frozen=True)
class MetricGradient:
    """Running metrics of each vehicle's flight and the exact gradient of their weighted sum.

    metrics : {name: (N,)} as the symbolic loop computes them; simulator : {name: (N,)} the
    compiled simulator's ``metrics`` of the same flights (empty without ``check``; NaN where a
    flight diverged); weights : {name: weight} of ``objective`` = sum_m w_m metric_m (N,);
    d_fields : {field: (N,)} per unit of each controller field; d_gains : (N, G) per unit of each
    entry of the gains vector (zero for its structural entries); d_initial_state : (N, 12);
    d_mass : (N,) per kg and d_inertia : (N, 3, 3) per kg m^2 of each entry taken independently
    (a symmetric change of J_ij = J_ji adds the (i, j) and (j, i) entries) of the plant, with the
    controller's vehicle moving with it when it is the plant (no ``nominal``); d_nominal_mass,
    d_nominal_inertia : the same for a fixed ``nominal`` (zero when the nominal is the plant:
    already in d_mass); each of d_gains to d_nominal_inertia is None when ``wrt`` did not ask
    for it; status : (N,) the simulator's status; final_state_gap :
    max |x_symbolic(T) - x_simulator(T)| / max(1, |x_simulator(T)|); method : the path that ran
    (:data:`METHODS`).
    """

    metrics: dict[str, np.ndarray]
    simulator: dict[str, np.ndarray]
    weights: dict[str, float]
    objective: np.ndarray
    d_fields: dict[str, np.ndarray]
    d_gains: np.ndarray | None
    d_initial_state: np.ndarray | None
    d_mass: np.ndarray | None
    d_inertia: np.ndarray | None
    d_nominal_mass: np.ndarray | None
    d_nominal_inertia: np.ndarray | None
    status: tuple[str, ...]
    final_state_gap: float = math.nan
    method: str = "reverse"

    @property
    def agreement(self) -> float:
        """max |symbolic - simulator| / max(|simulator|, 1e-12) over the metrics and the
        surviving vehicles (NaN without ``check``)."""
        worst = math.nan
        for name, sim in self.simulator.items():
            ok = np.isfinite(sim)
            if ok.any():
                gap = float(np.max(np.abs(self.metrics[name][ok] - sim[ok]) / np.maximum(np.abs(sim[ok]), 1e-12)))
                worst = gap if not worst >= gap else worst
        return worst


@dataclasses.dataclass(frozen=True)
class FlightGradient:
    """The RMSE (m) of each vehicle's flight and its exact gradient (:func:`rmse_gradient`).

    rmse : (N,) as the symbolic loop computes it; rmse_simulator : (N,) the compiled
    simulator's ``metrics["rmse"]`` of the same flights; d_gains : {field: (N,)} per unit of
    each design field; d_initial_state : (N, 12); d_mass : (N,) per kg; d_inertia : (N, 3, 3)
    per kg m^2 of each entry taken independently (a symmetric change of J_ij = J_ji adds the
    (i, j) and (j, i) entries); status : (N,) the simulator's status of each flight;
    final_state_gap : max |x_symbolic(T) - x_simulator(T)| / max(1, |x_simulator(T)|).
    """

    rmse: np.ndarray
    rmse_simulator: np.ndarray
    d_gains: dict[str, np.ndarray]
    d_initial_state: np.ndarray
    d_mass: np.ndarray
    d_inertia: np.ndarray
    status: tuple[str, ...]
    final_state_gap: float = math.nan

    @property
    def agreement(self) -> float:
        """max |rmse - rmse_simulator| / rmse_simulator over the batch."""
        return float(np.max(np.abs(self.rmse - self.rmse_simulator) / np.maximum(self.rmse_simulator, 1e-300)))


def _phys(p: QuadParams) -> np.ndarray:
    return np.concatenate([
        [p.mass, p.g], p.J.ravel(),
        [p.arm_length, p.k_thrust, p.k_moment, 0.0 if p.frame == "+" else 1.0, p.rotor_speed_min,
         p.rotor_speed_max, p.motor_time_constant], p.drag,
    ])


def _packed_of(ca: Any, phys: Any) -> Any:
    """The packed parameter vector (QuadParams.packed) of the physical vector, J^-1 = inv(J)."""
    J = ca.reshape(phys[2:11], 3, 3).T
    J_inv = ca.inv(J)
    return ca.vertcat(phys[0:11], ca.reshape(J_inv.T, 9, 1), phys[11:21])


@dataclasses.dataclass(frozen=True)
class _Key:
    shape: Any  # symbolic.control.CascadeShape
    n_samples: int
    ctrl_every: int
    dt: float
    disturbed: bool
    jit: bool


_CACHE: dict[_Key, Any] = {}
XA_SIZE = 12 + 8 + 4
"""The loop's accumulated state: x (12), the controller's state (symbolic.control.CSTATE_SIZE), the previous wrench."""
_JIT_FLAGS = ("-O3", "-march=native", "-ffp-contract=off", "-fno-math-errno")
"""The C compiler's flags for ``jit=True``: compiled for the machine that runs it; no fused
multiply-adds (the simulator's arithmetic, to rounding) and no errno from sqrt (an inlined
instruction, the same correctly rounded result); benchmarks/gradient_cost.py measures them."""


def _period_function(key: _Key, G: int) -> Any:
    """One control period: (xa = [x (12), controller state (8), previous wrench (4)], r (20,),
    d (6 (2 E + 1),), pk, pn, gains) -> (xa after the period, per-sample outputs (8,): |e|^2,
    |e|, T, |T|, |tau|^2, |dT|, |dtau| summed, 0)."""
    import casadi as ca

    from .symbolic import control as SC
    from .symbolic import plant as SP
    from .symbolic.se3 import se3_wrench

    E = key.ctrl_every
    xa = ca.SX.sym("xa", XA_SIZE)
    r = ca.SX.sym("r", 20)
    d = ca.SX.sym("d", 6 * (2 * E + 1) if key.disturbed else 1)
    pk = ca.SX.sym("p", 30)
    pn = ca.SX.sym("pn", 30)
    gv = ca.SX.sym("gains", G)
    x, cs, u_prev = xa[0:12], xa[12 : 12 + SC.CSTATE_SIZE], xa[12 + SC.CSTATE_SIZE :]
    R = ca.reshape(r, 5, 4).T  # rows x y z psi
    e2 = ca.sumsqr(x[0:3] - R[0:3, 0])
    if key.shape == "se3":
        u, cs_next = se3_wrench(x, R, pn, gv), cs
    else:
        u, cs_next = SC.cascade_sample(x, R, pn, gv, cs, key.shape)
    h = key.dt

    def f(y: Any, col: int) -> Any:
        dy = SP.euler_derivative(y, u, pk)
        if key.disturbed:
            dy = dy + ca.vertcat(ca.DM.zeros(6), d[6 * col : 6 * col + 6])
        return dy

    y = x
    for k in range(E):  # the kernel's stage times: t, t + h/2 (twice), t + h = the next step's t
        k1 = f(y, 2 * k)
        k2 = f(y + 0.5 * h * k1, 2 * k + 1)
        k3 = f(y + 0.5 * h * k2, 2 * k + 1)
        k4 = f(y + h * k3, 2 * k + 2)
        y = y + (h / 6.0) * k1 + (h / 3.0) * k2 + (h / 3.0) * k3 + (h / 6.0) * k4
    tau2 = ca.sumsqr(u[1:4])
    du = ca.fabs(u - u_prev)
    out = ca.vertcat(e2, _norm(ca, e2), u[0], ca.fabs(u[0]), tau2, du[0], ca.sum1(du[1:4]), 0.0)
    return ca.Function("period", [xa, r, d, pk, pn, gv], [ca.vertcat(y, cs_next, u), out], {"cse": True})


def _norm(ca: Any, sq: Any) -> Any:
    """sqrt(sq) with the derivative 0 (the piece |e| = 0) where sq = 0."""
    return ca.if_else(sq > 0, ca.sqrt(ca.if_else(sq > 0, sq, 1.0)), 0.0)


def _loop_function(key: _Key, G: int) -> Any:
    """F(gains (G,), x0 (12,), plant (21,), nominal (21,), table (20, S + 1), d (D, S), w (M,))
    -> (metrics (M,), grad of w . metrics (G + 12 + 21 + 21,), final state (12,))."""
    import casadi as ca

    if key in _CACHE:
        return _CACHE[key]
    period = _period_function(key, G)
    S, dtc = key.n_samples, key.dt * key.ctrl_every
    loop = period.mapaccum("flight", S)
    gains = ca.MX.sym("gains", G)
    x0 = ca.MX.sym("x0", 12)
    phys = ca.MX.sym("plant", N_PHYS)
    nom = ca.MX.sym("nominal", N_PHYS)
    table = ca.MX.sym("table", 20, S + 1)
    dist = ca.MX.sym("d", period.size1_in(2), S)
    w = ca.MX.sym("w", len(METRICS))
    xa0 = ca.vertcat(x0, ca.DM.zeros(XA_SIZE - 12))
    xas, outs = loop(xa0, table[:, 0:S], dist, _packed_of(ca, phys), _packed_of(ca, nom), gains)
    x_end = xas[0:12, S - 1]
    R_end = ca.reshape(table[:, S], 5, 4).T
    e2_end = ca.sumsqr(x_end[0:3] - R_end[0:3, 0])
    e_end = _norm(ca, e2_end)
    T = S * dtc  # the error integral's span, the effort's and the flight's (a whole number of periods)

    def trapezoid(row: Any, end: Any) -> Any:
        return dtc * (ca.sum2(row) - 0.5 * row[0] - 0.5 * row[S - 1]) + 0.5 * (row[S - 1] + end) * dtc

    values = {
        "rmse": ca.sqrt(trapezoid(outs[0, :], e2_end) / T),
        "iae": trapezoid(outs[1, :], e_end),
        "max_error": _norm(ca, ca.fmax(ca.mmax(outs[0, :]), e2_end)),
        "final_error": e_end,
        "peak_thrust": ca.mmax(outs[3, :]),
        "rms_thrust": ca.sqrt(ca.sumsqr(outs[2, :]) * dtc / T),
        "peak_torque": _norm(ca, ca.mmax(outs[4, :])),
        "rms_torque": ca.sqrt(ca.sum2(outs[4, :]) * dtc / T),
        "chattering_T": (ca.sum2(outs[5, :]) - outs[5, 0]) / T,
        "chattering_tau": (ca.sum2(outs[6, :]) - outs[6, 0]) / T,
    }
    m = ca.vertcat(*(values[n] for n in METRICS))
    objective = ca.dot(w, m)
    wrt = ca.vertcat(gains, x0, phys, nom)
    opts: dict[str, Any] = {}
    if key.jit:  # C code through the system's compiler: a few seconds once, then several times faster
        opts = {"jit": True, "compiler": "shell", "jit_cleanup": True,
                "jit_options": {"flags": list(_JIT_FLAGS), "verbose": False}}
    F = ca.Function("flight_gradient", [gains, x0, phys, nom, table, dist, w],
                    [m, ca.gradient(objective, wrt), x_end], opts)
    _CACHE[key] = F
    return F


_FORWARD: dict[tuple[_Key, int], Any] = {}  # the lane loop, or why it could not be built
_WARNED: set[str] = set()
N_ROWS = 7
"""The forward loop's rows per sample: |e|^2, |e|, T^2, |T|, |tau|^2, |dT|, sum |dtau| (then
each row's tangent along each direction, row-major by direction)."""


def _forward_step(key: _Key, G: int, nd: int) -> Any:
    """One control period and its tangents along ``nd`` directions of the gains vector:
    ([xa, vec(dxa) (24, nd)], r, d, pk, pn, gains, vec(dgains) (G, nd)) -> ([xa', vec(dxa')],
    [the N_ROWS rows, vec(their tangents) (N_ROWS, nd)]); an SX function (CasADi's jtimes)."""
    import casadi as ca

    period = _period_function(key, G)
    xa, dxa = ca.SX.sym("xa", XA_SIZE), ca.SX.sym("dxa", XA_SIZE, nd)
    r, d = ca.SX.sym("r", 20), ca.SX.sym("d", period.size1_in(2))
    pk, pn = ca.SX.sym("p", 30), ca.SX.sym("pn", 30)
    gv, dg = ca.SX.sym("gains", G), ca.SX.sym("dgains", G, nd)
    xn, out = period(xa, r, d, pk, pn, gv)
    rows = ca.vertcat(out[0], out[1], out[2] * out[2], out[3], out[4], out[5], out[6])
    wrt, seed = ca.vertcat(xa, gv), ca.vertcat(dxa, dg)
    dxn, drows = ca.jtimes(xn, wrt, seed), ca.jtimes(rows, wrt, seed)
    return ca.Function("period_forward", [ca.vertcat(xa, ca.vec(dxa)), r, d, pk, pn, gv, ca.vec(dg)],
                       [ca.vertcat(xn, ca.vec(dxn)), ca.vertcat(rows, ca.vec(drows))], {"cse": True})


def _forward_loop(key: _Key, G: int, nd: int) -> Any:
    """The flight's lane loop (symbolic.lanes) of :func:`_forward_step`, the peaks of |e|^2,
    |T| and |tau|^2 with their tangents."""
    from .symbolic import lanes

    k = (dataclasses.replace(key, jit=False), nd)
    if k not in _FORWARD:
        tangents = [tuple(N_ROWS + N_ROWS * q + m for q in range(nd)) for m in range(N_ROWS)]
        try:
            _FORWARD[k] = lanes.lane_loop(_forward_step(key, G, nd), (1, 2), (
                lanes.Peak(0, tangents[0]), lanes.Peak(3, tangents[3]), lanes.Peak(4, tangents[4])))
        except (ParameterError, RuntimeError, OSError) as exc:
            _FORWARD[k] = exc  # not tried again in this process
    if isinstance(_FORWARD[k], Exception):
        raise _FORWARD[k]
    return _FORWARD[k]


def _forward_metrics(res: Any, r_end: np.ndarray, nd: int, S: int, dtc: float) -> tuple[np.ndarray, np.ndarray]:
    """(metrics (N, M) in METRICS' order, their tangents (N, M, nd)) from the lane loop's sums,
    first and last samples and peaks, closed by the final state (as :func:`_loop_function`)."""
    T = S * dtc

    def row(a: np.ndarray, m: int) -> tuple[np.ndarray, np.ndarray]:
        return a[:, m], a[:, [N_ROWS + N_ROWS * q + m for q in range(nd)]]

    def trapezoid(m: int, end: np.ndarray, d_end: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        (s, ds), (f, df), (la, dla) = row(res.total, m), row(res.first, m), row(res.last, m)
        return (dtc * (s - 0.5 * f - 0.5 * la) + 0.5 * (la + end) * dtc,
                dtc * (ds - 0.5 * df - 0.5 * dla) + 0.5 * (dla + d_end) * dtc)

    def root(v: np.ndarray, dv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """sqrt with the derivative 0 where v = 0 (the piece |e| = 0, as _norm)."""
        out = np.sqrt(np.maximum(v, 0.0))
        return out, np.where((v > 0)[:, None], dv / (2.0 * np.where(out > 0, out, 1.0))[:, None], 0.0)

    x_end = res.state[:, :12]
    dx_end = np.stack([res.state[:, XA_SIZE * (1 + q) : XA_SIZE * (1 + q) + 3] for q in range(nd)], axis=1)
    gap = x_end[:, :3] - r_end
    e2_end = np.sum(gap * gap, axis=1)
    de2_end = 2.0 * np.einsum("nj,nqj->nq", gap, dx_end)
    e_end, de_end = root(e2_end, de2_end)
    values: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    tr, dtr = trapezoid(0, e2_end, de2_end)
    values["rmse"] = root(tr / T, dtr / T)
    values["iae"] = trapezoid(1, e_end, de_end)
    peak_e2, peak_de2 = res.peaks[0][:, 0], res.peaks[0][:, 1:]  # at the first sample that attains it
    # fmax(peak, end) on the piece it is on (CasADi's fmax: each side half at a tie)
    side = np.where(peak_e2 > e2_end, 1.0, np.where(peak_e2 < e2_end, 0.0, 0.5))[:, None]
    values["max_error"] = root(np.fmax(peak_e2, e2_end), side * peak_de2 + (1.0 - side) * de2_end)
    values["final_error"] = (e_end, de_end)
    values["peak_thrust"] = (res.peaks[1][:, 0], res.peaks[1][:, 1:])
    s2, ds2 = row(res.total, 2)
    values["rms_thrust"] = root(s2 * dtc / T, ds2 * dtc / T)
    values["peak_torque"] = root(res.peaks[2][:, 0], res.peaks[2][:, 1:])
    s4, ds4 = row(res.total, 4)
    values["rms_torque"] = root(s4 * dtc / T, ds4 * dtc / T)
    for name, m in (("chattering_T", 5), ("chattering_tau", 6)):
        (s, ds), (f, df) = row(res.total, m), row(res.first, m)
        values[name] = ((s - f) / T, (ds - df) / T)
    return (np.stack([values[m][0] for m in METRICS], axis=1), np.stack([values[m][1] for m in METRICS], axis=1))


DISTURBANCE_CACHE_BYTES = 128 * 2**20
"""The most bytes :func:`_disturbance_samples` keeps (a choice of this module: the shipped tune
study's 200 draws of 8 s at 1 kHz take 38 MB). A tuner differentiates the same draws at every
evaluation, and a draw's disturbance does not depend on the gains."""
_DISTURBANCES: collections.OrderedDict[bytes, tuple[tuple[int, ...], np.ndarray]] = collections.OrderedDict()
_DISTURBANCES_LOCK = threading.Lock()


def _disturbance_samples(kinds: np.ndarray, offsets: np.ndarray, prm: np.ndarray, times: np.ndarray,
                         clock: tuple[int, int, float]) -> np.ndarray:
    """:func:`_stage_disturbances`, kept for the next call with the same terms, parameters and
    clock (S, ctrl_every, dt): the channels that are not zero, least recently used dropped
    beyond :data:`DISTURBANCE_CACHE_BYTES`."""
    key = hashlib.sha256(b"".join([np.asarray(kinds, np.int64).tobytes(), np.asarray(offsets, np.int64).tobytes(),
                                   np.asarray(prm, float).tobytes(), repr(clock).encode()])).digest()
    with _DISTURBANCES_LOCK:
        hit = _DISTURBANCES.get(key)
        if hit is not None:
            _DISTURBANCES.move_to_end(key)
    if hit is not None:
        out = np.zeros((6, times.size))
        out[list(hit[0])] = hit[1]
        return out
    out = _stage_disturbances(kinds, offsets, prm, times)
    channels = tuple(int(c) for c in np.flatnonzero(np.any(out != 0.0, axis=1)))
    with _DISTURBANCES_LOCK:
        _DISTURBANCES[key] = (channels, out[list(channels)].copy())
        total = sum(v[1].nbytes for v in _DISTURBANCES.values())
        while total > DISTURBANCE_CACHE_BYTES and len(_DISTURBANCES) > 1:
            total -= _DISTURBANCES.popitem(last=False)[1][1].nbytes
    return out


def _stage_disturbances(kinds: np.ndarray, offsets: np.ndarray, prm: np.ndarray, times: np.ndarray) -> np.ndarray:
    """(6, len(times)) channel accelerations of time-only terms at ``times`` (one vehicle's
    row ``prm``), as :func:`quadlaw.disturbances._kernel.disturbance_into` sums them."""
    out = np.zeros((6, times.size))
    for kind, o in zip(kinds, offsets):
        if kind == constant.CODE:
            out += prm[o + constant.DELTA : o + constant.DELTA + 6, None]
        elif kind == step.CODE:
            on = times >= prm[o + step.T_ON]
            out += prm[o + step.DELTA : o + step.DELTA + 6, None] * on
        elif kind == sinusoid.CODE:
            on = times >= prm[o + sinusoid.T_ON]
            wave = prm[o + sinusoid.AMPLITUDE] * np.sin(2.0 * math.pi * prm[o + sinusoid.FREQUENCY] * times
                                                        + prm[o + sinusoid.PHASE])
            out[int(prm[o + sinusoid.CHANNEL])] += np.where(on, wave, 0.0)
        else:  # sum of sines, term by term in the kernel's order
            acc = np.zeros(times.size)
            for k in range(int(prm[o + sum_of_sines.COUNT])):
                q = o + sum_of_sines.COMPONENTS + SC_SIZE * k
                acc += prm[q + SC_AMPLITUDE] * np.sin(prm[q + SC_OMEGA] * times + prm[q + SC_PHASE])
            out[int(prm[o + sum_of_sines.CHANNEL])] += acc
    return out


def _check_covered(plan: Any) -> None:
    ctrl = plan.controller
    if not isinstance(ctrl, (_Cascade, GeometricSE3)):
        raise ParameterError(
            f"controller must be a built-in cascade (fl-pd, fl-backstepping, fl-smc, fl-smc-eq, pid, pid-ff, pid-lqr) or se3 "
            f"for the gradient, got {getattr(ctrl, 'name', ctrl)!r}"
        )
    rules = (
        (plan.actuators == "ideal", f"actuators must be 'ideal' for the gradient, got {plan.actuators!r}"),
        (plan.plant == "euler", f"plant must be 'euler' for the gradient, got {plan.plant!r}"),
        (plan.floor is None, "floor must be None for the gradient (contact is not differentiated)"),
        (not plan.events, "events must be empty for the gradient"),
        (plan.measurement.delay_steps(plan.dt) == 0 and not np.any(plan.measurement.noise_std() > 0),
         "measurement must be the true state (no noise, no delay) for the gradient"),
    )
    for ok, message in rules:
        if not ok:
            raise ParameterError(message)
    if plan.n_steps % plan.ctrl_every:
        raise ParameterError(
            f"duration must be a whole number of control periods of {plan.control_period:g} s for the gradient, "
            f"got {plan.duration!r}"
        )


def _start(flight: Any) -> tuple[np.ndarray, Any]:
    """(initial state (N, 12), realized disturbance terms (kinds, offsets, prm)) of the flight,
    as ``Simulation.reset`` makes them (the same generators, drawn in the same order), after
    refusing what the gradient does not cover."""
    from .disturbances.base import combine
    from .disturbances.user import split_user
    from .sim.seeds import Generators
    from .sim.stepping import Simulation

    plan = flight.plan
    _check_covered(plan)
    if split_user(plan.disturbances)[1] is not None:
        raise ParameterError("disturbance: the gradient covers the built-in kinds of time only, not a UserDisturbance")
    x0 = np.array(Simulation(dataclasses.replace(flight, save_every=0)).state, dtype=float)
    dist = combine(plan.disturbances, plan.n, Generators(plan.seeds()), plan.plant_rows())
    bad = sorted({int(k) for k in dist[0]} - set(_TIME_KINDS))
    if bad:
        from .disturbances.kinds import KINDS

        names = ", ".join(KINDS.by_code(k).name for k in bad)
        raise ParameterError("disturbance: the gradient covers the kinds of time only (constant, step, sinusoid, "
                             f"random), got {names}, which depend on the state")
    return x0, dist


def check_flight(flight: Any) -> None:
    """Raise :class:`~quadlaw.errors.ParameterError` (one line naming the option) unless
    :func:`flight_gradient` covers ``flight``."""
    from .sim.flight import Flight

    if not isinstance(flight, Flight):
        raise ParameterError(f"flight must be a Flight, got {type(flight).__name__}")
    _start(flight)


def _spec_jacobian(ctrl: Any, design: QuadParams, dt: float, fields: Sequence[str]) -> np.ndarray:
    """(F, G) d(gains)/d(field) of ``ctrl.spec(design, dt)`` by Richardson-extrapolated central
    differences (a field left at None is set to the value its rule resolves)."""
    bw = Bandwidths.resolve(design, ctrl.omega_position, ctrl.omega_attitude, ctrl.damping)
    rows = []
    for name in fields:
        v = getattr(ctrl, name)
        if v is None:
            v = getattr(bw, name, None)
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ParameterError(f"fields: {name!r} is not a number field of {ctrl.name} (got {v!r})")
        v = float(v)
        h = 1e-5 * max(abs(v), 1e-3)

        def central(step_: float, name: str = name, v: float = v) -> np.ndarray:
            up = dataclasses.replace(ctrl, **{name: v + step_}).spec(design, dt)
            down = dataclasses.replace(ctrl, **{name: v - step_}).spec(design, dt)
            return (up - down) / (2.0 * step_)

        rows.append((4.0 * central(0.5 * h) - central(h)) / 3.0)
    return np.array(rows).reshape(len(rows), -1)


def _nominal_jacobian(ctrl: Any, design: QuadParams, dt: float) -> np.ndarray:
    """(21, G) d(gains)/d(physical parameter) of the controller's vehicle: mass and inertia (the
    entries a built-in rule reads), zero for the rest; a symmetric J change split evenly."""
    G = ctrl.spec(design, dt).size
    out = np.zeros((N_PHYS, G))

    def at(**kw: Any) -> np.ndarray:
        return ctrl.spec(dataclasses.replace(design, **kw), dt)

    h = 1e-5 * design.mass
    d1 = (at(mass=design.mass + 0.5 * h) - at(mass=design.mass - 0.5 * h)) / h
    d2 = (at(mass=design.mass + h) - at(mass=design.mass - h)) / (2.0 * h)
    out[0] = (4.0 * d1 - d2) / 3.0
    J = design.J
    if np.array_equal(at(inertia=1.5 * J), at()):  # the rules read no inertia (every built-in): zero
        return out
    for a in range(3):
        for b in range(a, 3):
            hj = 1e-5 * J[a, a]

            def atJ(s: float, a: int = a, b: int = b) -> np.ndarray:
                Jv = J.copy()
                Jv[a, b] += s
                if a != b:
                    Jv[b, a] += s
                return at(inertia=Jv)

            d = (4.0 * (atJ(0.5 * hj) - atJ(-0.5 * hj)) / hj - (atJ(hj) - atJ(-hj)) / (2.0 * hj)) / 3.0
            if a == b:
                out[2 + 3 * a + b] = d
            else:  # each entry of a symmetric pair carries half
                out[2 + 3 * a + b] = out[2 + 3 * b + a] = 0.5 * d
    return out


def _structural_mask(G: int, cascade: bool) -> np.ndarray:
    """True for the gains vector's structural entries (codes and the period), whose derivative
    is not reported; ``cascade``: the cascade families' block (else the se3 block, all gains)."""
    mask = np.zeros(G, dtype=bool)
    for k in (G_FAMILY, G_DT) + ((C.G_POS_LAW, C.G_ATT_LAW, C.G_DERIV, C.G_ABLATE) if cascade else ()):
        mask[k] = True
    return mask


def _as_weights(objective: str | Mapping[str, float] | Sequence[str]) -> dict[str, float]:
    if isinstance(objective, str):
        objective = {objective: 1.0}
    elif not isinstance(objective, Mapping):
        objective = {name: 1.0 for name in objective}
    weights = {}
    for name, w in objective.items():
        if name not in METRICS:
            raise ParameterError(f"objective: unknown or non-differentiable metric {name!r}; allowed: {', '.join(METRICS)}")
        if isinstance(w, bool) or not isinstance(w, (int, float)) or not math.isfinite(w):
            raise ParameterError(f"objective.{name}: the weight must be a finite number, got {w!r}")
        weights[name] = float(w)
    if not weights:
        raise ParameterError("objective must name at least one metric")
    return weights


def flight_gradient(
    flight: Any,
    objective: str | Mapping[str, float] | Sequence[str] = "rmse",
    fields: Sequence[str] | None = None,
    *,
    check: bool = True,
    jit: bool = False,
    threads: int | None = 1,
    wrt: str | Sequence[str] = "all",
    method: str = "auto",
) -> MetricGradient:
    """Running metrics of every vehicle of ``flight`` and the exact gradient of their weighted sum.

    flight : a :class:`~quadlaw.sim.flight.Flight` (or the arguments of one, as a dict) of a
        built-in cascade (fl-pd, fl-backstepping, fl-smc, fl-smc-eq, pid, pid-ff, pid-lqr) or
        se3, with ideal actuators on the Euler plant (see the module for what is covered);
    objective : a metric name of :data:`METRICS`, several (weight 1 each) or {name: weight};
        every one named is returned in ``metrics``;
    fields : controller fields to differentiate (default: :data:`GAIN_FIELDS`; any number
        field of the controller, e.g. pid's ``integrator_ratio``);
    check : also fly the compiled simulator (``simulator``, ``status``, ``final_state_gap``);
    jit : compile the reverse path's differentiated flight to C with the system's compiler
        (CasADi's ``shell`` compiler): a few seconds once per flight shape and process, then
        several times faster (the forward path is always compiled);
    threads : the vehicles' flights in this many threads (CasADi's ``map``, or groups of 8 on
        the forward path); None: as many as the simulator's kernel uses (numba's thread count);
    wrt : "all" or names of :data:`WRT`: what to differentiate with respect to (what is not
        asked is None in the result);
    method : "auto" (``forward`` when only ``fields`` are asked and a C compiler is there, else
        ``reverse``, compiled with ``jit``), "forward" or "reverse" (:data:`METHODS`).
    """
    from .sim.flight import Flight
    from .sim.simulate import simulate
    from .symbolic import control as SC

    if isinstance(flight, Mapping):
        flight = Flight(**flight)
    if not isinstance(flight, Flight):
        raise ParameterError(f"flight must be a Flight, got {type(flight).__name__}")
    if not isinstance(jit, bool):
        raise ParameterError(f"jit must be True or False, got {jit!r}")
    weights = _as_weights(objective)
    asked = _as_wrt(wrt)
    plan = flight.plan
    _check_covered(plan)
    ctrl = plan.controller
    fields = tuple(GAIN_FIELDS if fields is None else fields)
    known = {f.name for f in dataclasses.fields(ctrl) if f.init}
    for name in fields:
        if name not in known:
            raise ParameterError(f"fields: {name!r} is not a field of {ctrl.name}; fields: {', '.join(sorted(known))}")
    path = _choose_method(method, asked, fields, jit)
    n, dt, E = plan.n, plan.dt, plan.ctrl_every
    Tc, S = plan.control_period, plan.n_samples
    plants = plan.plant_rows()
    nominals = plan.nominals if len(plan.nominals) == n else plan.nominals * n
    believes = plan.nominals is plan.plants  # no nominal: the controller's vehicle is the plant
    x0, dist = _start(flight)
    disturbed = dist[0].size > 0
    tc = np.append(np.arange(S) * Tc, S * Tc)
    # per period: t_k and t_k + h/2 for each of its steps, then the period's end (the kernel's stage times)
    t_steps = (np.arange(S)[:, None] * E + np.arange(E)[None, :]) * dt
    stage_t = np.hstack([np.stack([t_steps, t_steps + 0.5 * dt], axis=2).reshape(S, 2 * E),
                         t_steps[:, -1:] + dt]).ravel()
    weight_vec = np.array([weights.get(m, 0.0) for m in METRICS])
    tables: dict[int, np.ndarray] = {}
    G = C.GAINS.size
    mask = _structural_mask(G, not isinstance(ctrl, GeometricSE3))
    jacobians: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # per distinct controller's vehicle
    calls: dict[_Key, list[int]] = {}
    inputs = []
    for i in range(n):
        design = nominals[i]
        gains = ctrl.spec(design, Tc)
        shape: Any = "se3" if isinstance(ctrl, GeometricSE3) else SC.cascade_shape(gains)
        if id(design) not in jacobians:
            jacobians[id(design)] = (_nominal_jacobian(ctrl, design, Tc),
                                     _spec_jacobian(ctrl, design, Tc, fields) if fields else np.zeros((0, G)))
        ref = plan.references[i if len(plan.references) == n else 0]
        if id(ref) not in tables:
            tables[id(ref)] = np.ascontiguousarray(ref.evaluate(tc).reshape(-1, 20).T)
        if disturbed:
            prm = dist[2][i if dist[2].shape[0] > 1 else 0]
            d = _disturbance_samples(dist[0], dist[1], prm, stage_t, (S, E, float(dt))).T.reshape(S, -1).T
        else:
            d = np.zeros((1, S))
        inputs.append((gains, x0[i], _phys(plants[i]), _phys(design), tables[id(ref)], d, weight_vec))
        calls.setdefault(_Key(shape, S, E, float(dt), disturbed, jit), []).append(i)
    threads = _threads(threads)
    if path == "forward":
        try:
            values, d_fields, ends = _run_forward(calls, inputs, plans_rows=(plants, nominals), jacobians=jacobians,
                                                  mask=mask, weight_vec=weight_vec, n=n, nd=len(fields), S=S, dtc=Tc,
                                                  threads=threads)
        except (ParameterError, RuntimeError, OSError) as exc:  # no vector form of an operation, a compiler failure
            if method == "forward":
                raise
            why = str(exc).splitlines()[0][:200] if str(exc) else type(exc).__name__
            if why not in _WARNED:
                _WARNED.add(why)
                print(f"quadlaw: warning: the gradient's forward lane loop is unavailable ({why}); "
                      "CasADi's reverse sweep instead", file=sys.stderr, flush=True)
            path = "reverse-jit" if jit else "reverse"
    if path != "forward":
        rows = _run_reverse(calls, inputs, jacobians=jacobians, nominals=nominals, mask=mask, believes=believes,
                            n=n, G=G, threads=threads)
        values = np.stack([r[0] for r in rows])
        d_fields = np.stack([r[5] for r in rows]) if fields else np.zeros((n, 0))
        ends = np.stack([r[6] for r in rows])
    metrics = {name: values[:, k] for k, name in enumerate(METRICS) if name in weights}
    simulator: dict[str, np.ndarray] = {}
    status: tuple[str, ...] = ()
    gap = math.nan
    if check:
        res = simulate(dataclasses.replace(flight, save_every=0))
        simulator = {name: np.asarray(res.metrics[name], dtype=float) for name in metrics}
        status = tuple(str(s.value if hasattr(s, "value") else s) for s in res.status)
        ok = np.asarray(res.success, dtype=bool)
        if ok.any():
            gap = float(np.max(np.abs(ends[ok] - res.final_state[ok]) / np.maximum(1.0, np.abs(res.final_state[ok]))))
    others: dict[str, Any] = dict.fromkeys(("d_gains", "d_initial_state", "d_mass", "d_inertia", "d_nominal_mass",
                                            "d_nominal_inertia"))
    if path != "forward":
        d_plant = np.stack([r[3] for r in rows])
        d_nom = np.stack([r[4] for r in rows])
        full = {
            "gains": {"d_gains": np.stack([r[1] for r in rows])},
            "initial_state": {"d_initial_state": np.stack([r[2] for r in rows])},
            "plant": {"d_mass": d_plant[:, 0], "d_inertia": d_plant[:, 2:11].reshape(n, 3, 3)},
            "nominal": {"d_nominal_mass": d_nom[:, 0], "d_nominal_inertia": d_nom[:, 2:11].reshape(n, 3, 3)},
        }
        for name in asked:
            others.update(full.get(name, {}))
    return MetricGradient(
        metrics=metrics, simulator=simulator, weights=weights,
        objective=values @ weight_vec,
        d_fields={name: d_fields[:, k].copy() for k, name in enumerate(fields)},
        status=status, final_state_gap=gap, method=path, **others,
    )


def _as_wrt(wrt: str | Sequence[str]) -> tuple[str, ...]:
    names = (wrt,) if isinstance(wrt, str) else tuple(wrt)
    if names == ("all",):
        return WRT
    bad = [w for w in names if w not in WRT]
    if bad or not names:
        raise ParameterError(f"wrt must be 'all' or names of {', '.join(WRT)}, got {wrt!r}")
    return names


def _choose_method(method: str, asked: Sequence[str], fields: Sequence[str], jit: bool) -> str:
    """The path :func:`flight_gradient` takes (:data:`METHODS`)."""
    from .symbolic.lanes import compiler

    reverse = "reverse-jit" if jit else "reverse"
    if method == "reverse":
        return reverse
    fields_only = set(asked) <= {"fields"} and len(fields) > 0
    if method == "forward":
        if not fields_only:
            raise ParameterError(f"method: 'forward' differentiates controller fields only (wrt='fields', at least one "
                                 f"field), got wrt={tuple(asked)!r} and fields={tuple(fields)!r}")
        if compiler() is None:
            raise ParameterError("method: 'forward' needs a C compiler (gcc or cc on the PATH, or $CC)")
        return "forward"
    if method != "auto":
        raise ParameterError(f"method must be 'auto', 'forward' or 'reverse', got {method!r}")
    return "forward" if fields_only and compiler() is not None else reverse


def _run_reverse(calls: dict, inputs: list, *, jacobians: dict, nominals: Sequence[QuadParams], mask: np.ndarray,
                 believes: bool, n: int, G: int, threads: int) -> list[tuple]:
    """CasADi's reverse sweep per flight shape: per vehicle (metrics, d_gains, d_x0, d_plant,
    d_nominal, d_fields, final state)."""
    outputs: list[Any] = [None] * n
    for key, idx in calls.items():  # one call of the batch's map per flight shape
        F = _loop_function(key, G)
        if len(idx) == 1:
            outputs[idx[0]] = [np.array(o) for o in F(*inputs[idx[0]])]
            continue
        mapped = F.map(len(idx), "thread", threads) if threads > 1 else F.map(len(idx))
        out = mapped(*(np.hstack([np.reshape(inputs[i][k], (len(inputs[i][k]), -1)) for i in idx]) for k in range(7)))
        for j, i in enumerate(idx):
            outputs[i] = [np.array(o)[:, j : j + 1] for o in out]
    rows = []
    for i in range(n):
        m, grad, x_end = (o.ravel() for o in outputs[i])
        d_nominal_gains, d_field_gains = jacobians[id(nominals[i])]
        d_g = np.where(mask, 0.0, grad[:G])
        d_plant = grad[G + 12 : G + 12 + N_PHYS].copy()
        d_nom = grad[G + 12 + N_PHYS :] + d_nominal_gains @ d_g
        d_fields = d_field_gains @ d_g
        if believes:
            d_plant, d_nom = d_plant + d_nom, np.zeros_like(d_nom)
        rows.append((m, d_g, grad[G : G + 12], d_plant, d_nom, d_fields, x_end))
    return rows


def _run_forward(calls: dict, inputs: list, *, plans_rows: tuple, jacobians: dict, mask: np.ndarray,
                 weight_vec: np.ndarray, n: int, nd: int, S: int, dtc: float,
                 threads: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The forward lane loops per flight shape: (metrics (N, M), d(objective)/d(field) (N, nd),
    final states (N, 12)). The directions are d(gains)/d(field) (structural entries zero), so
    each tangent is a field's derivative."""
    plants, nominals = plans_rows
    values = np.empty((n, len(METRICS)))
    d_fields = np.empty((n, nd))
    ends = np.empty((n, 12))
    G = mask.size
    for key, idx in calls.items():
        loop = _forward_loop(key, G, nd)
        x0 = np.zeros((len(idx), XA_SIZE * (1 + nd)))
        x0[:, :12] = [inputs[i][1] for i in idx]
        seeds = [np.where(mask[:, None], 0.0, jacobians[id(nominals[i])][1].T).T.ravel() for i in idx]
        fixed = [np.array([plants[i].packed for i in idx]), np.array([nominals[i].packed for i in idx]),
                 np.array([inputs[i][0] for i in idx]), np.array(seeds)]
        tables: dict[int, np.ndarray] = {}  # one row-major copy per distinct reference table
        for i in idx:
            if id(inputs[i][4]) not in tables:
                tables[id(inputs[i][4])] = np.ascontiguousarray(inputs[i][4].T[:S])
        res = loop.run(x0, fixed, [[tables[id(inputs[i][4])] for i in idx], [np.ascontiguousarray(inputs[i][5].T) for i in idx]],
                       threads=threads)
        r_end = np.array([inputs[i][4][[0, 5, 10], S] for i in idx])
        m, dm = _forward_metrics(res, r_end, nd, S, dtc)
        values[idx] = m
        d_fields[idx] = np.einsum("nmq,m->nq", dm, weight_vec)
        ends[idx] = res.state[:, :12]
    return values, d_fields, ends


def _threads(threads: int | None) -> int:
    if threads is None:
        import numba

        return int(numba.get_num_threads())
    if isinstance(threads, bool) or not isinstance(threads, int) or threads < 1:
        raise ParameterError(f"threads must be an int >= 1 or None, got {threads!r}")
    return threads


def _as_vehicles(vehicle: QuadParams | Sequence[QuadParams]) -> list[QuadParams]:
    vs = [vehicle] if isinstance(vehicle, QuadParams) else list(vehicle)
    if not vs or not all(isinstance(v, QuadParams) for v in vs):
        raise ParameterError("vehicle must be a QuadParams or a non-empty sequence of them")
    return vs


def rmse_gradient(
    vehicle: QuadParams | Sequence[QuadParams],
    controller: FeedbackLinearizationPD | None = None,
    reference: refs.Reference | None = None,
    *,
    duration: float = 10.0,
    dt: float = 1e-3,
    control_rate: float | None = None,
    initial_state: object | None = None,
    nominal: QuadParams | None = None,
    check: bool = True,
    jit: bool = False,
) -> FlightGradient:
    """The position RMSE (m) of each vehicle's fl-pd flight and its exact gradient with
    respect to :data:`GAIN_FIELDS`, the initial state and the plant's mass and inertia
    (:func:`flight_gradient` of that flight).

    vehicle : one QuadParams or N (a batch; one gradient per vehicle);
    controller : an ``fl-pd`` (FeedbackLinearizationPD; default: its defaults), any derivative
        mode;
    reference : a Reference (default: a 1 m step in x);
    duration, dt, control_rate : as :func:`quadlaw.simulate` (duration a whole number of control
        periods);
    initial_state : (12,) or (N, 12) (default: at rest at the reference's start);
    nominal : the controller's vehicle, held fixed (default: each plant itself, differentiated
        with it: with ideal actuators eqs. (10)-(11) then cancel mass and inertia, and their
        derivatives vanish unless a limit is active);
    check, jit : as :func:`flight_gradient`.
    """
    from .sim.flight import Flight

    vs = _as_vehicles(vehicle)
    ctrl = FeedbackLinearizationPD() if controller is None else controller
    if not isinstance(ctrl, FeedbackLinearizationPD):
        raise ParameterError(f"controller must be an fl-pd (FeedbackLinearizationPD), got {type(ctrl).__name__}")
    ref = refs.Step(end=(1.0, 0.0, 0.0)) if reference is None else reference
    if not isinstance(ref, refs.Reference):
        raise ParameterError(f"reference must be a Reference, got {type(ref).__name__}")
    if nominal is not None and not isinstance(nominal, QuadParams):
        raise ParameterError(f"nominal must be a QuadParams or None, got {type(nominal).__name__}")
    if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
        raise ParameterError(f"dt must be a finite number > 0 s, got {dt!r}")
    rate = 1.0 / dt if control_rate is None else float(control_rate)
    ratio = 1.0 / (dt * rate)
    every = round(ratio)
    if every < 1 or abs(every - ratio) > 1e-9 * ratio:
        raise ParameterError(f"control_rate must divide 1/dt = {1 / dt:g} Hz, got {control_rate!r}")
    Tc = dt * every
    n_samples = round(duration / Tc)
    if n_samples < 2 or abs(n_samples * Tc - duration) > 1e-9 * max(1.0, duration):
        raise ParameterError(f"duration must be a whole number (>= 2) of control periods of {Tc:g} s, got {duration!r}")
    if ctrl.attitude_derivatives not in _supported():
        raise ParameterError(
            f"attitude_derivatives must be one of {', '.join(_supported())} for the gradient, got {ctrl.attitude_derivatives!r}"
        )
    x0 = ref.initial_state() if initial_state is None else np.asarray(initial_state, dtype=float)
    if not np.all(np.isfinite(x0)):
        raise ParameterError("initial_state must be finite")
    flight = Flight(vs, ctrl, ref, duration=duration, dt=dt, control_rate=rate,
                    initial_state=np.broadcast_to(x0, (len(vs), 12)).copy(), nominal=nominal, save_every=0)
    g = flight_gradient(flight, "rmse", GAIN_FIELDS, check=check, jit=jit)
    return FlightGradient(
        rmse=g.metrics["rmse"], rmse_simulator=g.simulator.get("rmse", np.full(len(vs), np.nan)),
        d_gains=g.d_fields, d_initial_state=g.d_initial_state, d_mass=g.d_mass, d_inertia=g.d_inertia,
        status=g.status, final_state_gap=g.final_state_gap,
    )


def _supported() -> tuple[str, ...]:
    from .symbolic.control import SUPPORTED_DERIVATIVES

    return SUPPORTED_DERIVATIVES


__all__ = ["GAIN_FIELDS", "METRICS", "FlightGradient", "MetricGradient", "check_flight", "flight_gradient", "rmse_gradient"]
