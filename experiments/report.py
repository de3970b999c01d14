"""REPORT.md: claims with verdicts and numbers, figures, setup, divergences and limits."""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import pandas as pd

import quadlaw
from quadlaw.control.inversion import AccelerationLimits
from quadlaw.registry import CONTROLLERS
from quadlaw.report import markdown_table
from quadlaw.sim import DivergenceBounds

from . import definitions as D
from .claims import (
    MIXED,
    NOT_SUPPORTED,
    SUPPORTED,
    ClaimResult,
    first_divergence,
    largest_survived,
    sweep_peaks,
)
from .rules import RULES_VERSION


@dataclasses.dataclass
class FigureOut:
    spec: D.FigureSpec
    png: Path | None
    svg: Path | None
    note: str = ""


def _truthy(v: Any) -> bool:
    return str(v).strip().lower() in ("true", "1", "1.0", "yes")


def errata_link(out_dir: Path) -> str:
    """Markdown link to the errata, relative to the report if the file is found."""
    root = Path(__file__).resolve().parents[1]
    for cand in (
        root / "docs" / "errata.md",
        root / "ERRATA.md",
        root.parent / "shared" / "paper" / "errata.md",
    ):
        if cand.exists():
            return f"[errata]({Path(os.path.relpath(cand, out_dir.resolve())).as_posix()})"
    return "the errata (`errata.md` next to the paper)"


# The verdicts of `quadlaw paper` (full) before the frozen rules of version 2 (main at d8e0b6a:
# the rules of version 1, the sensitivity table of the baseline only), ideal / rotors. Kept
# here as data for the closing note.
VERDICTS_BEFORE = {
    "C1": ("mixed", "mixed"),
    "C2": ("not supported", "not supported"),
    "C3": ("not supported", "not supported"),
    "C4": ("supported", "supported"),
    "C5": ("mixed", "mixed"),
    "C6": ("mixed", "mixed"),
    "C7": ("not supported", "not supported"),
    "R1": ("mixed", "not supported"),
    "E1": ("not scored", "not scored"),
    "E2": ("not supported", "not flown"),
    "C8": ("not scored", "not scored"),
}


# What changed between those verdicts and rules v2 for a claim whose nominal verdict moved (the
# data or the rule; the Monte Carlo rule of v3 is added by _change_reason where it applies).
CHANGES_SINCE_BEFORE = {
    "C1": "v2's one scale: fl-pd's 17 % larger RMSE is 'similar', not 'worse', and 'much better' overshoot and "
          "settling count as 'slightly better'",
    "C5": "v2 scores the paper's own backstepping (c = 1), not the generalised c = 3.5 law",
    "C7": "v2: the robust laws assume the Delta of the disturbance flown (g |dm| / m; the mean-wind drag plus 3 "
          "sigma), and an inertia-only mismatch case is added",
    "C8": "not scored before: v2 judges the region maps",
    "E1": "not scored before: v2 splits the eps claim and scores the ultimate bound",
    "E2": "the bounded feedforward (the FL laws' default since issue 21) removes the eps maps' divergences",
}


ROTOR_CHANGES = {"R1": "rotors: no ablation is flown on rotors, so 'not flown' (it was printed 'not supported')"}


def _change_reason(claim: str, before: tuple[str, str], nominal: str, now: tuple[str, str]) -> str:
    """Why a claim's verdicts (ideal, rotors) moved from ``before`` (d8e0b6a) to ``now``
    (``nominal``: the ideal verdict on the nominal vehicle)."""
    if now[0] == "not flown":
        return "not flown in this run"
    parts = []
    if nominal != before[0]:
        parts.append(CHANGES_SINCE_BEFORE.get(claim, "the data moved (same rule)"))
    if now[0] != nominal:
        parts.append(f"v{RULES_VERSION}'s Monte Carlo rule: the nominal verdict ({nominal}) is fragile under mass and "
                     "inertia errors of up to 10 %")
    if now[1] != before[1] and claim in ROTOR_CHANGES:
        parts.append(ROTOR_CHANGES[claim])
    return "; ".join(parts) or "unchanged"


