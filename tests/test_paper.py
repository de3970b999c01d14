"""Tests of the paper-reproduction layer (``experiments/`` = ``quadlaw_experiments``).

One quick run of the whole pipeline (module fixture), then: every file exists, the report
lists C1-C6 with verdicts, figure lines equal the saved series, and each claim's verdict
flips when the number its rule reads does.
"""

from __future__ import annotations

import dataclasses
import importlib
import importlib.util
import io
import math
import re
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest


def _import_experiments():
    """``quadlaw_experiments`` as installed (pip install -e .), else straight from experiments/."""
    try:
        return importlib.import_module("quadlaw_experiments")
    except ImportError:
        root = Path(__file__).resolve().parents[1] / "experiments"
        spec = importlib.util.spec_from_file_location(
            "quadlaw_experiments", root / "__init__.py", submodule_search_locations=[str(root)]
        )
        module = importlib.util.module_from_spec(spec)
        sys.modules["quadlaw_experiments"] = module
        spec.loader.exec_module(module)
        return module


_import_experiments()
from quadlaw_experiments import claims as C
from quadlaw_experiments import definitions as D
from quadlaw_experiments import figures as F
from quadlaw_experiments import paper, runner
from rich.console import Console

import quadlaw
from quadlaw.progress import Display
from quadlaw.registry import CONTROLLERS
from quadlaw.sim import SimResult


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    report = paper.run(out, quick=True, console=Console(file=SHOWN["stdout"], width=80),
                       progress=Display(stream=SHOWN["stderr"]))  # as in a CI log: not a terminal
    return out, report


SHOWN = {"stdout": io.StringIO(), "stderr": io.StringIO()}


def test_run_shows_its_phases_in_plain_lines_of_at_most_80_columns(quick_run):
    err, out = SHOWN["stderr"].getvalue(), SHOWN["stdout"].getvalue()
    for line in (err + out).splitlines():
        assert len(line) <= 80 and not re.search(r"\w+\.py:\d+", line), line  # no source tags
    done = [line.split(":")[0] for line in err.splitlines() if line.endswith(" s, done")]
    assert done == ["experiments", "step-size sweep", "convergence regions", "control rate and noise", "Monte Carlo",
                    "figures", "reports"], err
    assert "--quick cannot judge" in out and out.rstrip().splitlines()[-1].startswith("wrote ")
    # the count it prints is the figures it wrote
    said = int(re.search(r"wrote metrics.csv \(\d+ rows\), (\d+) figures", " ".join(out.split())).group(1))
    assert said == len(list(quick_run[0].glob("*.png")))


# ----------------------------------------------------------------------------- the run
def test_run_writes_every_file(quick_run):
    out, report = quick_run
    assert report == out / "REPORT.md" and report.exists()
    text = report.read_text()
    table = paper.read_metrics(out / "metrics.csv")
    assert list(table.columns[: len(runner.REQUIRED_COLUMNS)]) == list(runner.REQUIRED_COLUMNS)
    assert set(table["controller"]) <= set(CONTROLLERS.names()) | set(D.VARIANTS)
    assert {"pid", "fl-pd", "fl-backstepping", "fl-smc", "fl-smc-eq"} <= set(table["controller"])
    assert set(table["actuators"]) == set(D.ACTUATORS)
    # every figure the report references exists, and every figure of the paper is referenced
    pngs = re.findall(r"!\[[^\]]*\]\(([^)]+\.png)\)", text)
    svgs = re.findall(r"\[SVG\]\(([^)]+\.svgz)\)", text)  # gzipped SVG
    assert pngs and len(pngs) == len(svgs)
    for rel in pngs + svgs:
        assert (out / rel).is_file(), rel
    for spec in D.FIGURES:
        if (out / f"{spec.stem}.png").exists():
            assert f"{spec.stem}.png" in pngs and (out / f"{spec.stem}.svgz").exists()
        else:  # only a figure whose disturbance is unavailable, or (quick) the ablations, may be missing
            assert spec.group in ("wind", "ablation") and "Not drawn" in text
    # no temporary files left behind
    assert not [p for p in out.rglob("*") if p.name.endswith(".tmp") or ".tmp." in p.name or "quadlaw-tmp" in p.name]


