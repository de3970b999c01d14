"""The paper's claims C1-C6 as rules on the metrics table.

Each claim is one pure function ``claim_cN(table, actuators="ideal") -> ClaimResult`` of the
metrics table (a pandas DataFrame with the columns of ``metrics.csv``, ``n/a`` read as NaN).
It returns the verdict (``supported`` / ``mixed`` / ``not supported``), the numbers it used,
the rule in words (printed in the report) and notes that explain a failure where the table
can tell. The thresholds are stated here, once, and nothing is tuned to make a claim hold.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Any

import pandas as pd

from . import definitions as D

SUPPORTED, MIXED, NOT_SUPPORTED = "supported", "mixed", "not supported"
VERDICTS = (SUPPORTED, MIXED, NOT_SUPPORTED)

BETTER_TOL = 0.01  # "better" = smaller by more than 1 % (ties are not "better")
SLIGHTLY = 0.5  # "slightly better": FL's RMSE at least half of PID's (not more than 2x better)
MUCH = 0.5  # "much better": FL's RMSE at most half of PID's, or PID diverged
SIMILAR_HIGH = 1.25  # "similar": FL's RMSE at most 25 % above PID's
GROWTH_MAX = 1.1  # bounded error: max |e| over the last period <= 1.1 x the period before
FL, PID, BS, SMC = "fl-pd", "pid", "fl-backstepping", "fl-smc"


@dataclasses.dataclass(frozen=True)
class ClaimResult:
    """Outcome of one claim's rule."""

    claim: str  # "C1" ...
    paper: str  # what the paper says
    rule: str  # the rule in words
    verdict: str  # one of VERDICTS
    numbers: dict[str, Any]  # the numbers the rule used, by label
    measured: str  # one line: what we measured
    notes: tuple[str, ...] = ()  # why, where the data can tell
    readings: dict[str, str] = dataclasses.field(default_factory=dict)  # second readings: verdict + numbers


# ----------------------------------------------------------------------------- helpers
def _rows(
    table: pd.DataFrame, actuators: str, group: str | None = None, experiment: str | None = None
) -> pd.DataFrame:
    t = table[table["actuators"] == actuators]
    if group is not None:
        t = t[t["group"] == group]
    if experiment is not None:
        t = t[t["experiment"] == experiment]
    return t


def _get(t: pd.DataFrame, experiment: str, controller: str, column: str) -> float:
    r = t[(t["experiment"] == experiment) & (t["controller"] == controller)]
    if r.empty:
        return math.nan
    return _num(r.iloc[0][column])


def _num(v: Any) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


def _diverged(t: pd.DataFrame, experiment: str, controller: str) -> bool:
    r = t[(t["experiment"] == experiment) & (t["controller"] == controller)]
    if r.empty:
        return False
    v = r.iloc[0]["diverged"]
    return str(v).strip().lower() in ("true", "1", "yes", "1.0")


def _better(a: float, b: float) -> bool:
    """a is smaller than b by more than BETTER_TOL (relative); NaN is never better."""
    return math.isfinite(a) and math.isfinite(b) and a < b * (1.0 - BETTER_TOL)


def _short(e: str) -> str:
    """An experiment's name without its figure prefix, for one-line summaries."""
    head, _, rest = e.partition("_")
    return rest if head.startswith("fig") and rest else e


def _fmt(v: float, unit: str = "") -> str:
    if isinstance(v, bool):
        return "yes" if v else "no"
    if not isinstance(v, (int, float)) or not math.isfinite(v):
        return "n/a"
    return f"{v:.3g}{unit}"


def relabel(table: pd.DataFrame, label: str, as_: str) -> pd.DataFrame:
    """The table with ``label``'s rows standing in for ``as_``'s (whose own rows are dropped):
    a claim's rule, unchanged, judged against a variant (a baseline variant in place of pid, the
    paper's literal law in place of the generalised one)."""
    t = table[table["controller"] != as_].copy()
    t.loc[t["controller"] == label, "controller"] = as_
    return t


def _ratio_cases(
    t: pd.DataFrame, experiments: list[str], column: str = "rmse"
) -> tuple[dict[str, Any], list[tuple[str, float, bool, bool]]]:
    """Per experiment: (name, fl / pid of ``column``, pid diverged, fl diverged) and the numbers."""
    numbers: dict[str, Any] = {}
    cases = []
    label = {"rmse": "RMSE", "rms_last_5s": "RMS error over the last 5 s"}.get(column, column)
    for e in experiments:
        fl, pid = _get(t, e, FL, column), _get(t, e, PID, column)
        pdiv, fdiv = _diverged(t, e, PID), _diverged(t, e, FL)
        ratio = fl / pid if math.isfinite(fl) and math.isfinite(pid) and pid > 0 else math.nan
        numbers[f"{e}: {label} fl-pd / pid (m)"] = (
            f"{_fmt(fl)} / {_fmt(pid)}"
            + (" (pid diverged)" if pdiv else "")
            + (" (fl-pd diverged)" if fdiv else "")
        )
        numbers[f"{e}: ratio"] = ratio
        cases.append((e, ratio, pdiv, fdiv))
    return numbers, cases