def _sensitivity_section(sens: dict[str, dict[str, str]], ideal: Sequence[ClaimResult]) -> list[str]:
    cols = sensitivity_columns(sens)
    if not cols:
        return []
    rows = [
        {"claim": a.claim, "nominal verdict": a.nominal or a.verdict, **{c: sens.get(a.claim, {}).get(c, "") for c in cols},
         "flips if": a.flips_if}
        for a in ideal
    ]
    return [
        "### Sensitivity of every verdict (ideal actuators)",
        "",
        (
            f"The same rule (version {RULES_VERSION}) with one modelling choice changed. `mode ...`: every "
            "feedback-linearization law the claim reads flown with that attitude-derivative feedforward "
            "(`attitude_derivatives`; a law whose default that mode is keeps its headline rows; defaults: "
            + ", ".join(f"{c} `{D.default_mode(c)}`" for c in ("fl-pd", "fl-backstepping", "fl-smc", "fl-smc-eq"))
            + "). Baseline "
            "variants in place of `pid`: `pid-ff` (the earlier baseline: closed-loop derivative feedforward, no "
            "clamp, integrator only while |e| < 0.1 m, fl-pd's PD gains); `pid-ff-zero` (the same without the "
            "feedforward); `pid-noclamp` (pid without its 30 deg clamp); `pid-band` (integrating only while |e| < "
            "0.1 m); `pid-tilt` (the 30 deg clamp on the total tilt, the norm of the commanded roll and pitch, "
            "instead of on each angle, which lets a diagonal command tilt 41.4 deg). Literal laws: "
            "`fl-backstepping-c1` (the paper's own backstepping, c = 1) in place of the generalised one; "
            "`fl-smc-eq as fl-smc` (equivalent control) where C6 scores the printed law. An empty cell: not flown "
            "for that claim. *Flips if* lists every row that changes the verdict and the nearest change of each "
            "threshold that does (factors 0.9-1.1 first, then the rows, then factors 0.5-2)."
        ),
        "",
        markdown_table(rows),
        "",
    ]


def sensitivity_columns(sens: dict[str, dict[str, str]]) -> list[str]:
    """The sensitivity table's columns: modes first, then baseline variants, then literal laws."""
    cols = list(dict.fromkeys(k for row in sens.values() for k in row))
    return [c for c in cols if c.startswith("mode ")] + [c for c in cols if not c.startswith("mode ")]


def _linear_section(analyses) -> list[str]:
    if not analyses:
        return []
    rows = []
    for a in analyses:
        row: dict[str, Any] = {
            "controller": a.controller,
            "stable": "yes" if a.stable else "no",
            "slowest pole (rad/s)": f"{a.slowest_pole.real:.3g}{a.slowest_pole.imag:+.3g}j",
            "fastest pole (rad/s)": f"{min(p.real for p in a.poles):.4g}",
        }
        for m in a.loops:
            if m.loop == "tau_y":
                continue  # the same as tau_x on the symmetric preset
            row[f"{m.loop}: GM / PM (deg) / w_c (rad/s) / delay margin (ms)"] = (
                f"{_gm(m.gain_margin)} / {m.phase_margin:.3g} / {m.w_gain:.3g} / {1e3 * m.delay_margin:.3g}"
            )
        rows.append(row)
    return [
        "## Linear analysis at hover",
        "",
        (
            "`quadlaw.control.linear.hover_analysis` (python-control): the plant is `linearize_hover` (the paper's "
            "PID is designed on it), the controller linearised by central differences of its compiled output "
            "(derivative feedforward included; pid's integrals as states). Each loop is broken at a plant input "
            "(thrust T, torques tau_x, tau_z; tau_y equals tau_x) with the others closed. GM is the factor at the "
            "phase crossover python-control reports: below 1 the cascade is conditionally stable and goes unstable "
            "when that loop's gain drops to the fraction shown. Delay margin = PM / w_c. Ideal actuators, continuous "
            "time: the 20 ms motor lag of the rotor model and the 1 ms sampling eat into these delay margins."
        ),
        "",
        markdown_table(rows),
        "",
    ]


def _gm(v: float) -> str:
    return "inf" if not math.isfinite(v) else f"{v:.3g}"


