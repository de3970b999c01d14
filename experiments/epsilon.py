"""The boundary layer eps: the Lyapunov ultimate bound of backstepping and the chattering of
sliding mode against eps, on fig. 7's case (z'' += sin(x), x following a 2 m, 0.1 Hz sinusoid).

Backstepping (eqs. 20-26, generalised with slope c): inside the layer
``V' <= -c e1^2 - kappa zeta^2 + eps/4`` with ``V = (e1^2 + zeta^2) / 2``, so V ends below
``eps / (8 min(c, kappa))``; measured: the largest V of the z channel over the last 5 s.
Sliding mode: chattering (total variation per second of the commanded wrench) against eps.
"""

from __future__ import annotations

import math

import numpy as np

import quadlaw
from quadlaw.progress import Phase
from quadlaw.registry import CONTROLLERS

from . import definitions as D
from . import runner as R

EPS_BS = (0.01, 0.03, 0.1, 0.3, 1.0, 3.0)  # (m/s^2)^2 s... the backstepping layer on x y z
EPS_SMC = (0.005, 0.01, 0.03, 0.1, 0.3, 1.0)  # m/s, the sliding-mode layer on x y z (>= 2.4e-3: sampled rule)


def _case():
    exp = next(e for e in D.paper_experiments(False) if e.name == D.FIG7_MAIN)
    return exp, R.prepare(exp)


def sweep(quick: bool = False, progress: Phase | None = None) -> list[dict]:
    """One row per (law, eps): measured bound or chattering; ``progress`` counts the runs."""
    exp, p = _case()
    duration = 20.0 if quick else 30.0
    rows = []
    eps_bs = EPS_BS[::2] if quick else EPS_BS
    eps_smc = EPS_SMC[::2] if quick else EPS_SMC
    if progress:
        progress.total = len(eps_bs) + len(eps_smc)
    for law, values in (("fl-backstepping", eps_bs), ("fl-smc", eps_smc)):
        for eps in values:
            ctrl = CONTROLLERS.create(law, eps_position=eps)
            res = quadlaw.simulate(p.plant, ctrl, exp.reference, p.disturbances or None, duration=duration,
                                   dt=D.DT, control_rate=D.CONTROL_RATE, save_every=D.SAVE_EVERY,
                                   seed=R.experiment_seeds([exp.name]))
            row = {"controller": law, "eps": eps, "diverged": bool(res.diverged[0]),
                   "chattering": float(res.metrics["chattering_T"][0] + res.metrics["chattering_tau"][0])}
            if not res.diverged[0]:
                t = res.t
                e = res.position_error(0)[:, 2]
                ref = res.reference_of(0)
                e2 = res.state[0, :, 8] - ref[:, 2, 1]
                last = t >= t[-1] - D.STEADY_WINDOW
                row["rms_last_5s_z"] = float(np.sqrt(np.mean(e[last] ** 2)))
                if law == "fl-backstepping":
                    g = ctrl.gains_table(R.vehicle())
                    c, kappa = g["position c"], g["position kappa"]
                    zeta = e2 + c * e
                    row["V_max_last_5s"] = float(np.max(0.5 * (e[last] ** 2 + zeta[last] ** 2)))
                    row["bound eps/(8 min(c, kappa))"] = eps / (8.0 * min(c, kappa))
                    row["eps/4"] = eps / 4.0
            rows.append(row)
            if progress:
                progress.advance(detail=f"{law}, eps = {eps:g}" + (": diverged" if row["diverged"] else ""))
    return rows


def section(rows: list[dict]) -> list[str]:
    from quadlaw.report import markdown_table

    if not rows:
        return []
    bs = [r for r in rows if r["controller"] == "fl-backstepping"]
    smc = [r for r in rows if r["controller"] == "fl-smc"]

    def f(v):
        return "diverged" if v is None else (f"{v:.3g}" if isinstance(v, float) and math.isfinite(v) else "n/a")

    held = [r for r in bs if "V_max_last_5s" in r and r["V_max_last_5s"] <= r["bound eps/(8 min(c, kappa))"]]
    out = [
        "## The boundary layer eps (Lyapunov bound and chattering)",
        "",
        (
            f"Fig. 7's case ({D.FIG7_MAIN}), eps on the position channels only. Backstepping: inside the layer "
            "V' <= -c e1^2 - kappa zeta^2 + eps/4, V = (e1^2 + zeta^2)/2 on z, so V ends below eps / (8 min(c, "
            f"kappa)); the measured V (largest over the last 5 s) is within it for {len(held)} of {len(bs)} values. "
            "Sliding mode as printed: the chattering of the commanded wrench against eps."
        ),
        "",
        markdown_table([
            {"eps": r["eps"], "V max, last 5 s": f(r.get("V_max_last_5s")),
             "eps / (8 min(c, kappa))": f(r.get("bound eps/(8 min(c, kappa))")), "eps / 4": f(r.get("eps/4")),
             "RMS z last 5 s (m)": f(r.get("rms_last_5s_z")), "diverged": r["diverged"]}
            for r in bs
        ]),
        "",
        markdown_table([
            {"eps (m/s)": r["eps"], "chattering (N/s + N m/s)": f(r["chattering"]),
             "RMS z last 5 s (m)": f(r.get("rms_last_5s_z")), "diverged": r["diverged"]}
            for r in smc
        ]),
        "",
    ]
    return out
