"""Light outputs: the HTML traces are decimated with an error bound (peaks kept to full height;
a chattering band by its envelope), the time series of ``quadlaw run`` live in result.npz (no
CSV unless asked), the page links the full-rate file."""

from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest

import quadlaw
from quadlaw import cli
from quadlaw.report.decimate import bounded_indices, decimate
from quadlaw.report.flight import downsample_indices, envelope_indices


def _buckets(n: int, max_points: int) -> np.ndarray:
    return np.linspace(0, n, max_points // 2).astype(int)  # max_points // 2 - 1 buckets


@pytest.mark.parametrize("n, max_points", [(20001, 2000), (10_000, 400), (4999, 100), (97, 8)])
def test_the_envelope_keeps_every_buckets_extremes_and_ends(n, max_points):
    rng = np.random.default_rng(n)
    y = np.cumsum(rng.normal(size=n))
    y[rng.integers(0, n, 5)] += rng.normal(0, 50, 5)  # spikes
    idx = envelope_indices(y, max_points)
    assert idx.size <= max_points and np.all(np.diff(idx) > 0)
    assert idx[0] == 0 and idx[-1] == n - 1
    edges = _buckets(n, max_points)
    for a, b in zip(edges[:-1], edges[1:]):
        kept = idx[(idx >= a) & (idx < b)]
        assert y[kept].max() == y[a:b].max() and y[kept].min() == y[a:b].min()


def test_a_spike_a_stride_misses_is_kept_and_gaps_stay_gaps():
    y = np.sin(np.linspace(0.0, 20.0, 20001))
    y[12345] = 5.0
    y[777] = np.nan
    assert 12345 not in downsample_indices(y.size, 2000)
    idx = envelope_indices(y, 2000)
    assert 12345 in idx and 777 in idx and np.nanmax(y[idx]) == 5.0


def test_short_series_are_kept_whole_and_bad_sizes_refused():
    assert envelope_indices(np.arange(10.0), 10).tolist() == list(range(10))
    with pytest.raises(quadlaw.ParameterError, match="max_points must be an int >= 4"):
        envelope_indices(np.arange(10.0), 3)


def _decode(trace: dict) -> np.ndarray:
    from quadlaw.report.html import trace_values

    return trace_values(trace["y"])


@pytest.fixture(scope="module")
def smc_page_traces(paper):
    """A chattering flight (fl-smc, 2 m step, 4 s), the page's traces of it at 400 points and
    the full series they draw, in the same order."""
    from quadlaw.report.html import _signal_figure, _signals

    r = quadlaw.simulate(paper, "fl-smc", quadlaw.references.Step(end=(2.0, 0.0, 0.0)), duration=4.0)
    fig = _signal_figure([{"result": r, "vehicle": 0, "label": "smc", "color": "#000", "dash": "solid"}], 400)
    full = [y for key in ("position", "error", "attitude", "thrust", "torque") for y in _signals(r, 0).get(key, [])]
    return r, [t for t in fig["data"] if t["name"] == "smc"], full


def test_every_html_signal_trace_spans_its_full_series(smc_page_traces):
    """The page's traces of a chattering flight reach each signal's full minimum and maximum."""
    _, traces, full = smc_page_traces
    assert len(traces) == len(full)
    for tr, y in zip(traces, full):
        from quadlaw.report.html import trace_values

        got = _decode(tr)
        assert got.size <= 400 and trace_values(tr["x"]).size == got.size
        assert got.max() == pytest.approx(y.max(), rel=2.0**-23) and got.min() == pytest.approx(y.min(), rel=2.0**-23)


def test_run_keeps_its_series_in_the_result_file_and_the_page_links_it(tmp_path):
    src = (quadlaw_root() / "examples" / "fig4_small_step.toml").read_text().replace("duration = 10.0", "duration = 0.5")
    (tmp_path / "s.toml").write_text(src)
    assert cli.main(["run", str(tmp_path / "s.toml"), "--out", str(tmp_path / "o"), "-q"]) == 0
    names = sorted(p.name for p in (tmp_path / "o").iterdir() if not p.name.startswith("."))
    assert names == ["metrics.csv", "report.html", "result.npz", "trajectory.png"]
    assert '<a href="result.npz">' in (tmp_path / "o" / "report.html").read_text()
    assert quadlaw.SimResult.load(tmp_path / "o" / "result.npz").state.shape == (1, 501, 12)


def test_run_saves_packed_with_the_positions_exact_and_full_precision_on_request(tmp_path):
    """result.npz: format 4 by default (positions and reference positions bit for bit, the rest
    float32, the metrics exact), float64 format 2 with --full-precision; both smaller than or
    equal to what they hold."""
    import json

    from quadlaw.scenario import load_scenario

    src = (quadlaw_root() / "examples" / "fig4_small_step.toml").read_text().replace("duration = 10.0", "duration = 0.5")
    (tmp_path / "s.toml").write_text(src)
    flown = load_scenario(tmp_path / "s.toml").run()
    for flag, fmt in (([], "quadlaw.SimResult/4"), (["--full-precision"], "quadlaw.SimResult/2")):
        out = tmp_path / ("f" if flag else "c")
        assert cli.main(["run", str(tmp_path / "s.toml"), "--out", str(out), "-q", *flag]) == 0
        with np.load(out / "result.npz") as z:
            assert json.loads(bytes(z["meta_json"]).decode())["format"] == fmt
        back = quadlaw.SimResult.load(out / "result.npz")
        assert all(np.array_equal(back.metrics[k], v, equal_nan=True) for k, v in flown.metrics.items())
        assert np.array_equal(back.final_state, flown.final_state) and np.array_equal(back.t, flown.t)
        assert np.array_equal(back.state[..., :3], flown.state[..., :3])
        assert np.array_equal(back.reference_of(0)[:, :3, 0], flown.reference_of(0)[:, :3, 0])
        rest = flown.state[..., 3:]
        if flag:
            assert np.array_equal(back.state, flown.state) and np.array_equal(back.wrench_cmd, flown.wrench_cmd)
        else:
            assert not np.array_equal(back.state[..., 3:], rest)  # float32: this flight's rates are not all exact
            assert np.array_equal(back.state[..., 3:], rest.astype(np.float32).astype(np.float64))
    sizes = [(tmp_path / d / "result.npz").stat().st_size for d in ("c", "f")]
    assert sizes[0] < 0.6 * sizes[1]


def quadlaw_root():
    from pathlib import Path

    return Path(__file__).resolve().parents[1]


# -- the error-bounded decimation ------------------------------------------------------------------
def _worst(t, y, idx):
    """The largest distance from a finite sample to the chord between the kept samples around it,
    written out sample by sample (not np.interp, which the decimation itself uses)."""
    worst = 0.0
    for a, b in itertools.pairwise(idx):
        if not (np.isfinite(y[a]) and np.isfinite(y[b])):
            continue  # a gap: nothing is drawn
        for i in range(a + 1, b):
            if np.isfinite(y[i]):
                chord = y[a] + (y[b] - y[a]) * (t[i] - t[a]) / (t[b] - t[a])
                worst = max(worst, abs(y[i] - chord))
    return worst


def _signals(n: int):
    rng = np.random.default_rng(n)
    t = np.cumsum(rng.uniform(0.5, 1.5, n)) * 1e-2  # uneven steps
    walk = np.cumsum(rng.normal(size=n))
    gaps = np.sin(3 * t)
    gaps[n // 3: n // 3 + 40] = np.nan
    gaps[-5:] = np.nan  # a diverged run's tail
    spikes = np.cos(t)
    spikes[rng.integers(0, n, 3)] += 7.0
    return t, {"walk": walk, "sine with gaps": gaps, "spikes": spikes, "step": np.where(t > t[n // 2], 5.0, 0.0),
               "chattering": np.sign(np.sin(400 * t)) + 0.1 * t}


@pytest.mark.parametrize("n, max_points", [(3001, 400), (1200, 150), (600, 2000)])
def test_every_sample_is_within_the_stated_bound_of_the_drawn_line(n, max_points):
    t, signals = _signals(n)
    for name, y in signals.items():
        d = decimate(t, y, max_points)
        idx = d.indices
        assert np.all(np.diff(idx) > 0) and idx[0] == 0 and idx[-1] == n - 1, name
        assert idx.size <= max_points, name
        assert _worst(t, y, idx) <= d.tolerance * (1 + 1e-12) + 1e-15, name
        finite = np.isfinite(y)
        assert y[idx][np.isfinite(y[idx])].max() == y[finite].max(), name  # peaks at full height
        assert y[idx][np.isfinite(y[idx])].min() == y[finite].min(), name
        # each gap stays a gap: its first and last sample are kept (two gaps, the tail's ends at the last sample)
        assert np.isnan(y[idx]).sum() == (4 if name == "sine with gaps" else 0), name
        span = np.ptp(y[finite])
        if d.tolerance > 0.02 * span:  # past 1/50 of the range: the envelope, its bound measured
            assert np.array_equal(idx, envelope_indices(y, max_points)), name
        else:  # the default bound 1/1000 of the range, doubled only until the points fit
            doublings = np.log2(d.tolerance / (1e-3 * span))
            assert doublings == pytest.approx(round(doublings), abs=1e-9) and doublings >= -1e-9, name
            if round(doublings) > 0:
                assert bounded_indices(t, y, d.tolerance / 2).size > max_points, name


def test_a_chattering_band_is_drawn_by_its_envelope_and_its_bound_measured():
    t, signals = _signals(3001)
    y = signals["chattering"]
    d = decimate(t, y, 400)
    assert d.tolerance > 0.02 * np.ptp(y)  # no line of 400 points follows 4000 switchings
    assert np.array_equal(d.indices, envelope_indices(y, 400))
    assert d.tolerance == pytest.approx(_worst(t, y, d.indices), rel=1e-12)


def test_a_path_keeps_every_coordinate_within_its_own_bound():
    t = np.linspace(0.0, 20.0, 2001)
    path = np.stack([np.cos(t), 3 * np.sin(t), 0.2 * t], axis=1)
    tol = np.array([1e-3, 3e-3, 1e-4])
    idx = bounded_indices(t, path, tol)
    assert all(_worst(t, path[:, c], idx) <= tol[c] for c in range(3))
    assert idx.size < 400
    with pytest.raises(quadlaw.ParameterError, match="tolerance must be finite and >= 0"):
        bounded_indices(t, path, -1.0)
    with pytest.raises(quadlaw.ParameterError, match="t must be strictly increasing"):
        bounded_indices(t[::-1], path, 1e-3)


def test_each_html_trace_is_within_its_stated_bound_of_the_full_series(smc_page_traces):
    """The page's own data: decode each trace (float32 times and values) and hold it to the
    bound it states (meta.tolerance, also in its hover text), plus float32's rounding."""
    from quadlaw.report.html import QUANTUM, trace_values

    r, traces, full = smc_page_traces
    assert len(traces) == len(full)
    for tr, y in zip(traces, full):
        got = _decode(tr)
        x = trace_values(tr["x"]) if "x" in tr else tr["x0"] + tr["dx"] * np.arange(got.size)
        idx = np.searchsorted(r.t, x - 1e-6)  # the samples drawn (float32 times: to a microsecond)
        assert np.allclose(r.t[idx], x, atol=2e-6, rtol=0)
        tol = tr["meta"]["tolerance"]
        assert f"within {tol:.2g}" in tr["hovertemplate"] or tol == 0
        if isinstance(tr["y"], dict) and "d" in tr["y"]:  # rounded to steps: the line as drawn within tol
            decimated = tol / (1 + QUANTUM / 2)
            assert np.all(np.abs(got - y[idx]) <= QUANTUM / 2 * decimated * (1 + 1e-9))
            assert _worst(r.t, y, idx) <= decimated * (1 + 1e-12) + 1e-15
            drawn = np.interp(r.t, x, got)
            assert np.nanmax(np.abs(drawn - y)) <= tol * (1 + 1e-9)
        else:
            rounding = 2.0**-24 * np.nanmax(np.abs(y))
            assert np.all(np.abs(got - y[idx]) <= rounding)
            assert _worst(r.t, y, idx) <= tol * (1 + 1e-12) + 1e-15


# -- quadlaw paper's data/: what the figures and the numbers read is kept at its precision ----------
def _same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return (math.isnan(a) and math.isnan(b)) or a == b
    return a == b


def test_what_the_figures_metrics_and_page_read_of_data_is_what_an_undecimated_run_gives(tmp_path, monkeypatch):
    """The same experiments (ideal and rotor actuators, one run diverged) saved three ways: as
    quadlaw paper saves data/ (two rates), as it did before (format 4: float32, one rate) and
    at full float64. Every figure line and V(t) series from the two-rate files equals the
    float64 one bit for bit; every metrics row computed from a two-rate file, every signal of
    the page and of its 3-D view, equals the one-rate file's. A figure, metric or page panel
    that read a decimated column would differ: the decimated columns do differ between the
    two (checked), and equal the one-rate values only at their stored samples."""
    from quadlaw_experiments import definitions as D
    from quadlaw_experiments import figures as F
    from quadlaw_experiments import lyapunov as LY
    from quadlaw_experiments import runner as R

    from quadlaw.report.html import _signals
    from quadlaw.sim.result_file import coarse_indices

    names = ("fig4_step_x_0.5m", "fig5_step_x_5m", D.FIG7_MAIN, "fig6_circle_large", "mismatch_step")
    picked = [e for e in D.paper_experiments(True) if e.name in names]
    assert len(picked) == 5  # the plot kinds axis, z, xy and error; pid-ff diverges on the 5 m step
    rows, _ = R.run_experiments(picked, tmp_path / "paper")
    assert any(r["diverged"] for r in rows)
    plain_save = quadlaw.SimResult.save
    monkeypatch.setattr(quadlaw.SimResult, "save", lambda self, path, decimate=None, **kw: plain_save(self, path, **kw))
    R.run_experiments(picked, tmp_path / "one_rate")
    monkeypatch.setattr(quadlaw.SimResult, "save", lambda self, path, **_: plain_save(self, path))
    R.run_experiments(picked, tmp_path / "full")
    for e in picked:
        a, b = F.figure_lines(e.name, tmp_path / "paper"), F.figure_lines(e.name, tmp_path / "full")
        assert list(a) == list(b) and len(a) > 2
        for label in a:
            assert all(np.array_equal(u, v, equal_nan=True) for u, v in zip(a[label], b[label])), (e.name, label)
        assert F.divergence_times(e.name, tmp_path / "paper") == F.divergence_times(e.name, tmp_path / "full")
    for law in LY.CASES[0][1]:
        a, b = (LY.lyapunov_series(tmp_path / d, D.FIG7_MAIN, law) for d in ("paper", "full"))
        assert np.array_equal(a.t, b.t) and np.array_equal(a.V, b.V), law
        assert len(a.curves) == len(b.curves) and all(
            np.array_equal(u.values, v.values) and u.line == v.line for u, v in zip(a.curves, b.curves)), law
    by_name = {e.name: e for e in picked}
    files = sorted((tmp_path / "paper").rglob("*.npz"))
    seen = {"rotors": 0, "diverged": 0, "differs": 0}
    for f in files:
        rel = f.relative_to(tmp_path / "paper")
        two, one = quadlaw.SimResult.load(f), quadlaw.SimResult.load(tmp_path / "one_rate" / rel)
        exp, (ctrl, act) = by_name[rel.parent.name], f.stem.split("__")
        rule = R.decimation(exp.name, act, bool(one.diverged[0])).columns
        assert two.decimation.columns == {k: c for k, c in rule.items() if getattr(one, k) is not None}
        row2, row1 = (R.metrics_row(exp, ctrl, act, r, 0, r) for r in (two, one))
        assert row2.keys() == row1.keys() and all(_same(row2[k], row1[k]) for k in row1), (rel, row2, row1)
        s2, s1 = _signals(two, 0), _signals(one, 0)
        assert all(np.array_equal(u, v, equal_nan=True) for k in s1 for u, v in zip(s2[k], s1[k])), rel
        idx = coarse_indices(one.t.size, R.COARSE_EVERY)
        for name, cols in two.decimation.columns.items():
            got, want = (np.asarray(getattr(r, name)).reshape(*getattr(r, name).shape[:2], -1) for r in (two, one))
            if name == "reference":
                got, want = got.reshape(got.shape[0], -1)[None], want.reshape(want.shape[0], -1)[None]
            for c in range(got.shape[-1]):
                if c in cols:
                    assert np.array_equal(got[:, idx, c], want[:, idx, c], equal_nan=True), (rel, name, c)
                    seen["differs"] += not np.array_equal(got[..., c], want[..., c], equal_nan=True)
                else:
                    assert np.array_equal(got[..., c], want[..., c], equal_nan=True), (rel, name, c)
        seen["rotors"] += act == "rotors"
        seen["diverged"] += bool(one.diverged[0])
        meta = json.loads(np.load(f)["meta_json"].tobytes())
        assert meta["sample_period"]["state"] == [0.01] * 6 + [0.1] * 6 if (exp.name, act) not in R.LYAPUNOV_FILES \
            else meta["sample_period"]["state"][8] == 0.01
    assert seen["rotors"] and seen["diverged"] and seen["differs"] > len(files)
    sizes = [sum(f.stat().st_size for f in (tmp_path / d).rglob("*.npz")) for d in ("paper", "one_rate", "full")]
    assert sizes[0] < 0.8 * sizes[1] < 0.7 * 0.8 * sizes[2]


def test_the_columns_read_at_the_full_rate_are_those_the_report_reads():
    """runner.read_columns: the figures' and V(t)'s exact columns, the attitude and commanded
    roll and pitch (max tilt), the applied wrench (the page); the commanded wrench where it is
    the applied one (ideal actuators) or a diverged run's peaks are read from it."""
    from quadlaw_experiments import definitions as D
    from quadlaw_experiments import runner as R

    ideal = R.read_columns("fig4_step_x_0.5m", "ideal", False)
    assert ideal == {"state": (0, 1, 2, 3, 4, 5), "reference": (0, 5, 10), "attitude_cmd": (0, 1),
                     "wrench_applied": (0, 1, 2, 3), "wrench_cmd": (0, 1, 2, 3)}
    rotors = R.read_columns("fig4_step_x_0.5m", "rotors", False)
    assert "wrench_cmd" not in rotors and R.read_columns("fig4_step_x_0.5m", "rotors", True)["wrench_cmd"] == (0, 1, 2, 3)
    lyap = R.read_columns(D.FIG7_MAIN, "ideal", False)
    assert lyap["state"] == (0, 1, 2, 3, 4, 5, 8) and lyap["reference"] == (0, 5, 10, 11)
    dec = R.decimation("fig4_step_x_0.5m", "rotors", False)
    assert dec.every == 10 and dec.columns["state"] == (6, 7, 8, 9, 10, 11) and dec.columns["wrench_cmd"] == (0, 1, 2, 3)
    assert dec.columns["rotor_speed"] == (0, 1, 2, 3) and dec.columns["attitude_cmd"] == (2,)


def test_the_exact_columns_of_data_are_those_the_figures_and_lyapunov_read():
    """runner's exact columns: the positions and reference positions everywhere (figure_lines
    reads state[..., 0:3] and reference_of(0)[:, 0:3, 0]), z velocity and dz/dt added exactly in
    the files lyapunov_series reads (its CASES, ideal actuators)."""
    from quadlaw_experiments import definitions as D
    from quadlaw_experiments import lyapunov as LY
    from quadlaw_experiments import runner as R

    assert R.LYAPUNOV_FILES == {(e, "ideal") for e, _ in LY.CASES}
    assert R.exact_columns(D.FIG8_MAIN, "ideal") == R.LYAPUNOV_COLUMNS
    assert R.exact_columns(D.FIG8_MAIN, "rotors") == R.exact_columns("fig4_step_x_0.5m", "ideal") == R.EXACT_COLUMNS
    assert R.EXACT_COLUMNS == {"state": (0, 1, 2), "reference": (0, 5, 10)}
    assert set(R.LYAPUNOV_COLUMNS["state"]) - set(R.EXACT_COLUMNS["state"]) == {8}  # vz
    assert set(R.LYAPUNOV_COLUMNS["reference"]) - set(R.EXACT_COLUMNS["reference"]) == {11}  # z output, d/dt


def test_a_3d_trail_is_within_its_stated_bound_of_the_full_path(paper):
    """The 3-D view's trail, decoded from its integer steps: every logged position within
    1.125 x TRAIL_TOLERANCE of the scene of the line drawn, in each coordinate."""
    from quadlaw.report.flight import _extent
    from quadlaw.report.html import QUANTUM, TRAIL_TOLERANCE, _flight_figure, trace_values

    r = quadlaw.simulate(paper, "fl-pd", "circle", duration=3.0)
    fig = _flight_figure([{"result": r, "vehicle": 0, "label": "pd", "color": "#000", "dash": "solid"}], 400, 10)
    trail = next(tr for tr in fig["data"] if tr["name"] == "pd trail")
    drawn = np.stack([trace_values(trail[k]) for k in "xyz"], axis=1)
    p = r.state[0, :, 0:3]
    extent = _extent(p, r.reference_of(0)[:, 0:3, 0])
    tol = TRAIL_TOLERANCE * extent
    idx = bounded_indices(r.t, p, tol)
    assert drawn.shape == (idx.size, 3) and idx.size < r.t.size / 4
    assert np.all(np.abs(drawn - p[idx]) <= QUANTUM / 2 * tol * (1 + 1e-9))
    for c in range(3):
        line = np.interp(r.t, r.t[idx], drawn[:, c])
        assert np.max(np.abs(line - p[:, c])) <= (1 + QUANTUM / 2) * tol * (1 + 1e-9)