def _ablation_section(table: pd.DataFrame) -> list[str]:
    t = table[(table["group"] == "ablation") & (table["actuators"] == "ideal")]
    if t.empty:
        return []
    rows = []
    for e in dict.fromkeys(t["experiment"]):
        row: dict[str, Any] = {"manoeuvre": str(t[t.experiment == e].iloc[0]["case"])}
        for c in ("fl-pd", *D.ABLATIONS):  # at the default derivative mode
            r = t[(t.experiment == e) & (t.controller == c)]
            if r.empty:
                continue
            r = r.iloc[0]
            row[f"{c} RMSE / RMS last 5 s (m) / peak thrust (N) / peak torque (N m)"] = (
                "diverged" if _truthy(r["diverged"]) else f"{_f(r['rmse']):.4g} / {_f(r['rms_last_5s']):.3g} / "
                f"{_f(r['peak_effort']):.3g} / {_f(r['peak_torque']):.3g}"
            )
        rows.append(row)
    return [
        "### Ablations of eq. (11) (Remark 1)",
        "",
        "fl-pd with one term of the torque map removed (`ablate=`), ideal actuators: whole-run RMSE (dominated by "
        "the start from rest) and the RMS error over the last 5 s (the tracking error once on the trajectory).",
        "",
        markdown_table(rows),
        "",
    ]


def _quick_section(quick: bool) -> list[str]:
    if not quick:
        return []
    return [
        "## What --quick cannot judge",
        "",
        (
            "Quick mode flies a subset at a smaller size; its verdicts below are not the paper's verdicts. "
            "Run `quadlaw paper` (full) to judge these:"
        ),
        "",
    ] + [f"- **{k}**: {v}" for k, v in D.QUICK_CANNOT_JUDGE.items()] + [""]


def _closing_section(ideal: Sequence[ClaimResult], rotors: Sequence[ClaimResult], quick: bool) -> list[str]:
    rows = [
        {
            "claim": a.claim,
            "before (ideal / rotors)": " / ".join(VERDICTS_BEFORE.get(a.claim, ("new", "new"))),
            "nominal vehicle now (ideal)": a.nominal or a.verdict,
            f"now, rules v{RULES_VERSION} (ideal / rotors)": f"{a.verdict} / {b.verdict}",
            "why": _change_reason(a.claim, VERDICTS_BEFORE.get(a.claim, ("new", "new")), a.nominal or a.verdict,
                                  (a.verdict, b.verdict)),
        }
        for a, b in zip(ideal, rotors)
    ]
    return [
        "## Closing note: verdicts before and after the frozen rules",
        "",
        (
            "Before: the full run on main at d8e0b6a (rules of version 1: C1 counted a 1 % larger RMSE as worse and "
            "'much better' as not 'slightly better', C5 scored the generalised backstepping, C7's robust laws "
            "assumed Delta = 1 under the mass error and left the mean-wind drag out, the eps claim was scored on "
            "the region only, the conclusion's region claim was not scored; d8e0b6a's REPORT.md is not in git, and "
            "these verdicts were read from a full run of that commit). Now: the rules above."
            + (" This is a quick run: compare with a full run." if quick else "")
        ),
        "",
        markdown_table(rows),
        "",
    ]


def _verdict_cell(v: str, bold: bool) -> str:
    """A verdict in bold (in REPORT.md), but never 'not flown': that is not a verdict."""
    return f"**{v}**" if bold and v in (SUPPORTED, MIXED, NOT_SUPPORTED) else v


def _mc_cell(a: ClaimResult) -> str:
    """The Monte Carlo reading beside a verdict, with the nominal verdict where the rule moved it."""
    if not a.monte_carlo:
        return "not flown" if a.verdict == "not flown" else "no row"
    if a.nominal and a.nominal != a.verdict:
        return f"{a.monte_carlo} (nominal vehicle: {a.nominal})"
    return a.monte_carlo


def claims_rows(ideal: Sequence[ClaimResult], rotors: Sequence[ClaimResult], bold: bool = False,
                sens: dict[str, dict[str, str]] | None = None) -> list[dict]:
    """The verdict table: one row per claim (REPORT.md and report.html), with the rule version,
    the sensitivity columns and the "flips if" line."""
    cols = sensitivity_columns(sens or {})
    return [
        {
            "claim": a.claim,
            "paper says": a.paper,
            "we measured (ideal actuators)": a.measured,
            "verdict (ideal, as in the paper)": _verdict_cell(a.verdict, bold),
            "Monte Carlo (mass, inertia +-10 %)": _mc_cell(a),
            "verdict (rotors)": b.verdict,
            "rules": f"v{a.rule_version}",
            **{c: (sens or {}).get(a.claim, {}).get(c, "") for c in cols},
            "flips if": a.flips_if,
        }
        for a, b in zip(ideal, rotors)
    ]