def _same_feedforward_note(t: pd.DataFrame, cases) -> list[str]:
    close = [e for e, r, pdiv, fdiv in cases if math.isfinite(r) and abs(r - 1.0) <= 0.1]
    if not close:
        return []
    return [
        (
            f"In {len(close)} case(s) fl-pd and pid are within 10 % on RMSE ({', '.join(close)}): the PID baseline "
            "has fl-pd's hover poles and acceleration feedforward, and at small tilt the small-angle map "
            "(phi, theta = u/g, T = m(g + u_z), tau = J u_eta) differs from the exact one by O(tilt^2)."
        )
    ]


def _divergence_note(t: pd.DataFrame, e: str, controller: str) -> str:
    """The simulator's reason, plus the largest commanded tilt before it (if logged)."""
    r = t[(t["experiment"] == e) & (t["controller"] == controller)]
    msg = str(r.iloc[0]["message"]) if not r.empty else ""
    tc = _get(t, e, controller, "max_tilt_cmd_deg")
    extra = ""
    if math.isfinite(tc):
        extra = (
            f"; its commanded tilt reached {tc:.0f} deg before that (the acceleration limit is 45 deg of tilt, "
            "but the small-angle map theta_c = u_x / g rad turns it into up to a_z / g rad = 57 deg at a_z = g, "
            "and T = m (g + u_z) without 1/cos(tilt) lets the vehicle sink, which raises u_z and theta_c further)"
            if controller.startswith("pid")
            else f"; its commanded tilt reached {tc:.0f} deg before that"
        )
    return f"{controller} in {e}: {msg}{extra}."


def _step_metric_notes(t: pd.DataFrame, experiments: list[str]) -> list[str]:
    """Overshoot and settling time of fl-pd and pid (not used by the rules, shown beside them)."""
    out = []
    for e in experiments:
        vals = {c: (_get(t, e, c, "overshoot"), _get(t, e, c, "settling_time")) for c in (FL, PID)}
        if all(math.isfinite(v) for pair in vals.values() for v in pair):
            out.append(
                f"{e} (not part of the rule): overshoot fl-pd {vals[FL][0]:.2g} % vs pid {vals[PID][0]:.2g} %, "
                f"2 % settling time {vals[FL][1]:.3g} s vs {vals[PID][1]:.3g} s."
            )
    return out


def _limit_notes(t: pd.DataFrame, experiments: list[str], controller: str) -> list[str]:
    out = []
    for e in experiments:
        tl = _get(t, e, controller, "time_limited")
        if math.isfinite(tl) and tl > 0.5:
            out.append(
                f"{controller} in {e}: an explicit acceleration limit (tilt 45 deg / thrust) was active "
                f"for {tl:.2f} s, so its tracking is limited by the limits, not by the control law."
            )
    return out


# ----------------------------------------------------------------------------- claims
OVERSHOOT_TOL = 1.0  # percentage points: a smaller overshoot is "better" by more than this


def _c1_case(t: pd.DataFrame, e: str) -> tuple[int, int, float, str]:
    """(metrics fl-pd is better on, metrics it is worse on, RMSE ratio, one-line summary) of one
    step: overshoot (%, better by > OVERSHOOT_TOL points), 2 % settling time and RMSE (better by
    > BETTER_TOL). A settling time that is n/a (not settled) counts as infinitely long."""
    if _diverged(t, e, FL):
        return 0, 3, math.nan, f"{_short(e)}: fl-pd diverged"
    if _diverged(t, e, PID):
        return 3, 0, math.nan, f"{_short(e)}: pid diverged"

    def v(c, col):
        x = _get(t, e, c, col)
        return math.inf if col == "settling_time" and not math.isfinite(x) else x

    better = worse = 0
    os_f, os_p = v(FL, "overshoot"), v(PID, "overshoot")
    if math.isfinite(os_f) and math.isfinite(os_p):
        better += os_f < os_p - OVERSHOOT_TOL
        worse += os_p < os_f - OVERSHOOT_TOL
    for col in ("settling_time", "rmse"):
        a, b = v(FL, col), v(PID, col)
        better += (a < b * (1 - BETTER_TOL)) if math.isfinite(a) else False
        worse += (b < a * (1 - BETTER_TOL)) if math.isfinite(b) else False
    rf, rp = _get(t, e, FL, "rmse"), _get(t, e, PID, "rmse")
    ratio = rf / rp if math.isfinite(rf) and math.isfinite(rp) and rp > 0 else math.nan
    summary = (
        f"{_short(e)}: overshoot {_fmt(os_f)} vs {_fmt(os_p)} %, settling {_fmt(v(FL, 'settling_time'))} vs "
        f"{_fmt(v(PID, 'settling_time'))} s, RMSE ratio {_fmt(ratio)}"
    )
    return better, worse, ratio, summary