def test_report_lists_every_claim_with_a_verdict(quick_run):
    text = quick_run[1].read_text()
    for n in [f"C{k}" for k in range(1, 9)]:
        m = re.search(rf"^\| {n} \|.*\*\*(supported|mixed|not supported)\*\* \|.*\| v{C.RULES_VERSION} \|", text,
                      re.MULTILINE)
        assert m, f"claim {n} has no verdict row with its rule version"
        assert re.search(rf"^### {n}: (supported|mixed|not supported)$", text, re.MULTILINE)
        assert re.search(rf"^### {n}: .*\n\n(\*Nominal vehicle:\* .*\n\n)?\*Paper:\*.*\n\n\*Rule \(version "
                         rf"{C.RULES_VERSION}\):\*.*\n\n\*Flips if:\* \S",
                         text, re.MULTILINE), n
    # quick flies no ablation and no eps sweep: those rows say "not flown", never a verdict in bold
    for n in ("R1", "E1", "E2"):
        assert re.search(rf"^\| {n} \|[^|]*\| not flown \| not flown \| not flown \|", text, re.MULTILINE), n
    # quick mode says which verdicts it cannot judge; the linear analysis and the closing note are there
    assert "## What --quick cannot judge" in text
    for k in D.QUICK_CANNOT_JUDGE:
        assert f"**{k}**" in text
    assert "## Linear analysis at hover" in text and "## Closing note" in text
    assert f"*Rule (version {C.RULES_VERSION}):*" in text and "errata" in text and "3 sigma" in text and "assumption" in text


def test_metrics_na_where_undefined(quick_run):
    out, _ = quick_run
    table = paper.read_metrics(out / "metrics.csv")
    raw = (out / "metrics.csv").read_text()
    assert "n/a" in raw
    circle = table[table["experiment"] == "fig6_circle_large"]
    assert circle["overshoot"].isna().all()  # no step metrics off a step
    steps = table[(table["group"] == "fig4") & (table["diverged"] == False)]
    assert steps["overshoot"].notna().all() and steps["rise_time"].notna().all()
    div = table[table["diverged"] == True]
    assert not div.empty  # (quick) the earlier baseline pid-ff diverges on the 5 m steps
    assert div["rmse"].isna().all() and div["overshoot"].isna().all() and div["t_diverged"].notna().all()
    ok = table[table["diverged"] == False]
    assert ok["t_diverged"].isna().all() and ok["rmse"].notna().all()


def test_figure_lines_equal_plotted_lines(quick_run):
    out, _ = quick_run
    data = out / "data"
    for spec in D.FIGURES:
        names = (
            [D.paper_sweep(True).name]
            if spec.group == "sweep"
            else sorted(
                p.name
                for p in data.iterdir()
                if p.is_dir()
                and F.load_meta(p.name, data).get("group") == spec.group
                and not F.load_meta(p.name, data).get("skipped")
            )
        )
        if not names:
            continue
        fig = F.draw(spec, names, data)
        ncols = len(D.ACTUATORS)
        assert len(fig.axes) == ncols * len(names)
        for row, name in enumerate(names):  # one row of panels per experiment
            expected = {  # the figure draws its comparison's controllers (all, if it names none)
                k: v
                for k, v in F.figure_lines(name, data).items()
                if spec.controllers is None
                or k.startswith("reference")
                or k.split(" [")[0] in spec.controllers
            }
            plotted = {
                ln.get_gid(): ln
                for ax in fig.axes[row * ncols : (row + 1) * ncols]
                for ln in ax.get_lines()
                if ln.get_gid()
            }
            assert set(plotted) == set(expected), (spec.stem, name)
            for key, (x, y) in expected.items():
                np.testing.assert_array_equal(plotted[key].get_xdata(), x, err_msg=key)
                np.testing.assert_array_equal(plotted[key].get_ydata(), y, err_msg=key)
                assert plotted[key].axes.get_xlabel() and plotted[key].axes.get_ylabel()


def test_figure_lines_are_the_saved_series(quick_run, tmp_path):
    out, _ = quick_run
    data = out / "data"
    name = "fig5_step_x_5m"
    lines = F.figure_lines(name, data)
    r = SimResult.load(data / name / "fl-pd__ideal.npz")
    np.testing.assert_array_equal(lines["fl-pd [ideal]"][0], r.t)
    np.testing.assert_array_equal(lines["fl-pd [ideal]"][1], r.state[0, :, 0])  # along x from the origin
    np.testing.assert_array_equal(lines["reference [ideal]"][1], r.reference_of(0)[:, 0, 0])
    # (quick) the earlier baseline pid-ff diverges on the 5 m step: its line stops and a marker
    # sits on its last point (the conventional pid does not diverge there)
    assert "pid-ff [ideal] diverged" in lines and "pid [ideal] diverged" not in lines
    x, y = lines["pid-ff [ideal]"]
    last = np.flatnonzero(np.isfinite(y))[-1]
    assert lines["pid-ff [ideal] diverged"][0][0] == x[last]
    # the sweep's lines come from its CSV
    sw = pd.read_csv(data / "sweep_x" / "sweep.csv", na_values=["n/a"])
    d = sw[(sw.controller == "pid") & (sw.actuators == "ideal")].sort_values("step_size")
    s, rel = F.figure_lines("sweep_x", data)["pid [ideal]"]
    np.testing.assert_allclose(s, d.step_size)
    np.testing.assert_allclose(rel, d.rmse / d.step_size)