def _claims_section(
    ideal: Sequence[ClaimResult], rotors: Sequence[ClaimResult], sens: dict[str, dict[str, str]] | None = None
) -> list[str]:
    rows = claims_rows(ideal, rotors, bold=True, sens=sens)
    out = [
        "## Claims",
        "",
        (
            f"Verdicts are computed from `metrics.csv` by the rules of version {RULES_VERSION} "
            "(`experiments/rules.py`: every threshold, and one scale for every comparison: *much better* = ratio "
            "<= 0.5 or the other diverged, *slightly better* = below 0.99, *similar* = up to 1.25, *worse* beyond; a "
            "claimed degree holds when the grade is at least that good) and one pure function per claim in "
            "`experiments/claims.py`; nothing was tuned to make a claim hold. The primary verdict uses the paper's "
            "ideal actuators; the same rule on the rotor-actuator runs is shown beside it. *not flown* is not a "
            "verdict: nothing was flown for it. The mode and baseline columns are the sensitivity rows (below); "
            "*flips if* names what changes the verdict."
        ),
        "",
        markdown_table(rows),
    ]
    for a, b in zip(ideal, rotors):
        out += [f"### {a.claim}: {a.verdict}", ""]
        if a.nominal and a.nominal != a.verdict:
            out += [(f"*Nominal vehicle:* {a.nominal}; the Monte Carlo samples show it {a.monte_carlo}, so by the "
                     f"rules of version {a.rule_version} the verdict is {a.verdict} (Monte Carlo under the second "
                     "readings; the numbers, sensitivity and flips-if below are the nominal vehicle's)."), ""]
        out += [f"*Paper:* {a.paper}", "",
                f"*Rule (version {a.rule_version}):* {a.rule}", "", f"*Flips if:* {a.flips_if or 'n/a'}", ""]
        keys = list(dict.fromkeys(list(a.numbers) + list(b.numbers)))
        if keys:
            out.append(
                markdown_table(
                    [{"number": k, "ideal": a.numbers.get(k), "rotors": b.numbers.get(k)} for k in keys],
                    columns=["number", "ideal", "rotors"],
                )
            )
        row = (sens or {}).get(a.claim, {})
        if row:
            out += ["", "*Sensitivity:* " + "; ".join(f"`{k}` {v}" for k, v in row.items()), ""]
        if a.readings:
            out += ["Second readings:", ""] + [
                f"- {k}: ideal **{v}**; rotors {b.readings.get(k, 'n/a')}" for k, v in a.readings.items()
            ] + [""]
        notes = list(dict.fromkeys(list(a.notes) + [f"(rotors) {n}" for n in b.notes if n not in a.notes]))
        if notes:
            out += ["Why, from the data:", ""] + [f"- {n}" for n in notes] + [""]
    return out


def _figures_section(figs: Sequence[FigureOut], out_dir: Path) -> list[str]:
    out = [
        "## Figures",
        "",
        (
            "Drawn from the saved series in `data/` (`experiments.figures.figure_lines`). Reference dashed black; "
            "one colour per controller in every figure; left column ideal actuators (the paper's), right column "
            "the rotor model (allocation, rotor-speed saturation, 20 ms motor lag). Where a run diverged: a cross "
            "in its colour at its last logged point, a dotted stub at that value to the end of the run (the "
            "simulator stopped the vehicle there; the stub is not a measured error), and a legend inside the "
            "panel that says when (\"pid-ff diverged at t = 1.23 s\")."
        ),
        "",
    ]
    for f in figs:
        out.append(f"### {f.spec.title}")
        out.append("")
        if f.png is None:
            out += [f"*Not drawn: {f.note}*", ""]
            continue
        rel_png = f.png.relative_to(out_dir).as_posix()
        rel_svg = f.svg.relative_to(out_dir).as_posix()
        out += [f"![{f.spec.title}]({rel_png})", "", f"{f.spec.caption} ([SVG]({rel_svg}))", ""]
        if f.note:
            out += [f"*{f.note}*", ""]
    return out