def claim_c1(table: pd.DataFrame, actuators: str = "ideal") -> ClaimResult:
    """C1: on a small step FL+PD is slightly better than PID (overshoot, settling and RMSE)."""
    t = _rows(table, actuators, group="fig4")
    exps = list(dict.fromkeys(t["experiment"]))
    cases = [(e, *_c1_case(t, e)) for e in exps]
    numbers: dict[str, Any] = {}
    for e, b, w, r, summary in cases:
        for c in (FL, PID):
            numbers[f"{e}: {c} overshoot % / settling 2 % s / RMSE m"] = (
                "diverged" if _diverged(t, e, c) else
                f"{_fmt(_get(t, e, c, 'overshoot'))} / {_fmt(_get(t, e, c, 'settling_time'))} / {_fmt(_get(t, e, c, 'rmse'))}"
            )
        numbers[f"{e}: metrics fl-pd better / worse on"] = f"{b} / {w}"
    slight = [e for e, b, w, r, _ in cases if b >= 2 and w == 0 and (not math.isfinite(r) or r >= SLIGHTLY)]
    better = [e for e, b, w, *_ in cases if b > w]
    if cases and len(slight) == len(cases):
        verdict = SUPPORTED
    elif better:
        verdict = MIXED
    else:
        verdict = NOT_SUPPORTED
    rmse_cases = [(e, r, _diverged(t, e, PID), _diverged(t, e, FL)) for e, b, w, r, _ in cases]
    notes = [] if verdict == SUPPORTED else _same_feedforward_note(t, rmse_cases)
    return ClaimResult(
        "C1",
        "Small step: feedback linearization slightly better than PID (fig. 4).",
        f"On every 0.5 m step (x, y, diagonal), three measures: overshoot (better = smaller by more than "
        f"{OVERSHOOT_TOL:g} percentage point), 2 % settling time and RMSE (better = smaller by more than "
        f"{BETTER_TOL:.0%}; not settled = infinitely long). A step supports 'slightly better' if fl-pd is better on "
        f"at least two measures, worse on none, and its RMSE is at least {SLIGHTLY:g} x pid's (not much better). "
        "Supported if every step does; mixed if fl-pd is better on more measures than it is worse on in some step; "
        "not supported otherwise.",
        verdict,
        numbers,
        "; ".join(summary for *_, summary in cases),
        tuple(notes),
    )


def claim_c2(table: pd.DataFrame, actuators: str = "ideal") -> ClaimResult:
    """C2: on a large step FL+PD is much better than PID."""
    t = _rows(table, actuators, group="fig5")
    exps = list(dict.fromkeys(t["experiment"]))
    numbers, cases = _ratio_cases(t, exps)
    much = [e for e, r, pdiv, fdiv in cases if not fdiv and (pdiv or (math.isfinite(r) and r <= MUCH))]
    if cases and len(much) == len(cases):
        verdict = SUPPORTED
    elif much:
        verdict = MIXED
    else:
        verdict = NOT_SUPPORTED
    notes = []
    if verdict != SUPPORTED:
        notes += _limit_notes(t, exps, FL)
    for e, r, pdiv, fdiv in cases:
        if pdiv:
            notes.append(_divergence_note(t, e, PID))
    return ClaimResult(
        "C2",
        "Large step: feedback linearization much better than PID (fig. 5).",
        f"On every 5 m step (x, y, diagonal): fl-pd does not diverge and either pid diverges or RMSE fl-pd / pid "
        f"<= {MUCH:g}. Supported if this holds in all cases, mixed in some, not supported in none.",
        verdict,
        numbers,
        "; ".join(
            f"{_short(e)}: "
            + ("pid diverged" if pdiv else f"ratio {_fmt(r)}")
            + (", fl-pd diverged" if fdiv else "")
            for e, r, pdiv, fdiv in cases
        ),
        tuple(notes),
    )


def largest_survived(t: pd.DataFrame, controller: str) -> float:
    d = t[
        (t["controller"] == controller)
        & (t["survived"].astype(str).str.lower().isin(["true", "1", "1.0", "yes"]))
    ]
    return float(d["step_size"].astype(float).max()) if not d.empty else math.nan