# ----------------------------------------------------------------------------- claim rules
def _table(rows):
    """A metrics table with every column (NaN where a row does not say)."""
    full = [{c: r.get(c, math.nan) for c in runner.COLUMNS} for r in rows]
    for r in full:
        if not isinstance(r["diverged"], bool):
            r["diverged"] = False
        if not isinstance(r["actuators"], str):
            r["actuators"] = "ideal"
    return pd.DataFrame(full)


def _pairs(group, names, fl, pid, scale="", pid_div=()):
    """fl-pd and pid rows with the same number as RMSE and as RMS error over the last 5 s."""
    rows = []
    for n, a, b in zip(names, fl, pid):
        rows.append(
            {"experiment": n, "controller": "fl-pd", "group": group, "scale": scale, "rmse": a, "rms_last_5s": a}
        )
        if n in pid_div:
            rows.append(
                {
                    "experiment": n,
                    "controller": "pid",
                    "group": group,
                    "scale": scale,
                    "diverged": True,
                    "message": "diverged at t = 0.3 s because ...",
                }
            )
        else:
            rows.append(
                {"experiment": n, "controller": "pid", "group": group, "scale": scale, "rmse": b, "rms_last_5s": b}
            )
    return rows


STEPS = ["s_x", "s_y", "s_diagonal"]


def _steps_c1(fl_os, fl_ts, fl_rmse, pid_os=16.0, pid_ts=6.9, pid_rmse=1.0, actuators="ideal"):
    rows = []
    for n, a, b, c in zip(STEPS, fl_os, fl_ts, fl_rmse):
        rows.append({"experiment": n, "controller": "fl-pd", "group": "fig4", "overshoot": a,
                     "settling_time": b, "rmse": c, "actuators": actuators})
        rows.append({"experiment": n, "controller": "pid", "group": "fig4", "overshoot": pid_os,
                     "settling_time": pid_ts, "rmse": pid_rmse, "actuators": actuators})
    return rows


def test_c1_flips():
    # better on overshoot and settling, RMSE a tie: slightly better in every step
    assert C.claim_c1(_table(_steps_c1([0.0] * 3, [2.5] * 3, [1.0] * 3))).verdict == C.SUPPORTED
    # worse RMSE (beyond "similar", 1.25) in one step: better on two measures, worse on one there -> mixed
    assert C.claim_c1(_table(_steps_c1([0.0] * 3, [2.5] * 3, [1.0, 1.0, 1.3]))).verdict == C.MIXED
    # much better RMSE (< 0.5 x) in one step: at least "slightly" -> supported
    assert C.claim_c1(_table(_steps_c1([0.0] * 3, [2.5] * 3, [1.0, 1.0, 0.3]))).verdict == C.SUPPORTED
    # equal on everything: not supported
    assert C.claim_c1(_table(_steps_c1([16.0] * 3, [6.9] * 3, [1.0] * 3))).verdict == C.NOT_SUPPORTED
    # a pid that never settles counts as infinitely slow
    assert C.claim_c1(_table(_steps_c1([16.0] * 3, [2.5] * 3, [0.9] * 3, pid_ts=math.nan))).verdict == C.SUPPORTED
    # the rotor rows are judged separately
    rows = _steps_c1([0.0] * 3, [2.5] * 3, [1.0] * 3)
    rot = _steps_c1([16.0] * 3, [6.9] * 3, [1.0] * 3, actuators="rotors")
    t = _table(rows + rot)
    assert C.claim_c1(t, "ideal").verdict == C.SUPPORTED
    assert C.claim_c1(t, "rotors").verdict == C.NOT_SUPPORTED