def _sweep_section(table: pd.DataFrame, sweep: D.Sweep) -> list[str]:
    t = table[table["group"] == "sweep"]
    rows = []
    for act in D.ACTUATORS:
        ta = t[t["actuators"] == act]
        for c in sweep.controllers:
            if ta[ta.controller == c].empty:
                continue
            s_div, msg = first_divergence(ta, c)
            rows.append(
                {
                    "controller": c,
                    "actuators": act,
                    "largest survived (m)": largest_survived(ta, c),
                    "first divergence (m)": s_div,
                    "runs": int((ta.controller == c).sum()),
                    "peak thrust (N) / peak torque (N m), max over the survived steps": sweep_peaks(ta, c),
                    "why it failed": msg or "n/a",
                }
            )
    return [
        "## Step-size sweep (C3)",
        "",
        (
            f"Steps along x of {sweep.base:g} m x {sweep.ratio:g}^k up to {sweep.max_size:g} m, then "
            f"{sweep.bisect_rounds} round(s) of {sweep.bisect_points} evenly spaced sizes between the last survived "
            f"and the first failed size. Survive = not diverged and |error| < {sweep.tolerance * 100:g} cm at "
            f"{sweep.duration:g} s. Every point is a row of `metrics.csv` (group `sweep`). The sweep is a "
            "one-column step map of `quadlaw.studies.roc` (elevation 0, azimuth 0) refined by the same bisection as the "
            "maps below (`quadlaw.studies.roc.bisect_edges`, the first edge from the small end only): one implementation."
        ),
        "",
        markdown_table(rows),
        "",
    ]


def _health_section(table: pd.DataFrame) -> list[str]:
    t = table[table["group"] != "sweep"]
    div = t[t["diverged"].map(_truthy)]
    rows = [
        {
            "experiment": r.experiment,
            "controller": r.controller,
            "actuators": r.actuators,
            "message": r.message,
            "max commanded tilt (deg)": _f(r.max_tilt_cmd_deg),
            "peak torque (N m)": _f(r.peak_torque),
            "peak thrust (N)": _f(r.peak_effort),
        }
        for r in div.itertuples()
    ]
    out = [
        "## Divergences, limits and chattering",
        "",
        (
            f"{len(div)} of {len(t)} figure runs diverged (the simulator stops a vehicle that leaves the bounds "
            "and records why; tilt, torque and thrust are the maxima up to the divergence, the peaks read from "
            "the run's 10 ms log):"
        ),
        "",
        markdown_table(
            rows,
            columns=[
                "experiment",
                "controller",
                "actuators",
                "message",
                "max commanded tilt (deg)",
                "peak torque (N m)",
                "peak thrust (N)",
            ],
        ),
        "",
    ]
    lim = t[pd.to_numeric(t["time_limited"], errors="coerce") > 1.0]
    rows = [
        {
            "experiment": r.experiment,
            "controller": r.controller,
            "actuators": r.actuators,
            "time_limited (s)": float(r.time_limited),
            "time_saturated (s)": _f(r.time_saturated),
            "max tilt (deg)": _f(r.max_tilt_deg),
            "max commanded tilt (deg)": _f(r.max_tilt_cmd_deg),
            "peak thrust (N)": _f(r.peak_effort),
            "peak torque (N m)": _f(r.peak_torque),
        }
        for r in lim.itertuples()
    ]
    out += [
        (
            "Runs with an explicit acceleration limit (vertical floor, 45 deg tilt, thrust) active for more than "
            "1 s:"
        ),
        "",
        markdown_table(
            rows,
            columns=[
                "experiment",
                "controller",
                "actuators",
                "time_limited (s)",
                "time_saturated (s)",
                "max tilt (deg)",
                "max commanded tilt (deg)",
                "peak thrust (N)",
                "peak torque (N m)",
            ],
        ),
        "",
    ]
    num = t.assign(
        ch=pd.to_numeric(t["chattering"], errors="coerce"),
        pk=pd.to_numeric(t["peak_torque"], errors="coerce"),
        pt=pd.to_numeric(t["peak_effort"], errors="coerce"),
    )
    g = num.groupby(["controller", "actuators"], sort=False)
    rows = [
        {
            "controller": c,
            "actuators": a,
            "median chattering (N/s + N m/s)": v,
            "max chattering": g["ch"].max()[(c, a)],
            "max peak thrust (N)": g["pt"].max()[(c, a)],
            "max peak torque (N m)": g["pk"].max()[(c, a)],
        }
        for (c, a), v in g["ch"].median().items()
    ]
    out += [
        (
            "Chattering (total variation per second of the commanded wrench, T and torques summed) and peak "
            "commanded thrust and torque over the figure runs (a diverged run's peaks: from its 10 ms log up to "
            "the divergence):"
        ),
        "",
        markdown_table(rows),
        "",
    ]
    return out