def first_divergence(t: pd.DataFrame, controller: str) -> tuple[float, str]:
    d = t[
        (t["controller"] == controller)
        & (t["diverged"].astype(str).str.lower().isin(["true", "1", "1.0", "yes"]))
    ]
    if d.empty:
        return math.nan, ""
    d = d.sort_values("step_size")
    return float(d.iloc[0]["step_size"]), str(d.iloc[0]["message"])


def claim_c3(table: pd.DataFrame, actuators: str = "ideal") -> ClaimResult:
    """C3: larger steps drive PID unstable while FL stays fine (step-size sweep)."""
    t = _rows(table, actuators, group="sweep")
    sizes = t["step_size"].astype(float)
    s_max = float(sizes.max()) if len(sizes) else math.nan
    pid_best, fl_best = largest_survived(t, PID), largest_survived(t, FL)
    pid_div, pid_msg = first_divergence(t, PID)
    fl_div, _ = first_divergence(t, FL)
    fl_all = math.isfinite(fl_best) and fl_best >= s_max and not math.isfinite(fl_div)
    pid_unstable = math.isfinite(pid_div)
    if pid_unstable and fl_all:
        verdict = SUPPORTED
    elif pid_unstable and (not math.isfinite(pid_best) or (math.isfinite(fl_best) and fl_best > pid_best)):
        verdict = MIXED
    else:
        verdict = NOT_SUPPORTED
    numbers = {
        "largest step tried (m)": s_max,
        "pid largest survived (m)": pid_best,
        "pid first divergence (m)": pid_div,
        "fl-pd largest survived (m)": fl_best,
        "fl-pd first divergence (m)": fl_div,
    }
    notes = []
    if pid_msg:
        notes.append(f"pid at {pid_div:.4g} m: {pid_msg}")
    if not pid_unstable:
        notes.append(
            "pid never diverged in the sweep; a failure to survive (if any) was a residual error, "
            "not instability."
        )
    return ClaimResult(
        "C3",
        "Increasing the step drives PID unstable while feedback linearization stays excellent.",
        "Step sizes 0.25 m x 2^k up to 64 m along x, then bisection; survive = not diverged and |e| < 5 cm at "
        "the end. Supported if pid diverges at some size and fl-pd survives every size; mixed if pid diverges "
        "and fl-pd survives a larger step than pid but not all; otherwise not supported.",
        verdict,
        numbers,
        f"pid survives up to {_fmt(pid_best, ' m')} (diverges from {_fmt(pid_div, ' m')}); "
        f"fl-pd survives up to {_fmt(fl_best, ' m')} of {_fmt(s_max, ' m')}",
        tuple(notes),
    )


def _c4_judge(cs, cl) -> str:
    small_ok = [e for e, r, pdiv, fdiv in cs if not fdiv and (pdiv or (math.isfinite(r) and r <= SIMILAR_HIGH))]
    large_ok = [e for e, r, pdiv, fdiv in cl if not fdiv and (pdiv or (math.isfinite(r) and r <= MUCH))]
    if cs and cl and len(small_ok) == len(cs) and len(large_ok) == len(cl):
        return SUPPORTED
    return MIXED if small_ok or large_ok else NOT_SUPPORTED


def _c4_line(cs, cl) -> str:
    return (
        "small: " + ", ".join(f"{_short(e)} {_fmt(r)}" for e, r, *_ in cs)
        + "; large: "
        + ", ".join(f"{_short(e)} " + ("pid diverged" if pdiv else _fmt(r)) + (" (fl-pd diverged)" if fdiv else "")
                    for e, r, pdiv, fdiv in cl)
    )