def test_sensitivity_relabels_a_variant_as_the_baseline():
    rows = _steps_c1([0.0] * 3, [2.5] * 3, [1.0] * 3)
    # a variant as good as fl-pd on overshoot and settling: against it the claim fails
    rows += [
        {"experiment": n, "controller": "pid-band", "group": "fig4", "overshoot": 0.0, "settling_time": 2.5, "rmse": 1.0}
        for n in STEPS
    ]
    t = _table(rows)
    assert C.claim_c1(t).verdict == C.SUPPORTED
    assert C.claim_c1(C.relabel(t, "pid-band", "pid")).verdict == C.NOT_SUPPORTED
    assert C.sensitivity(t)["C1"]["pid-band"] == C.NOT_SUPPORTED
    # fl-pd flown with another derivative mode stands in for fl-pd in that mode's column
    alt = [dict(r, controller=f"fl-pd{D.MODE_SEP}zero", overshoot=16.0, settling_time=6.9)
           for r in rows if r["controller"] == "fl-pd"]  # as good as pid on everything
    sens = C.sensitivity(_table(rows + alt))["C1"]
    assert sens["mode zero"] == C.NOT_SUPPORTED and sens[f"mode {D.default_mode('fl-pd')}"] == C.SUPPORTED


def test_c2_flips():
    base = {"group": "fig5", "names": STEPS, "pid": [1.0, 1.0, 1.0]}
    assert C.claim_c2(_table(_pairs(fl=[0.4, 0.4, 0.4], **base))).verdict == C.SUPPORTED
    assert C.claim_c2(_table(_pairs(fl=[0.4, 0.4, 0.6], **base))).verdict == C.MIXED
    assert (
        C.claim_c2(_table(_pairs(fl=[0.9, 0.9, 0.9], **base, pid_div=("s_x", "s_y", "s_diagonal")))).verdict
        == C.SUPPORTED
    )
    assert C.claim_c2(_table(_pairs(fl=[0.9, 0.9, 0.9], **base))).verdict == C.NOT_SUPPORTED


def _sweep_rows(ctrl, sizes, survived, diverged):
    return [
        {
            "experiment": f"sweep_x_{s:g}m",
            "controller": ctrl,
            "group": "sweep",
            "step_size": s,
            "survived": ok,
            "diverged": dv,
            "message": "diverged at ..." if dv else "ok",
        }
        for s, ok, dv in zip(sizes, survived, diverged)
    ]


def test_c3_flips():
    sizes = [1.0, 2.0, 4.0, 8.0]
    pid_fail = _sweep_rows("pid", sizes, [True, True, False, False], [False, False, True, True])
    fl_ok = _sweep_rows("fl-pd", sizes, [True] * 4, [False] * 4)
    fl_fail = _sweep_rows("fl-pd", sizes, [True, True, True, False], [False] * 4)
    pid_ok = _sweep_rows("pid", sizes, [True] * 4, [False] * 4)
    assert C.claim_c3(_table(pid_fail + fl_ok)).verdict == C.SUPPORTED
    assert C.claim_c3(_table(pid_fail + fl_fail)).verdict == C.MIXED
    assert C.claim_c3(_table(pid_ok + fl_ok)).verdict == C.NOT_SUPPORTED
    res = C.claim_c3(_table(pid_fail + fl_ok))
    assert res.numbers["pid largest survived (m)"] == 2.0 and res.numbers["pid first divergence (m)"] == 4.0


def test_c4_flips():
    small = _pairs("fig6", ["fig6_a", "fig6_b"], [0.9, 1.1], [1.0, 1.0], scale="small")
    large = _pairs("fig6", ["fig6_c", "fig6_d"], [0.3, 0.4], [1.0, 1.0], scale="large")
    assert C.claim_c4(_table(small + large)).verdict == C.SUPPORTED
    large_bad = _pairs("fig6", ["fig6_c", "fig6_d"], [0.3, 0.8], [1.0, 1.0], scale="large")
    assert C.claim_c4(_table(small + large_bad)).verdict == C.MIXED
    small_bad = _pairs("fig6", ["fig6_a", "fig6_b"], [1.5, 1.5], [1.0, 1.0], scale="small")
    large_none = _pairs("fig6", ["fig6_c", "fig6_d"], [0.9, 0.9], [1.0, 1.0], scale="large")
    assert C.claim_c4(_table(small_bad + large_none)).verdict == C.NOT_SUPPORTED
    # steady state decides; the whole-run RMSE (start from rest) is a second reading
    start = [dict(r, rmse=r["rmse"] * (3.0 if r["controller"] == "fl-pd" else 1.0)) for r in small + large]
    res = C.claim_c4(_table(start))
    assert res.verdict == C.SUPPORTED and res.readings["whole-run RMSE (start from rest included)"].startswith("not supported")
    # the 1 g limit case is reported, not scored
    limit = _pairs("fig6", ["fig6_e"], [5.0], [1.0], scale="limit")
    res = C.claim_c4(_table(small + large + limit))
    assert res.verdict == C.SUPPORTED and any("Limit case fig6_e" in n for n in res.notes)