def _f(v: Any) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


def _setup_section(out_dir: Path, controllers: Sequence[str], prepared, quick: bool) -> list[str]:
    p = quadlaw.preset(D.PRESET)
    lim = AccelerationLimits()
    vmin, _tilt, amax = lim.resolve(p)
    b = DivergenceBounds()
    vehicle = [
        {"quantity": "mass (kg)", "value": p.mass},
        {"quantity": "inertia diag (kg m^2)", "value": ", ".join(f"{v:g}" for v in p.J.diagonal())},
        {"quantity": "arm length (m)", "value": p.arm_length},
        {"quantity": "k_thrust (N/(rad/s)^2)", "value": p.k_thrust},
        {"quantity": "k_moment (N m/(rad/s)^2)", "value": p.k_moment},
        {"quantity": "frame", "value": p.frame},
        {"quantity": "rotor speed range (rad/s)", "value": f"{p.rotor_speed_min:g} .. {p.rotor_speed_max:g}"},
        {"quantity": "motor time constant (s, rotors only)", "value": p.motor_time_constant},
        {
            "quantity": "max thrust (N) / thrust-to-weight",
            "value": f"{p.max_thrust:.4g} / {p.thrust_to_weight:.3g}",
        },
        {"quantity": "linear drag (N s/m, acts only through the wind)", "value": str(p.drag)},
    ]
    gains: dict[str, dict[str, Any]] = {c: CONTROLLERS.create(c).gains_table(p) for c in controllers}
    keys = list(dict.fromkeys(k for g in gains.values() for k in g))
    gain_rows = [{"gain": k, **{c: gains[c].get(k) for c in controllers}} for k in keys]
    wind = [q for q in prepared if q.exp.assumed_delta == "3sigma" and not q.skipped]
    wind_m = [q for q in prepared if q.exp.assumed_delta == "3sigma+mean" and not q.skipped]
    if wind_m:
        wind_txt = (f"C7's wind case gives the robust laws Delta = {wind_m[0].delta:.4g} m/s^2, the mean wind's steady "
                    "drag plus 3 sigma of the turbulence drag (`DrydenWind.robust_delta(params, include_mean=True)`, "
                    "max over axes)")
    else:
        wind_txt = "The wind case did not run (see Figures)"
    if wind:
        wind_txt += (f"; a second reading leaves the mean drag out (3 sigma only, the library's default): Delta = "
                     f"{wind[0].delta:.4g} m/s^2")
    wind_txt += "."
    return [
        "## Setup",
        "",
        f"- Vehicle: preset `{D.PRESET}` (table below), hover start at rest on the reference, psi = 0.",
        (
            f"- RK4 with dt = {D.DT * 1e3:g} ms, controller sampled at {D.CONTROL_RATE:g} Hz (zero-order hold). "
            'Ideal actuators (the commanded wrench is applied, as in the paper) and, repeated, `actuators="rotors"`.'
        ),
        (
            f"- Explicit acceleration limits of every controller (library defaults, `AccelerationLimits`): "
            f"u_z >= {lim.vertical_min_g:g} g ({vmin:.3g} m/s^2), commanded tilt <= {lim.tilt_max_deg:g} deg, "
            f"|u + g e3| <= {lim.thrust_fraction:g} T_max / m = {amax:.4g} m/s^2."
        ),
        (
            f"- Divergence bounds: tilt {b.tilt_deg:g} deg, |cos phi| >= {b.cos_phi_min:g}, speed {b.speed:g} m/s, "
            f"distance {b.distance:g} m."
        ),
        (
            "- Metrics: see the docstring of `experiments/runner.py`. Error = |position - reference| (3-D), "
            "accumulated at every 1 kHz control sample; effort = commanded total thrust T (peak, RMS, N) with the "
            "torque norm in `peak_torque`/`rms_torque`; chattering = total variation per second of the commanded "
            "wrench; step metrics from the distance along the step direction; `n/a` where undefined "
            "(step metrics off steps, anything of a diverged run)."
        ),
        (
            "- **Fig. 7/8 interpretation (our assumption):** the caption's z'' += sin(x) vanishes at hover "
            "(x = 0), so x is made to move: the reference is a 2 m, 0.1 Hz sinusoid in x. z'' += sin(t) is shown as "
            "well, and a case where the assumed Delta (0.3) is below the true bound (1)."
        ),
        "- **Wind:** Dryden turbulence is Gaussian, hence unbounded, and the robust laws bound it by 3 sigma. "
        + wind_txt,
        "- **Mismatch:** the plant's mass and inertia are 1.3 x the preset, the controller believes the preset.",
        f"- The model and laws are the paper's with the corrections of the {errata_link(out_dir)} (E1-E13).",
        f"- Mode: {'quick (fewer controllers, shorter runs, coarser sweep)' if quick else 'full'}.",
        "",
        markdown_table(vehicle),
        "",
        "Gains per controller (`controller.gains_table(params)`):",
        "",
        markdown_table(gain_rows),
        "",
    ]