def claim_c4(table: pd.DataFrame, actuators: str = "ideal") -> ClaimResult:
    """C4: sinusoid/circle similar (or slightly better) when small, much better with FL when large."""
    t = _rows(table, actuators, group="fig6")
    small = list(dict.fromkeys(t[t["scale"] == "small"]["experiment"]))
    large = list(dict.fromkeys(t[t["scale"] == "large"]["experiment"]))
    limit = list(dict.fromkeys(t[t["scale"] == "limit"]["experiment"]))
    n_s, cs = _ratio_cases(t, small, "rms_last_5s")
    n_l, cl = _ratio_cases(t, large, "rms_last_5s")
    verdict = _c4_judge(cs, cl)
    _, cs_w = _ratio_cases(t, small)
    _, cl_w = _ratio_cases(t, large)
    whole = _c4_judge(cs_w, cl_w)
    notes = []
    for e, r, pdiv, fdiv in cl:
        if not pdiv and not (math.isfinite(r) and r <= MUCH):
            notes += _limit_notes(t, [e], FL)
        if pdiv:
            notes.append(_divergence_note(t, e, PID))
    for e in limit:
        fl_last, pid_last = _get(t, e, FL, "rms_last_5s"), _get(t, e, PID, "rms_last_5s")
        notes.append(
            f"Limit case {e} (not scored: the 1 g circle needs exactly the 45 deg tilt limit, no margin): "
            f"fl-pd {'diverged' if _diverged(t, e, FL) else f'RMS last 5 s {_fmt(fl_last)} m'}, "
            f"pid {'diverged' if _diverged(t, e, PID) else f'RMS last 5 s {_fmt(pid_last)} m'}."
        )
    return ClaimResult(
        "C4",
        "Sinusoid/circle: similar or slightly better when small, much better with FL when large (fig. 6).",
        f"Steady state: RMS error over the last {D.STEADY_WINDOW:g} s. Small cases (0.02 g): fl-pd / pid <= "
        f"{SIMILAR_HIGH:g} (similar or better). Large cases (0.2 g, 1 g sinusoid, 0.9 g circle): pid diverges or "
        f"the ratio <= {MUCH:g}; fl-pd must not diverge. Supported if every case holds, mixed if some do, not "
        "supported if none. Second reading: the same rule on the whole-run RMSE, start from rest included. The "
        "1 g circle is a stated limit case, reported and not scored.",
        verdict,
        {**n_s, **n_l, **_ratio_cases(t, small + large)[0]},
        _c4_line(cs, cl),
        tuple(notes),
        {"whole-run RMSE (start from rest included)": f"{whole}: {_c4_line(cs_w, cl_w)}",
         **_c4_on_reference(_rows(table, actuators, group="fig6-onref"))},
    )


def _c4_on_reference(t: pd.DataFrame) -> dict[str, str]:
    """C4's rule on the flights started on the reference: last 5 s, and the whole run."""
    if t.empty:
        return {}
    small = list(dict.fromkeys(t[t["scale"] == "small"]["experiment"]))
    large = list(dict.fromkeys(t[t["scale"] == "large"]["experiment"]))
    out = {}
    for label, column in (("last 5 s", "rms_last_5s"), ("whole run", "rmse")):
        _, cs = _ratio_cases(t, small, column)
        _, cl = _ratio_cases(t, large, column)
        out[f"start on the reference, {label}"] = f"{_c4_judge(cs, cl)}: {_c4_line(cs, cl)}"
    return out


def _bounded(t: pd.DataFrame, e: str, c: str) -> bool:
    g = _get(t, e, c, "growth")
    return not _diverged(t, e, c) and math.isfinite(g) and g <= GROWTH_MAX


def claim_c5(table: pd.DataFrame, actuators: str = "ideal") -> ClaimResult:
    """C5 (fig. 7): under z'' += sin(x) backstepping converges where PID diverges."""
    t = _rows(table, actuators)
    e = D.FIG7_MAIN
    bs_ok, pid_ok = _bounded(t, e, BS), _bounded(t, e, PID)
    pid_div = _diverged(t, e, PID) or (not pid_ok and math.isfinite(_get(t, e, PID, "growth")))
    bs_ss, pid_ss = _get(t, e, BS, "rms_last_5s"), _get(t, e, PID, "rms_last_5s")
    if bs_ok and pid_div:
        verdict = SUPPORTED
    elif bs_ok and _better(bs_ss, pid_ss):
        verdict = MIXED
    else:
        verdict = NOT_SUPPORTED
    numbers: dict[str, Any] = {}
    present = set(t["experiment"])
    for ex in (x for x in (D.FIG7_MAIN, D.FIG7_LOW_DELTA, D.FIG7_SIN_T) if x in present):
        for c in (PID, BS):
            numbers[f"{ex}: {c} diverged / growth / RMS last 5 s (m)"] = (
                f"{_fmt(_diverged(t, ex, c))} / {_fmt(_get(t, ex, c, 'growth'))} / {_fmt(_get(t, ex, c, 'rms_last_5s'))}"
            )
    notes = []
    if not pid_div:
        notes.append(
            f"pid does not diverge: its error stays bounded (growth {_fmt(_get(t, e, PID, 'growth'))}, "
            f"RMS over the last 5 s {_fmt(pid_ss, ' m')}). The disturbance is bounded (|sin x| <= 1 m/s^2) "
            "and enters a loop that is exponentially stable (same PD poles as fl-pd), so a bounded error "
            "is what linear theory predicts; backstepping only makes it smaller."
        )
    lo = _get(t, D.FIG7_LOW_DELTA, BS, "rms_last_5s")
    if math.isfinite(lo) and math.isfinite(bs_ss):
        notes.append(
            f"With the assumed Delta = {D.LOW_DELTA:g} < 1, backstepping's RMS over the last 5 s is "
            f"{lo:.4g} m vs {bs_ss:.4g} m with Delta = 1: the boundary layer eps is fixed by the default "
            "bound, so inside it the robust term is a linear gain (Delta + eta_o)^2 / eps on zeta, which "
            "shrinks with the assumed Delta (and outside it the term no longer dominates the disturbance)."
        )
    return ClaimResult(
        "C5",
        "Fig. 7: with z'' += sin(x) the error converges for backstepping and diverges for PID.",
        f"Case {e} (x follows a 2 m, 0.1 Hz sinusoid). Bounded = not diverged and max |e| over the last reference "
        f"period <= {GROWTH_MAX:g} x the period before; diverging = diverged or that growth > {GROWTH_MAX:g}. "
        "Supported if fl-backstepping is bounded and pid diverges; mixed if both are bounded but backstepping's "
        "RMS error over the last 5 s is smaller; otherwise not supported.",
        verdict,
        numbers,
        f"fl-backstepping growth {_fmt(_get(t, e, BS, 'growth'))}, RMS last 5 s {_fmt(bs_ss, ' m')}; pid "
        + (
            "diverged"
            if _diverged(t, e, PID)
            else f"growth {_fmt(_get(t, e, PID, 'growth'))}, RMS last 5 s {_fmt(pid_ss, ' m')}"
        ),
        tuple(notes),
        _c5_on_reference(_rows(table, actuators, experiment=e + D.ON_REFERENCE_SUFFIX), e + D.ON_REFERENCE_SUFFIX),
    )