def _fig7(bs_growth=1.0, pid_growth=1.0, pid_div=False, bs_rms=0.07, pid_rms=0.2):
    pid = {
        "experiment": D.FIG7_MAIN,
        "controller": "pid",
        "group": "fig7",
        "growth": pid_growth,
        "rms_last_5s": pid_rms,
    }
    if pid_div:
        pid = {
            "experiment": D.FIG7_MAIN,
            "controller": "pid",
            "group": "fig7",
            "diverged": True,
            "message": "diverged ...",
        }
    bs = {
        "experiment": D.FIG7_MAIN,
        "controller": C.BS_C1,  # C5 scores the paper's own law (c = 1)
        "group": "fig7",
        "growth": bs_growth,
        "rms_last_5s": bs_rms,
    }
    return _table([pid, bs])


def test_c5_flips():
    assert C.claim_c5(_fig7(pid_div=True)).verdict == C.SUPPORTED
    assert C.claim_c5(_fig7(pid_growth=1.5)).verdict == C.SUPPORTED
    assert C.claim_c5(_fig7()).verdict == C.MIXED  # both bounded, backstepping smaller
    assert C.claim_c5(_fig7(pid_rms=0.07)).verdict == C.NOT_SUPPORTED
    assert C.claim_c5(_fig7(bs_growth=1.5, pid_div=True)).verdict == C.NOT_SUPPORTED


def _fig8(bs_tr=0.3, smc_tr=0.5, bs_ss=0.07, smc_ss=0.03, smc_div=False, smc_tr_3d=None):
    """fig. 8 rows: the same numbers on z and on the 3-D error (unless smc_tr_3d is given)."""
    rows = [
        {
            "experiment": D.FIG8_MAIN,
            "controller": "fl-backstepping",
            "group": "fig8",
            "iae_first_3s": bs_tr,
            "rms_last_5s": bs_ss,
            "iae_first_3s_z": bs_tr,
            "rms_last_5s_z": bs_ss,
        }
    ]
    if smc_div:
        rows.append(
            {
                "experiment": D.FIG8_MAIN,
                "controller": "fl-smc",
                "group": "fig8",
                "diverged": True,
                "message": "d",
            }
        )
    else:
        rows.append(
            {
                "experiment": D.FIG8_MAIN,
                "controller": "fl-smc",
                "group": "fig8",
                "iae_first_3s": smc_tr if smc_tr_3d is None else smc_tr_3d,
                "rms_last_5s": smc_ss,
                "iae_first_3s_z": smc_tr,
                "rms_last_5s_z": smc_ss,
            }
        )
    return _table(rows)


def test_c6_flips():
    assert C.claim_c6(_fig8()).verdict == C.SUPPORTED
    assert C.claim_c6(_fig8(smc_ss=0.08)).verdict == C.MIXED
    assert C.claim_c6(_fig8(bs_tr=0.6)).verdict == C.MIXED
    assert C.claim_c6(_fig8(bs_tr=0.6, smc_ss=0.08)).verdict == C.NOT_SUPPORTED
    assert (
        C.claim_c6(_fig8(smc_div=True)).verdict == C.MIXED
    )  # better transient; a diverged smc has no better steady state
    # scored on z; the 3-D error is a second reading
    res = C.claim_c6(_fig8(bs_tr=0.6, smc_tr=0.5, smc_tr_3d=1.0))
    assert res.verdict == C.MIXED and res.readings["3-D error"].startswith("supported")


def _c7(pid_wind=0.5, pid_mis=0.5, fl=0.1, pid_div=False):
    rows = []
    for e in ("wind_dryden_hover", "mismatch_step"):
        g = "wind" if e.startswith("wind") else "mismatch"
        rows.append({"experiment": e, "controller": "fl-pd", "rms_last_5s": fl, "group": g})
        rows.append({"experiment": e, "controller": "fl-backstepping", "rms_last_5s": fl / 2, "group": g})
        p = pid_wind if e.startswith("wind") else pid_mis
        rows.append({"experiment": e, "controller": "pid", "rms_last_5s": p, "diverged": pid_div, "group": g})
    return _table(rows)