def paper_reference() -> str:
    """The paper's reference as far as its text gives one (REPORT.md, README.md and
    CITATION.cff say the same)."""
    return (f"The paper: *{D.PAPER_TITLE}*; keywords: {'; '.join(D.PAPER_KEYWORDS)}. Its text, as this "
            f"project holds it, names no {D.PAPER_NOT_IN_TEXT} and has no reference list (it cites author-year in "
            f"the text; the newest work it cites is {D.PAPER_NEWEST_CITATION}), so none is given here rather "
            "than guessed. To cite quadlaw: CITATION.cff.")


def build_report(
    out_dir: Path,
    table: pd.DataFrame,
    ideal: Sequence[ClaimResult],
    rotors: Sequence[ClaimResult],
    figures: Sequence[FigureOut],
    prepared,
    sweep: D.Sweep,
    quick: bool,
    elapsed: float,
    notes: Sequence[str] = (),
    sens: dict[str, dict[str, str]] | None = None,
    analyses=(),
    roc_lines: Sequence[str] = (),
) -> str:
    """The text of REPORT.md."""
    used = [c for c in D.ALL_CONTROLLERS if c in set(table["controller"])]
    lines = [
        "# Reproduction of the paper's simulation results",
        "",
        (
            "*Control System Analysis and Design of Quadcopter in the Presence of Unmodelled Dynamics and "
            "Disturbances*: figures 4-8, claims C1-C6, the abstract's and conclusion's claims (C7, C8), Remark 1 (R1) "
            "and the boundary layer's (E1, E2), regenerated from scratch by "
            f"`quadlaw_experiments.paper.run` ({'quick' if quick else 'full'} mode, {elapsed:.1f} s)."
        ),
        "",
        (
            "Files: `metrics.csv` (one row per experiment, controller and actuator model), `data/<experiment>/` "
            "(the saved series each figure is drawn from; `data/README.md` says which columns are stored every 10 ms "
            "and which every 100 ms), the figures as PNG and as gzipped SVG (`.svgz`)."
        ),
        "",
        paper_reference(),
        "",
    ]
    if notes:
        lines += ["**Notes:**", ""] + [f"- {n}" for n in notes] + [""]
    lines += _quick_section(quick)
    lines += _claims_section(ideal, rotors, sens)
    lines += _sensitivity_section(sens or {}, ideal)
    lines += _ablation_section(table)
    lines += _linear_section(analyses)
    lines += _figures_section(figures, out_dir)
    lines += _sweep_section(table, sweep)
    lines += list(roc_lines)
    lines += _health_section(table)
    lines += _setup_section(out_dir, used, prepared, quick)
    lines += _closing_section(ideal, rotors, quick)
    return "\n".join(lines).rstrip() + "\n"