def _c5_on_reference(t: pd.DataFrame, e: str) -> dict[str, str]:
    """C5's rule on the flight started on the reference (growth and RMS over the last 5 s), and
    the whole-run RMSE of both laws beside it."""
    if t.empty:
        return {}
    bs_ok, pid_ok = _bounded(t, e, BS), _bounded(t, e, PID)
    pid_div = _diverged(t, e, PID) or (not pid_ok and math.isfinite(_get(t, e, PID, "growth")))
    bs_ss, pid_ss = _get(t, e, BS, "rms_last_5s"), _get(t, e, PID, "rms_last_5s")
    verdict = SUPPORTED if bs_ok and pid_div else MIXED if bs_ok and _better(bs_ss, pid_ss) else NOT_SUPPORTED

    def one(c: str, col: str) -> str:
        return "diverged" if _diverged(t, e, c) else _fmt(_get(t, e, c, col), " m")

    bs_w, pid_w = _get(t, e, BS, "rmse"), _get(t, e, PID, "rmse")
    whole = SUPPORTED if bs_ok and pid_div else MIXED if bs_ok and _better(bs_w, pid_w) else NOT_SUPPORTED
    return {
        "start on the reference, last 5 s": (
            f"{verdict}: fl-backstepping growth {_fmt(_get(t, e, BS, 'growth'))}, RMS last 5 s {one(BS, 'rms_last_5s')}; "
            f"pid growth {_fmt(_get(t, e, PID, 'growth'))}, RMS last 5 s {one(PID, 'rms_last_5s')}"
        ),
        "start on the reference, whole run": (
            f"{whole}: RMSE fl-backstepping {one(BS, 'rmse')} vs pid {one(PID, 'rmse')} (bounded as above)"
        ),
    }


def _c6_judge(t: pd.DataFrame, e: str, suffix: str) -> tuple[str, str, dict[str, Any]]:
    def val(c: str, col: str) -> float:
        return math.inf if _diverged(t, e, c) else _get(t, e, c, col + suffix)

    bs_tr, smc_tr = val(BS, "iae_first_3s"), val(SMC, "iae_first_3s")
    bs_ss, smc_ss = val(BS, "rms_last_5s"), val(SMC, "rms_last_5s")
    transient = (bs_tr < smc_tr * (1 - BETTER_TOL)) if math.isfinite(bs_tr) else False
    steady = (smc_ss < bs_ss * (1 - BETTER_TOL)) if math.isfinite(smc_ss) else False
    verdict = SUPPORTED if transient and steady else MIXED if transient or steady else NOT_SUPPORTED
    what = "z" if suffix else "3-D"
    numbers = {
        f"{what}: IAE over [0, 3] s, fl-backstepping / fl-smc (m s)": f"{_fmt(bs_tr)} / {_fmt(smc_tr)}",
        f"{what}: RMS error over the last 5 s, fl-backstepping / fl-smc (m)": f"{_fmt(bs_ss)} / {_fmt(smc_ss)}",
        f"{what}: fl-smc-eq IAE [0, 3] s / RMS last 5 s": f"{_fmt(val('fl-smc-eq', 'iae_first_3s'))} / {_fmt(val('fl-smc-eq', 'rms_last_5s'))}",
    }
    line = (
        f"{what}: IAE 0-3 s backstepping {_fmt(bs_tr)} vs smc {_fmt(smc_tr)} m s; RMS last 5 s backstepping "
        f"{_fmt(bs_ss)} vs smc {_fmt(smc_ss)} m"
    )
    return verdict, line, numbers