def test_c7_flips():
    assert C.claim_c7(_c7()).verdict == C.SUPPORTED  # 10x the best FL law, above 5 cm
    assert C.claim_c7(_c7(pid_div=True)).verdict == C.SUPPORTED
    assert C.claim_c7(_c7(pid_mis=0.06)).verdict == C.MIXED  # fails in wind, only worse under mismatch
    assert C.claim_c7(_c7(pid_wind=0.01, pid_mis=0.01)).verdict == C.NOT_SUPPORTED


def test_r1_flips():
    def rows(ratios):
        out = []
        for e in ("ablation_a", "ablation_b"):
            out.append({"experiment": e, "controller": "fl-pd", "group": "ablation", "rmse": 1.0})
            for a, r in zip(D.ABLATIONS, ratios[e]):
                out.append({"experiment": e, "controller": a, "group": "ablation", "rmse": r})
        return _table(out)

    assert C.claim_r1(rows({"ablation_a": [2.5, 1.0, 1.0], "ablation_b": [1.0, 3.0, 2.0]})).verdict == C.SUPPORTED
    assert C.claim_r1(rows({"ablation_a": [2.5, 1.0, 1.0], "ablation_b": [1.0, 1.2, 1.0]})).verdict == C.MIXED
    assert C.claim_r1(rows({"ablation_a": [1.0, 1.0, 1.0], "ablation_b": [1.05, 1.0, 1.0]})).verdict == C.NOT_SUPPORTED


def test_every_claim_reports_rule_and_numbers():
    t = _table(_pairs("fig4", STEPS, [0.9] * 3, [1.0] * 3))
    for res in C.evaluate_all(t):
        assert res.verdict in C.VERDICTS and res.rule and res.paper and isinstance(res.numbers, dict)


# ----------------------------------------------------------------------------- definitions
def test_definitions_are_consistent():
    for quick in (False, True):
        exps = D.paper_experiments(quick)
        names = [e.name for e in exps]
        assert len(names) == len(set(names))
        for e in exps:
            assert {D.registry_name(c) for c in e.controllers} <= set(CONTROLLERS.names())
            assert e.plot in F.AXIS_LABELS
        groups = {e.group for e in exps} | {"sweep"} | ({"ablation"} if quick else set())
        assert {f.group for f in D.FIGURES} <= groups
        for n in (D.FIG7_MAIN, D.FIG8_MAIN):
            assert n in names
    full = {e.name: e for e in D.paper_experiments(False)}
    circles = [e.reference for e in full.values() if e.group == "fig6" and e.plot == "xy"]
    acc = sorted(c.centripetal_acceleration for c in circles)
    assert acc[0] == pytest.approx(0.197, rel=0.01) and acc[-1] == pytest.approx(9.81, rel=1e-6)
    assert D.paper_sweep(False).grid() == [0.25 * 2**k for k in range(9)]


def test_missing_disturbance_is_skipped_not_fatal():
    wind = next(e for e in D.paper_experiments(True) if e.group == "wind")
    ghost = dataclasses.replace(wind, disturbances=(D.DisturbanceSpec("no-such-wind", {}),))
    prepared = runner.prepare(ghost)
    assert prepared.skipped and "not available" in prepared.skipped


def test_run_writes_report_html(quick_run):
    out, _report = quick_run
    page = out / "report.html"
    assert page.is_file() and page.stat().st_size < 20e6
    text = page.read_text()
    assert "<h2>Claims</h2>" in text and all(f"<td>C{k}</td>" in text for k in range(1, 7))
    groups = {p.name for p in (out / "data").iterdir() if p.is_dir() and any(p.glob("*.npz"))}
    assert len(re.findall(r'data-figure="sg-\d+"', text)) == len(groups)  # one signal figure per experiment
    assert all(f'">{g}</option>' in text for g in groups)  # and each in the 3-D view's list


