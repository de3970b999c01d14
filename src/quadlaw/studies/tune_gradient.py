"""``quadlaw tune --method gradient``: L-BFGS-B over the declared gain ranges.

The cost is the study's own (``study.tune.cost`` over the training draws, the same draws and
seeds for every evaluation, so it is a deterministic function of the gains). Its gradient is
exact by default (``scheme="exact"``): the survivors' flights are differentiated by
:func:`quadlaw.gradient.flight_gradient` (the symbolic closed loop, the simulator's own
computation to rounding), and the gradient of the cost is the mean over the survivors of the
gradient of each flight's weighted metrics; the divergence fraction, a count, is piecewise
constant and contributes nothing (a limit or switch is differentiated on the piece the flight
is on). Each evaluation flies the training draws once in the simulator (the cost, as optuna's
trials do) and once more through the differentiated symbolic loop (the gradient), and counts
as one trial of the budget ``study.tune.trials``. A study the symbolic loop does not cover
(another controller family, a state-dependent disturbance, the rotor plant, ...) is refused
by name; ``scheme="forward"`` or ``"central"`` (the Python API) uses differences of the cost
instead, at ``n`` or ``2 n`` evaluations a gradient for ``n`` gains, each counted.

Variables: a ``uniform`` range is searched on its own scale, a ``loguniform`` one on the log
scale, both normalized to [0, 1]; ``choice`` ranges are refused. The start is the
controller's own values (clipped into the ranges); the step of the differences is
``STEP`` of the normalized range.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from ..errors import ParameterError

STEP = 1e-3
"""Difference step, as a fraction of each normalized range (a choice of this module)."""
SCHEMES = ("exact", "central", "forward")
COUNTED = ("time_limited", "time_saturated", "n_limited")
"""Cost terms that count samples: piecewise constant in the gains, derivative zero."""


class _Budget(Exception):
    """The trial budget is spent."""


def search_gradient(spec: Any, start: dict, start_cost: float, evaluate: Callable[[str, dict], tuple[float, dict]],
                    rows: list, scheme: str = "exact",
                    gradient: Callable[[str, dict], dict[str, float]] | None = None,
                    clock: Callable[[], float] | None = None) -> tuple[dict, float]:
    """(best fields, best cost) of L-BFGS-B from ``start``; appends one row per evaluation.
    ``scheme``: "exact" (``gradient(label, fields)``: d(cost)/d(field) at the point
    ``evaluate`` flew under ``label``; one evaluation a gradient), forward differences (n
    evaluations a gradient) or central ones (2 n). ``clock``: each row's ``seconds`` (s since the
    search began, its gradient included)."""
    from scipy.optimize import minimize

    if scheme not in SCHEMES:
        raise ParameterError(f"scheme must be one of {', '.join(SCHEMES)}, got {scheme!r}")
    if scheme == "exact" and gradient is None:
        raise ParameterError("scheme 'exact' needs gradient= (d cost / d field at an evaluated point)")

    names = [n for n, _ in spec.gains]
    lo, hi, logs = [], [], []
    for name, d in spec.gains:
        if d.kind == "choice":
            raise ParameterError(f"study.tune.gains.{name}: --method gradient needs a uniform or loguniform range, got choice")
        a, b = float(d.args[0]), float(d.args[1])
        log = d.kind == "loguniform"
        lo.append(math.log(a) if log else a)
        hi.append(math.log(b) if log else b)
        logs.append(log)
    lo_a, hi_a, log_a = np.array(lo), np.array(hi), np.array(logs)

    def fields(z: np.ndarray) -> dict:
        v = lo_a + np.clip(z, 0.0, 1.0) * (hi_a - lo_a)
        v = np.where(log_a, np.exp(v), v)
        return {n: float(x) for n, x in zip(names, v)}

    z0, inside = [], True
    for (name, d), log, a, b in zip(spec.gains, logs, lo, hi):
        v = start.get(name)
        v = 0.5 * (d.args[0] + d.args[1]) if v is None else float(v)
        z = ((math.log(v) if log else v) - a) / (b - a)
        inside = inside and 0.0 <= z <= 1.0 and start.get(name) is not None
        z0.append(min(1.0, max(0.0, z)))
    z0_a = np.array(z0)
    state: dict[str, Any] = {"n": 0, "best": (math.inf, {}), "first": inside}
    if inside:
        state["best"] = (start_cost, {n: start[n] for n in names})

    def cost(z: np.ndarray, role: str) -> float:
        if state["n"] >= spec.trials:
            raise _Budget
        f = fields(z)
        state["label"], state["fields"] = f"grad-{state['n']:03d}", f
        c, terms = evaluate(state["label"], f)
        rows.append({"trial": state["n"], **f, "cost": c, "role": role, **{f"term_{k}": v for k, v in terms.items()}})
        if clock is not None:
            rows[-1]["seconds"] = clock()
        state["n"] += 1
        if c < state["best"][0]:
            state["best"] = (c, f)
        return c

    def fun(z: np.ndarray) -> tuple[float, np.ndarray]:
        if state["first"]:  # the start, flown already as "start": no trial spent
            state["first"] = False
            c = start_cost
            state["label"], state["fields"] = "start", {n: start[n] for n in names}
        else:
            c = cost(z, "point")
        if scheme == "exact":
            d = gradient(state["label"], state["fields"])
            if clock is not None and rows and state["label"] != "start":
                rows[-1]["seconds"] = clock()
            v = lo_a + np.clip(z, 0.0, 1.0) * (hi_a - lo_a)
            dv_dz = (hi_a - lo_a) * np.where(log_a, np.exp(v), 1.0)  # field = exp(v) on a log range
            return c, np.array([d[n] for n in names]) * dv_dz
        g = np.empty_like(z)
        for i in range(z.size):  # one-sided at a bound
            up, down = min(1.0, z[i] + STEP), max(0.0, z[i] - STEP)
            if scheme == "forward":
                up, down = (up, z[i]) if up > z[i] else (z[i], down)
            e = np.zeros_like(z)
            e[i] = up - z[i]
            cu = c if up == z[i] else cost(z + e, "difference")
            e[i] = down - z[i]
            cd = c if down == z[i] else cost(z + e, "difference")
            g[i] = (cu - cd) / (up - down)
        return c, g

    try:
        minimize(fun, z0_a, jac=True, method="L-BFGS-B", bounds=[(0.0, 1.0)] * len(names),
                 options={"maxiter": max(1, spec.trials), "maxfun": max(1, spec.trials)})
    except _Budget:
        pass
    best_cost, best = state["best"]
    return dict(best), float(best_cost)


def cost_gradient(study: Any, draws: Any, weights: dict, names: list[str], jit: bool | None = None) -> dict[str, float]:
    """d(cost)/d(field) for ``names``: the mean over the surviving ``draws`` of the gradient of
    each flight's weighted metrics (``weights``: the cost's, its ``diverged`` term and counts
    left out: piecewise constant). ``study``: the variant whose only controller is the point
    evaluated; ``jit``: compile CasADi's reverse sweep to C where the forward lane loops do not
    run (default: when a C compiler is on the PATH)."""
    import shutil

    from ..gradient import flight_gradient
    from .batch import build_flight
    from .engine import plan_chunks

    objective = exact_objective(weights)
    ok = np.asarray(sorted(int(d) for d in draws), dtype=np.int64)
    total = dict.fromkeys(names, 0.0)
    if not ok.size or not objective:
        return total
    if jit is None:
        jit = shutil.which("gcc") is not None or shutil.which("cc") is not None
    for chunk in plan_chunks(study, [(None, ())], ok, set()):
        flight = build_flight(study, chunk.controller, chunk.draws, chunk.values, save_every=0)
        # the fields only: the forward lane loops when a C compiler is there (quadlaw.gradient.METHODS)
        g = flight_gradient(flight, objective, names, check=False, jit=jit, threads=None, wrt="fields")
        for n in names:
            total[n] += float(np.sum(g.d_fields[n]))
    return {n: v / ok.size for n, v in total.items()}


def exact_objective(weights: dict) -> dict[str, float]:
    """The cost's differentiable terms {metric: weight} (``diverged`` and the counts left out);
    refuses a term :func:`quadlaw.gradient.flight_gradient` does not differentiate."""
    from ..gradient import METRICS

    objective = {}
    for m, w in weights.items():
        if m == "diverged" or m in COUNTED:
            continue
        if m not in METRICS:
            raise ParameterError(f"study.tune.cost.{m}: --method gradient differentiates {', '.join(METRICS)} "
                                 f"(and the piecewise-constant diverged, {', '.join(COUNTED)}), got {m!r}")
        objective[m] = w
    return objective


def check_exact(study: Any, weights: dict) -> None:
    """Refuse, before anything is flown, a study whose cost or flights the exact gradient does not
    cover (its first training draw's flight stands for all: the draws vary numbers only)."""
    from ..gradient import check_flight
    from .batch import build_flight
    from .engine import plan_chunks

    exact_objective(weights)
    chunk = plan_chunks(study, [(None, ())], np.zeros(1, dtype=np.int64), set())[0]
    check_flight(build_flight(study, chunk.controller, chunk.draws, chunk.values, save_every=0))