def claim_c6(table: pd.DataFrame, actuators: str = "ideal") -> ClaimResult:
    """C6 (fig. 8): backstepping has the better transient, sliding mode the better steady state."""
    t = _rows(table, actuators)
    e = D.FIG8_MAIN
    verdict, line, numbers = _c6_judge(t, e, "_z")
    v3, line3, n3 = _c6_judge(t, e, "")
    numbers.update(n3)

    def val(c: str, col: str) -> float:
        return math.inf if _diverged(t, e, c) else _get(t, e, c, col)

    numbers["chattering fl-backstepping / fl-smc / fl-smc-eq (N/s + N m/s)"] = (
        f"{_fmt(val(BS, 'chattering'))} / {_fmt(val(SMC, 'chattering'))} / {_fmt(val('fl-smc-eq', 'chattering'))}"
    )
    notes = []
    if verdict != v3:
        notes.append(
            f"On the 3-D error the verdict is {v3}: it adds the x channel, where the paper's sliding mode (no "
            "feedforward of the reference acceleration) catches up with the moving x reference; the disturbance "
            "enters z only, and z is what fig. 8 plots."
        )
    return ClaimResult(
        "C6",
        "Fig. 8: backstepping has the better transient, sliding mode the better steady state.",
        f"Case {e}, scored on z, the channel the disturbance enters (and, as a second reading, on the 3-D "
        f"error): transient = IAE of |e| over the first {D.TRANSIENT_WINDOW:g} s, steady state = RMS |e| over the "
        f"last {D.STEADY_WINDOW:g} s (a diverged run counts as infinitely bad). 'Better' = smaller by more than "
        f"{BETTER_TOL:.0%}. Supported if both hold, mixed if one does, not supported if neither.",
        verdict,
        numbers,
        line,
        tuple(notes),
        {"3-D error": f"{v3}: {line3}"},
    )


FL_LAWS = ("fl-pd", "fl-backstepping", "fl-smc", "fl-smc-eq")
FAIL_RATIO = 2.0  # "fails": diverges, or a steady error more than 2x the best FL law's ...
FAIL_FLOOR = 0.05  # m ... and above 5 cm


def claim_c7(table: pd.DataFrame, actuators: str = "ideal") -> ClaimResult:
    """C7 (abstract, conclusion): the linearised-model PID fails even for small disturbances and
    parametric variations."""
    t = _rows(table, actuators)
    cases = [e for e in ("wind_dryden_hover", "mismatch_step") if e in set(t["experiment"])]
    numbers: dict[str, Any] = {}
    fails, worse, parts = [], [], []
    for e in cases:
        col = "rms_last_5s" if math.isfinite(_get(t, e, FL, "rms_last_5s")) else "rmse"
        best_c, best = min(
            ((c, _get(t, e, c, col)) for c in FL_LAWS if math.isfinite(_get(t, e, c, col))),
            key=lambda kv: kv[1], default=("", math.nan),
        )
        pid = _get(t, e, PID, col)
        pdiv = _diverged(t, e, PID)
        numbers[f"{e}: {col} pid / fl-pd / best FL law (m)"] = (
            f"{'diverged' if pdiv else _fmt(pid)} / {_fmt(_get(t, e, FL, col))} / {_fmt(best)} ({best_c})"
        )
        if pdiv or (math.isfinite(pid) and math.isfinite(best) and pid > FAIL_RATIO * best and pid > FAIL_FLOOR):
            fails.append(e)
        if pdiv or _better(best, pid):
            worse.append(e)
        parts.append(f"{e}: pid " + ("diverged" if pdiv else f"{_fmt(pid)} m") + f" vs best FL {_fmt(best)} m ({best_c}, {col})")
    if cases and len(fails) == len(cases):
        verdict = SUPPORTED
    elif fails or (cases and len(worse) == len(cases)):
        verdict = MIXED
    else:
        verdict = NOT_SUPPORTED
    return ClaimResult(
        "C7",
        "Abstract and conclusion: a linearised-model controller fails even for small disturbances and "
        "parametric variations.",
        f"Cases: hover in Dryden wind (5 m/s mean) and a step to (2, 0, 1) m with 30 % mass and inertia mismatch. "
        f"Error: RMS over the last {D.STEADY_WINDOW:g} s (whole-run RMSE if the run is shorter). pid 'fails' if it "
        f"diverges or its error is more than {FAIL_RATIO:g} x the best feedback-linearization law's and above "
        f"{FAIL_FLOOR * 100:g} cm. Supported if it fails in both; mixed if it fails in one or is worse (by > 1 %) in "
        "both; not supported otherwise.",
        verdict,
        numbers,
        "; ".join(parts),
    )