def test_the_up_front_compile_probes_every_controller_step_the_paper_flies(monkeypatch):
    """One probe per compiled part: each family step and variant (fl, fl with Remark 1's
    ablations, small-angle, se3) the batches fly, per disturbances and actuators; a step left
    out would compile later, in the run, one process only."""
    import quadlaw.sim.precompile as C
    from quadlaw.control.families import FAMILIES
    from quadlaw.control.families.base import G_FAMILY

    hover = next(e for e in D.paper_experiments(True) if not e.disturbances)
    p = runner.prepare(hover)
    names = ("fl-pd", "fl-pd-noA", "fl-backstepping", "pid", "pid-ff", "se3")
    batches = {(c, None, (), hover.duration): [p] for c in names}
    seen: list[list[dict]] = []
    asked: list[tuple[str, ...]] = []
    monkeypatch.setattr(
        C, "precompile", lambda flights, workers=None, calls=(): seen.append(flights) or asked.append(tuple(calls)) or 0
    )
    runner.precompile_kernels(batches, ("ideal",))
    # and the batch functions its report calls after the flights, beside them
    assert asked == [("quadlaw_experiments.runner:warm_batch_functions",)]

    def step_of(controller):
        gains = controller.spec(p.nominal, D.DT)
        family = FAMILIES.by_code(int(gains[G_FAMILY]))
        return family.name, family.variant_of(gains) if family.variant_of else ""

    probed = sorted(step_of(f["controller"]) for f in seen[0])
    assert probed == [("fl", ""), ("fl", "ablated"), ("se3", ""), ("small-angle", "")]


def test_printed_ratios_are_the_verdicts_inputs_on_the_run(quick_run):
    """Every ratio REPORT.md prints under a verdict is the ratio of the two cells of metrics.csv
    the verdict graded (found here by a boolean mask of their own, not through claims' index)."""
    out, report = quick_run
    table = paper.read_metrics(out / "metrics.csv")
    text = report.read_text()
    seen = 0
    for res in C.evaluate_all(table, "ideal"):
        for c in res.cases:
            def cell(who, c=c):
                r = table[(table.actuators == "ideal") & (table.experiment == c.experiment) & (table.controller == who)]
                return float(r.iloc[0][c.metric])

            a, b = cell(c.candidate), cell(c.baseline)
            if c.candidate_diverged or c.baseline_diverged or not (math.isfinite(a) and math.isfinite(b)):
                continue
            assert c.value == a and c.base_value == b
            assert res.numbers[C.ratio_key(c)] == pytest.approx(a / b, rel=1e-12)
            assert f"| {C.ratio_key(c)} | {res.numbers[C.ratio_key(c)]:.4g} |" in text, C.ratio_key(c)
            seen += 1
    assert seen >= 10


def test_every_claim_flown_has_a_monte_carlo_row(quick_run):
    """C3 (the sweep's grid) and C8 (step maps) have Monte Carlo rows too; the verdict column
    is the rule's verdict, the nominal one beside it where a fragile verdict moved."""
    text = quick_run[1].read_text()
    mc = text[text.index("| claim | nominal verdict | Monte Carlo |"):]
    for n in ("C1", "C2", "C3", "C4", "C5", "C6", "C7", "C8"):
        m = re.search(rf"^\| {n} \| (supported|mixed|not supported) \| supported in (\d+) of (\d+) .*\| "
                      r"(supported|mixed|not supported) \|", mc, re.MULTILINE)
        assert m, n
        nominal, verdict = m.group(1), m.group(4)
        assert verdict == nominal or (verdict == C.MIXED and "fragile" in m.group(0)), m.group(0)
    # C4 on the nominal vehicle is supported and fragile: fl-pd has no integral action, so the
    # smallest mass step already moves it, while 10 % more inertia alone does not
    c4 = re.search(r"^\| C4 \| supported \|.*\| mixed \| (.*) \|$", mc, re.MULTILINE)
    assert c4, "C4's nominal verdict and its one-factor search"
    mass, inertia = c4.group(1).split(" ; ")
    assert mass.startswith("mixed from +0.2%") and inertia == "supported kept up to +10%"


def test_a_diverged_runs_peaks_are_its_logged_maxima(quick_run):
    """metrics.csv's peaks of a diverged run (the simulator gives NaN there) are the largest
    commanded thrust and torque norm of its saved series up to the divergence."""
    out, _ = quick_run
    table = paper.read_metrics(out / "metrics.csv")
    div = table[table["diverged"] == True]
    assert not div.empty
    for r in div.itertuples():
        res = SimResult.load(runner.series_path(out / "data", r.experiment, r.controller, r.actuators))
        w = res.wrench_cmd[0]
        w = w[np.all(np.isfinite(w), axis=1)]
        assert r.peak_effort == pytest.approx(w[:, 0].max(), rel=1e-5)
        assert r.peak_torque == pytest.approx(np.linalg.norm(w[:, 1:4], axis=1).max(), rel=1e-5)


def test_lyapunov_figure_draws_each_laws_own_bounds(quick_run):
    """Backstepping: V against eps / (8 min(c, kappa)) and c e1^2 + kappa zeta^2 against eps/4;
    sliding mode: S^2/2 against eps^2/2 and e1^2/2 against eps^2/(2 alpha^2), no eps/4; each V
    recomputed here from the saved state and reference."""
    from quadlaw_experiments import lyapunov as LY

    out, report = quick_run
    seen = set()
    for e, laws in LY.CASES:
        for law in laws:
            s = LY.lyapunov_series(out / "data", e, law)
            assert s is not None, law
            g = runner.make_controller(law, None).gains_table(runner.vehicle())
            r = SimResult.load(runner.series_path(out / "data", e, law, "ideal"))
            e1 = r.state[0, :, 2] - r.reference_of(0)[:, 2, 0]
            e2 = r.state[0, :, 8] - r.reference_of(0)[:, 2, 1]
            eps = g["position eps"]
            (level, second) = s.curves
            assert level.kind == "level" and np.array_equal(level.values, s.V)
            if "position c" in g:
                c, k = g["position c"], g["position kappa"]
                zeta = e2 + c * e1
                assert np.allclose(s.V, 0.5 * (e1**2 + zeta**2))
                assert level.line == pytest.approx(eps / (8 * min(c, k))) and level.line_name.startswith("ultimate")
                assert second.kind == "rate" and second.line == pytest.approx(eps / 4)
                assert np.allclose(second.values, c * e1**2 + k * zeta**2)
            else:
                a = g["position alpha"]
                assert np.allclose(s.V, 0.5 * (a * e1 + e2) ** 2)
                assert level.line == pytest.approx(eps**2 / 2)
                assert second.kind == "level" and second.line == pytest.approx(eps**2 / (2 * a**2))
                assert np.allclose(second.values, 0.5 * e1**2)
                assert not any("eps / 4" in cv.line_name for cv in s.curves)
            seen.add(law)
    assert seen == {"fl-backstepping", "fl-backstepping-c1", "fl-smc", "fl-smc-eq"}
    assert (out / "lyapunov_V.png").exists() and "eps/4 is not drawn for sliding mode" in report.read_text()


def test_every_table_of_runs_has_peak_thrust_and_torque(quick_run):
    """The claims' numbers, the sweep, the region maps, the control-rate and noise sweeps, the
    limits and the chattering tables all carry the runs' peak commanded thrust and torque."""
    text = quick_run[1].read_text()
    headers = [line for line in text.splitlines() if line.startswith("| ") and "peak thrust" in line]
    for section in ("## Step-size sweep (C3)", "## Regions of convergence", "Runs with an explicit acceleration",
                    "Chattering (total variation"):
        body = text[text.index(section):]
        table = body[body.index("\n|"):].split("\n\n")[0]
        assert "peak thrust (N)" in table.splitlines()[1] and "peak torque (N m)" in table.splitlines()[1], section
    assert "`RMSE m / peak thrust N / peak torque N m`" in text and "peak thrust (N) / peak torque (N m)`" in text
    for n in ("C1", "C2", "C3", "C4", "C5", "C6", "C7", "C8"):
        part = text[text.index(f"### {n}: "):]
        part = part[:part.index("\n### ")]
        assert "peak thrust (N)" in part and "peak torque (N m)" in part, n
    assert headers


def test_report_gives_the_papers_reference_as_far_as_its_text_does(quick_run):
    from quadlaw_experiments import report as REP

    out, _ = quick_run
    assert REP.paper_reference() in (out / "REPORT.md").read_text()


def test_data_readme_lists_the_periods_the_files_hold(quick_run):
    """data/README.md is written from the same rules the files are saved by, and each file's
    meta_json gives its columns' periods: 10 ms for what the report reads, 100 ms for the rest."""
    import json

    out, _ = quick_run
    text = (out / "data" / "README.md").read_text()
    assert "Every 10 ms, bit for bit" in text and "Every 100 ms" in text and "`data/README.md`" in (out / "REPORT.md").read_text()
    f = out / "data" / "fig4_step_x_0.5m" / "fl-pd__rotors.npz"
    meta = json.loads(np.load(f)["meta_json"].tobytes())
    read = runner.read_columns("fig4_step_x_0.5m", "rotors", False)
    for name, periods in meta["sample_period"].items():
        assert periods == [0.01 if c in read.get(name, ()) else 0.1 for c in range(len(periods))], name