ABLATION_FLOOR = 0.01  # m: a steady error below 1 cm is not a "severe" limit, however many times larger


def claim_r1(table: pd.DataFrame, actuators: str = "ideal") -> ClaimResult:
    """Remark 1: ignoring A, taking R_w = I or dropping the Coriolis term severely limits performance."""
    t = _rows(table, actuators, group="ablation")
    exps = list(dict.fromkeys(t["experiment"]))
    numbers: dict[str, Any] = {}
    severe: dict[str, list[str]] = {a: [] for a in D.ABLATIONS}
    changed: dict[str, list[str]] = {a: [] for a in D.ABLATIONS}
    def ratio(e: str, a: str, col: str) -> float:
        r, full = _get(t, e, a, col), _get(t, e, FL, col)
        return r / full if math.isfinite(r) and math.isfinite(full) and full > 0 else math.nan

    for e in exps:
        for a in D.ABLATIONS:
            div = _diverged(t, e, a)
            r_all, r_ss = ratio(e, a, "rmse"), ratio(e, a, "rms_last_5s")
            ss = _get(t, e, a, "rms_last_5s")
            numbers[f"{e}: {a} / fl-pd, RMSE ; RMS last 5 s ({a}'s, m)"] = (
                "diverged" if div else f"{_fmt(r_all)} ; {_fmt(r_ss)} ({_fmt(ss)})"
            )
            if div or (math.isfinite(r_all) and r_all >= 2.0) or (
                math.isfinite(r_ss) and r_ss >= 2.0 and ss >= ABLATION_FLOOR
            ):
                severe[a].append(e)
            if div or any(math.isfinite(r) and abs(r - 1.0) > 0.1 for r in (r_all, r_ss)):
                changed[a].append(e)
    present = [a for a in D.ABLATIONS if not t[t["controller"] == a].empty]
    if present and all(severe[a] for a in present):
        verdict = SUPPORTED
    elif any(severe[a] or changed[a] for a in present):
        verdict = MIXED
    else:
        verdict = NOT_SUPPORTED
    return ClaimResult(
        "R1",
        "Remark 1: ignoring A, taking R_w = I or ignoring the Coriolis term severely limits performance.",
        "fl-pd against fl-pd with one term of eq. (11) removed, on a 5 m diagonal step, the same step with a 90 deg "
        "yaw turn, a yawed 0.72 g circle and a 0.64 g figure-eight (not the x-step, where the terms vanish). "
        "'Severe' = the ablated law diverges, or its whole-run RMSE is >= 2x the full law's, or its RMS error over "
        f"the last {D.STEADY_WINDOW:g} s is >= 2x the full law's and at least {ABLATION_FLOOR * 100:g} cm. Supported if "
        "every ablation is severe on some manoeuvre; mixed if some ablation changes either error by more than 10 %; "
        "not supported otherwise.",
        verdict,
        numbers,
        "; ".join(f"{a}: severe on {len(severe[a])}, changed > 10 % on {len(changed[a])} of {len(exps)}" for a in present)
        or "not flown",
    )


CLAIMS: tuple[Callable[..., ClaimResult], ...] = (
    claim_c1, claim_c2, claim_c3, claim_c4, claim_c5, claim_c6, claim_c7, claim_r1,
)


def evaluate_all(table: pd.DataFrame, actuators: str = "ideal") -> list[ClaimResult]:
    """Every claim's result for one actuator model."""
    return [c(table, actuators) for c in CLAIMS]


def sensitivity(table: pd.DataFrame, actuators: str = "ideal") -> dict[str, dict[str, str]]:
    """Per claim, its verdict with each baseline variant in place of pid (where it was flown),
    and with the paper's literal laws in place of the generalised ones (C5, C6)."""
    out: dict[str, dict[str, str]] = {}
    flown = set(table[table["actuators"] == actuators]["controller"])
    for fn in CLAIMS:
        res = fn(table, actuators)
        row: dict[str, str] = {}
        if res.claim != "R1":
            for v in D.BASELINE_VARIANTS:
                if v in flown:
                    row[v] = fn(relabel(table, v, PID), actuators).verdict
        for lit, gen in D.LITERAL_SWAPS.get(res.claim, ()):
            if lit in flown and gen in flown:
                row[f"{lit} as {gen}"] = fn(relabel(table, lit, gen), actuators).verdict
        out[res.claim] = row
    return out
