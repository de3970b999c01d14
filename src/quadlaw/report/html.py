"""``report.html``: one self-contained, interactive page of simulation results.

:func:`write_html_report` takes results and tables and writes one HTML file that opens without
a network: plotly.js is embedded once (gzipped, unpacked by the browser), each figure is
gzipped JSON in the page, unpacked when it is drawn (:func:`read_figures` reads them back). It shows

* the tables given (claims, metrics, ...), large ones folded;
* a 3-D view of the flights of each group, selectable, with each vehicle's arms and thrust
  vector scrubbed along a time slider with a play button, its trail and the reference;
* per group, every signal against time (position and reference, error, attitude, thrust,
  torques), one colour per controller; click a legend entry to hide or show a flight, drag to
  zoom, hover for values.

Every signal trace is decimated with an error bound (:func:`quadlaw.report.decimate.decimate`):
the line through its points is within 1/1000 of the signal's range of every sample of the full
series, each trace's smallest and largest sample kept (peaks at full height); a trace that would
need more than ``max_points`` points at that bound gets a larger one, and a chattering band its
envelope (per bucket of time the smallest and largest sample). A decimated trace's values are
then rounded to a quarter of that bound (stored as integer steps, which gzip packs to about a
third of float32's bytes; its sample times as sample numbers), so the drawn line is within 1.125
times the decimation's bound of every sample. Each trace's bound is in its hover text and its
``meta.tolerance``. The 3-D trails keep 1/1000 of the scene's extent in each coordinate (evenly strided if that
needs more than ``max_points``), rounded to integer steps of at most 1/4000 of it (so within
1.125/1000). The full series are one click
away: the page links the result files it was drawn from when it is told them (``links``). With
many traces, fewer points each, so that the page stays small (``point_budget`` points in all,
but never fewer than 400 per trace).
A page that would still exceed 19 MB is rebuilt with proportionally fewer points per trace
(at least 100), fewer slider steps and a looser bound (at most 1/100 of the range), so it stays
under 20 MB.

The command line writes it for ``quadlaw run`` and ``quadlaw paper``; any other command can
call :func:`write_html_report` with its own results and tables.
"""

from __future__ import annotations

import base64
import functools
import html
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .. import units
from ..errors import ParameterError
from .colors import CONTROLLER_COLORS, REFERENCE_COLOR, controller_color
from .decimate import MAX_REL_TOLERANCE, REL_TOLERANCE, bounded_indices, decimate
from .files import write_text_atomic
from .flight import _extent, downsample_indices, envelope_indices, flight_of
from .tables import format_cell

if TYPE_CHECKING:
    from ..sim.result import SimResult

__all__ = ["ResultFiles", "load_results", "read_figures", "result_files", "trace_values", "write_html_report"]

MAX_POINTS = 2000
POINT_BUDGET = 800_000
MIN_POINTS = 400
MAX_PAGE_BYTES = 19_000_000  # a page over this is rebuilt with fewer points (the limit is 20 MB)
MIN_SHRUNK_POINTS = 100
FRAMES = 120
FRAME_BUDGET = 15_000  # flights x slider steps per page; more flights get fewer steps (>= 60)
MAX_VEHICLES = 10  # per result; a larger batch shows its first ten
TRAIL_TOLERANCE = 1e-3  # of the 3-D scene's extent: a 3-D trail's bound (each coordinate)
_FOLD_ROWS = 15

_SIGNAL_PANELS = (  # (signal, panel names, unit), one row each, in reading order
    ("position", ("x", "y", "z"), "m"),
    ("error", ("x - x_ref", "y - y_ref", "z - z_ref"), "m"),
    ("attitude", ("phi (roll)", "theta (pitch)", "psi (yaw)"), "deg"),
    ("thrust", ("thrust T",), "N"),
    ("torque", ("tau_phi", "tau_theta", "tau_psi"), "N m"),
)


# -- inputs ---------------------------------------------------------------------------------------
class ResultFiles(Mapping):
    """The saved results under a directory by group, each group read when it is asked for and
    not kept (``{folder: {label: result}}`` as :func:`load_results` gives, in the memory of
    one group): a page of a few hundred full-rate flights never holds them all at once."""

    def __init__(self, files: Mapping[str, Mapping[str, Path]]) -> None:
        self.files = {g: dict(f) for g, f in files.items()}

    def __getitem__(self, group: str) -> dict[str, SimResult]:
        from ..sim.result import SimResult

        return {label: SimResult.load(f) for label, f in self.files[group].items()}

    def __iter__(self):
        return iter(self.files)

    def __len__(self) -> int:
        return len(self.files)

    def ordered(self, names: Sequence[str]) -> ResultFiles:
        """The same files with the groups in the order of ``names`` (the others after them)."""
        rank = {n: k for k, n in enumerate(names)}
        return ResultFiles(dict(sorted(self.files.items(), key=lambda kv: rank.get(kv[0], len(rank)))))

    def vehicles(self, group: str) -> int:
        """Vehicles drawn of the group (read from each file's small final-state array)."""
        n = 0
        for f in self.files[group].values():
            with np.load(f, allow_pickle=False) as z:
                n += min(int(z["final_state"].shape[0]), MAX_VEHICLES) if "state" in z.files else 0
        return n


def result_files(directory: str | Path) -> ResultFiles:
    """Every saved result (``*.npz``, :meth:`SimResult.save`) under ``directory`` by group, read
    on demand (:class:`ResultFiles`); the grouping of :func:`load_results`."""
    root = Path(directory)
    if not root.is_dir():
        raise ParameterError(f"directory {root} does not exist or is not a directory")
    files: dict[str, dict[str, Path]] = {}
    for f in sorted(root.rglob("*.npz")):
        if f.name.startswith("."):
            continue
        stem = f.stem
        label = stem if "__" not in stem else "{} ({})".format(*stem.split("__", 1))
        files.setdefault(f.parent.resolve().name, {})[label] = f
    return ResultFiles(files)


def load_results(directory: str | Path) -> dict[str, dict[str, SimResult]]:
    """Every saved result (``*.npz``, :meth:`SimResult.save`) under ``directory``, grouped by
    the name of the folder holding them: ``{folder: {label: result}}``. ``quadlaw run``'s ``DIR/result.npz`` is group
    ``DIR``'s name; ``quadlaw paper``'s ``data/<experiment>/<controller>__<actuators>.npz`` is
    group ``<experiment>``, label ``<controller> (<actuators>)``. :func:`result_files` gives the
    same groups read on demand."""
    files = result_files(directory)
    return {g: files[g] for g in files}


def _groups(results: Any) -> dict[str, dict[str, SimResult]]:
    from ..sim.result import SimResult

    if isinstance(results, SimResult):
        results = {"result": results}
    if not isinstance(results, Mapping) or not results:
        raise ParameterError(
            "results must be a SimResult, a non-empty mapping label -> SimResult, or group -> {label -> SimResult}, "
            f"got {type(results).__name__}"
        )
    if all(isinstance(v, SimResult) for v in results.values()):
        results = {"results": results}
    out: dict[str, dict[str, SimResult]] = {}
    for g, items in results.items():
        if not isinstance(items, Mapping) or not all(isinstance(v, SimResult) for v in items.values()):
            raise ParameterError(f"results[{g!r}] must be a mapping label -> SimResult")
        kept = {str(k): v for k, v in items.items() if v.state is not None}
        if kept:
            out[str(g)] = kept
    return out


def _flights(group: Mapping[str, SimResult]) -> list[dict[str, Any]]:
    """One entry per drawn vehicle: label, result, vehicle index, colour, dash."""
    acts = {str(r.config.get("actuators", "")) for r in group.values()}
    out = []
    for label, r in group.items():
        name = str(r.config.get("controller", label))
        # a variant of a registered controller (an ablation, a baseline variant: labelled by its
        # own name, configured as the registered one) gets its own colour and a dash-dot line
        variant = label.split(" (")[0]
        own = variant != name and variant in CONTROLLER_COLORS
        rotors = len(acts) > 1 and r.config.get("actuators") == "rotors"
        dash = "dot" if rotors else "dashdot" if own else "solid"
        for i in range(min(r.n_vehicles, MAX_VEHICLES)):
            lab = label if r.n_vehicles == 1 else f"{label}[{i}]"
            color = controller_color(variant if own else name) if i == 0 else controller_color(lab)
            out.append({"label": lab, "result": r, "vehicle": i, "color": color, "dash": dash})
    return out


# -- figures --------------------------------------------------------------------------------------
# Figures are plain plotly JSON (dicts), not plotly.graph_objects: validating thousands of traces
# costs seconds. Arrays are float32 typed arrays ({"dtype": "f4", "bdata": base64}), which
# plotly.js reads directly; the template is embedded once and set by the page's script.
def _f32(a: np.ndarray) -> dict[str, str]:
    return {"dtype": "f4", "bdata": base64.b64encode(np.ascontiguousarray(a, dtype="<f4").tobytes()).decode("ascii")}


QUANTUM = 0.25  # of a signal trace's decimation bound: the step its drawn values are rounded to


def _steps(k: Sequence[int | None], offset: float, scale: float) -> dict[str, Any]:
    """Values ``offset + scale * k`` as the differences of the integers k (None: a gap), which
    gzip packs to a third of float32's bytes; the page's script (and :func:`trace_values`)
    adds them up again."""
    out: list[int | None] = []
    last = 0
    for v in k:
        if v is None:
            out.append(None)
        else:
            out.append(v - last)
            last = v
    return {"offset": offset, "scale": scale, "d": out}


def trace_values(v: Any) -> np.ndarray:
    """The numbers of a trace's x or y as the page draws them: a list, float32 ``bdata`` or the
    integer steps of :func:`_steps` (float64, NaN for a gap)."""
    if isinstance(v, dict) and "d" in v:
        k = np.array([np.nan if d is None else d for d in v["d"]], dtype=float)
        gaps = np.isnan(k)
        k[gaps] = 0.0
        k = np.cumsum(k)
        k[gaps] = np.nan
        return v["offset"] + v["scale"] * k
    if isinstance(v, dict) and "bdata" in v:
        return np.frombuffer(base64.b64decode(v["bdata"]), dtype=np.dtype(v["dtype"]).newbyteorder("<")).astype(float)
    return np.asarray(v, dtype=float)


def _quantized(y: np.ndarray, tol: float | None) -> tuple[dict[str, Any], float | None]:
    """(the trace's y, its bound): with a decimation bound ``tol`` > 0, y rounded to steps of at
    most ``QUANTUM * tol`` from its smallest value, its largest on a step (the peaks keep their
    height), which adds half a step to the bound; else float32 and ``tol`` as is."""
    finite = np.isfinite(y)
    if tol is None or not tol > 0 or not finite.any():
        return _f32(y), tol
    lo, hi = float(np.min(y[finite])), float(np.max(y[finite]))
    step = (hi - lo) / math.ceil((hi - lo) / (QUANTUM * tol)) if hi > lo else QUANTUM * tol  # hi on a step
    k = np.round((np.where(finite, y, lo) - lo) / step).astype(np.int64)
    ints = [int(v) if f else None for v, f in zip(k.tolist(), finite.tolist())]
    return _steps(ints, lo, step), tol * (1.0 + QUANTUM / 2.0)


def _time_axis(t: np.ndarray, idx: np.ndarray) -> dict[str, Any]:
    """x of a trace: x0/dx where the drawn samples are evenly spaced, the sample numbers (as
    integer steps) where the log is evenly spaced, else float32 times."""
    ts = t[idx]
    if ts.size > 2:
        d = np.diff(ts)
        if np.allclose(d, d[0], rtol=1e-6, atol=1e-9):
            return {"x0": float(ts[0]), "dx": float(d[0])}
        dt = (float(t[-1]) - float(t[0])) / (t.size - 1)
        if dt > 0 and np.allclose(t, t[0] + dt * np.arange(t.size), rtol=0, atol=1e-9 * max(1.0, abs(float(t[-1])))):
            return {"x": _steps([int(i) for i in idx], float(t[0]), dt)}
    return {"x": _f32(ts)}


def _signals(r: SimResult, i: int) -> dict[str, list[np.ndarray]]:
    x = r.state[i]
    app = r.wrench_applied if r.wrench_applied is not None else r.wrench_cmd
    out = {
        "position": [x[:, a] for a in range(3)],
        "error": [c for c in r.position_error(i).T],
        "attitude": [np.degrees(x[:, 3 + a]) for a in range(3)],
    }
    if app is not None:
        out["thrust"] = [app[i, :, 0]]
        out["torque"] = [app[i, :, c] for c in (1, 2, 3)]
    return out


@functools.lru_cache(maxsize=1)
def _signal_layout() -> str:
    from plotly.subplots import make_subplots

    rows = len(_SIGNAL_PANELS)
    specs = [[{"colspan": 3}, None, None] if len(p[1]) == 1 else [{}, {}, {}] for p in _SIGNAL_PANELS]
    titles = [f"{name} ({p[2]})" for p in _SIGNAL_PANELS for name in p[1]]
    fig = make_subplots(rows=rows, cols=3, specs=specs, subplot_titles=titles, shared_xaxes=True,
                        vertical_spacing=0.06, horizontal_spacing=0.06)
    for col in range(1, 4):
        fig.update_xaxes(title_text="t (s)", row=rows, col=col)
    fig.update_annotations(font_size=12)
    fig.update_layout(
        height=260 * rows, margin={"l": 50, "r": 20, "t": 40, "b": 40}, hovermode="x unified",
        legend={"orientation": "h", "y": 1.02, "yanchor": "bottom", "x": 0}, font={"size": 11},
    )
    return json.dumps(fig.layout.to_plotly_json())


def _axes(panel: int) -> dict[str, str]:
    """Axes of panel ``panel`` (reading order; make_subplots numbers them so)."""
    n = "" if panel == 0 else str(panel + 1)
    return {"xaxis": f"x{n}", "yaxis": f"y{n}"}


def _decimated(t: np.ndarray, y: np.ndarray, points: int, rel: float = REL_TOLERANCE) -> tuple[np.ndarray, float | None]:
    """(indices, tolerance) of one signal trace: error-bounded (quadlaw.report.decimate), or by
    its envelope, with no bound stated, for a time axis that is not strictly increasing."""
    try:
        d = decimate(t, y, points, rel)
    except ParameterError:
        return envelope_indices(y, points), None
    return d.indices, d.tolerance


def _within(tol: float | None, unit: str) -> str:
    """The hover text's bound of the drawn line: nothing when every sample is drawn."""
    if tol is None:
        return " (decimated by its envelope)"
    return "" if tol == 0 else f" (line within {tol:.2g} {unit} of the full series)"


def _signal_figure(flights: list[dict[str, Any]], points: int, rel: float = REL_TOLERANCE) -> dict[str, Any]:
    data: list[dict[str, Any]] = []
    refs_drawn: list[np.ndarray] = []
    for f in flights:
        r, i = f["result"], f["vehicle"]
        sig = _signals(r, i)
        panel = 0
        label = html.escape(f["label"])
        for key, names, unit in _SIGNAL_PANELS:
            for name, y in zip(names, sig.get(key, [])):
                idx, tol = _decimated(r.t, y, points, rel)
                values, tol = _quantized(y[idx], tol)
                data.append({
                    "type": "scatter", "mode": "lines", "y": values, **_time_axis(r.t, idx), **_axes(panel),
                    "name": f["label"], "legendgroup": f["label"], "showlegend": panel == 0,
                    "line": {"color": f["color"], "width": 1.3, "dash": f["dash"]}, "meta": {"tolerance": tol},
                    "hovertemplate": f"{label}: %{{y:.4g}} {unit}{_within(tol, unit)}<extra></extra>",
                })
                panel += 1
        if r.reference is not None:
            ref = r.reference_of(i)[:, 0:3, 0]
            if not any(q.shape == ref.shape and np.allclose(q, ref, equal_nan=True) for q in refs_drawn):
                for col in range(3):
                    idx, tol = _decimated(r.t, ref[:, col], points, rel)
                    values, tol = _quantized(ref[idx, col], tol)
                    data.append({
                        "type": "scatter", "mode": "lines", "y": values, **_time_axis(r.t, idx),
                        **_axes(col),
                        "name": "reference", "legendgroup": "reference", "showlegend": not refs_drawn and col == 0,
                        "line": {"color": REFERENCE_COLOR, "width": 1.0, "dash": "dash"}, "meta": {"tolerance": tol},
                        "hovertemplate": f"reference: %{{y:.4g}} m{_within(tol, 'm')}<extra></extra>",
                    })
                refs_drawn.append(ref)
    return {"data": data, "layout": json.loads(_signal_layout())}


def _rounded(a: np.ndarray, digits: int = 3) -> list:
    """A short JSON list (mm resolution by default; NaN -> null, a gap in a line)."""
    return [None if not math.isfinite(v) else round(float(v), digits) for v in np.ravel(a)]


def _xyz(points: np.ndarray, f32: bool = False, digits: int = 3) -> dict[str, Any]:
    if f32:
        return {k: _f32(points[:, c]) for c, k in enumerate("xyz")}
    return {k: _rounded(points[:, c], digits) for c, k in enumerate("xyz")}


def _trail_xyz(points: np.ndarray, extent: float) -> dict[str, Any]:
    """A 3-D trail's x, y, z as integer steps of at most ``QUANTUM * TRAIL_TOLERANCE`` of the
    scene (the trail within 1.125 x ``TRAIL_TOLERANCE`` of the scene of every sample)."""
    return {k: _quantized(points[:, c], TRAIL_TOLERANCE * extent)[0] for c, k in enumerate("xyz")}


def _flight_figure(flights: list[dict[str, Any]], points: int, n_frames: int) -> dict[str, Any]:
    fl = [(f, flight_of(f["result"], f["vehicle"])) for f in flights]
    extent = _extent(*[g.position for _, g in fl], *[g.reference for _, g in fl if g.reference is not None])
    fl = [(f, flight_of(f["result"], f["vehicle"], extent=extent)) for f, _ in fl]
    data: list[dict[str, Any]] = []
    ref = next((g for _, g in fl if g.reference is not None), None)
    line3d = {"type": "scatter3d", "mode": "lines", "hoverinfo": "skip"}
    def trail(t: np.ndarray, xyz: np.ndarray) -> np.ndarray:  # within 1/1000 of the scene, else strided
        try:
            idx = bounded_indices(t, xyz, TRAIL_TOLERANCE * extent)
        except ParameterError:  # a time axis that is not strictly increasing
            idx = None
        return idx if idx is not None and idx.size <= points else downsample_indices(len(t), points)

    if ref is not None:
        idx = trail(ref.t, ref.reference)
        data.append({**line3d, **_trail_xyz(ref.reference[idx], extent), "name": "reference",
                     "line": {"color": REFERENCE_COLOR, "width": 3, "dash": "dash"}})
    for f, g in fl:
        idx = trail(g.t, g.position)
        data.append({**line3d, **_trail_xyz(g.position[idx], extent), "name": f"{f['label']} trail",
                     "legendgroup": f["label"], "showlegend": False, "opacity": 0.45,
                     "line": {"color": f["color"], "width": 3, "dash": f["dash"]}})  # rotors dotted, variants dash-dot
    t_end = max(float(g.t[-1]) for _, g in fl)
    times = np.linspace(0.0, t_end, max(2, n_frames))

    def at(g, t: float) -> int:
        return int(min(np.searchsorted(g.t, t - 1e-9), len(g.t) - 1))

    # frames hold only the moving traces' coordinates, to 1/1000 of the scene (no type: the
    # traces keep theirs), which keeps a page of many flights small
    digits = int(np.clip(3 - np.floor(np.log10(max(extent, 1e-3))), 2, 4))

    def moving(k: int) -> list[dict[str, Any]]:
        out = []
        for _f, g in fl:
            s = at(g, times[k])
            c, h = g.position[s], g.rotors[s]
            out.append(_xyz(np.array([h[0], c, h[2], [np.nan] * 3, h[1], c, h[3]]), digits=digits))  # the arms
            out.append(_xyz(np.array([c, g.thrust_tip[s]]), digits=digits))
        if ref is not None:
            out.append(_xyz(ref.reference[at(ref, times[k])][None, :], digits=digits))
        return out

    first_moving = len(data)
    start = moving(0)
    for j, (f, _g) in enumerate(fl):
        data.append({"type": "scatter3d", "mode": "lines+markers", **start[2 * j], "name": f["label"],
                     "legendgroup": f["label"], "line": {"color": f["color"], "width": 7 if f["dash"] == "solid" else 4},
                     "marker": {"size": 3, "color": f["color"]}, "hoverinfo": "name"})
        data.append({**line3d, **start[2 * j + 1], "name": f"{f['label']} thrust", "legendgroup": f["label"],
                     "showlegend": False, "line": {"color": f["color"], "width": 4, "dash": "dot"}})
    if ref is not None:
        data.append({"type": "scatter3d", "mode": "markers", **start[-1], "name": "reference now",
                     "marker": {"size": 4, "color": REFERENCE_COLOR, "symbol": "diamond"}, "hoverinfo": "skip"})
    moving_ix = list(range(first_moving, len(data)))
    frames = [{"name": f"{k}", "data": moving(k), "traces": moving_ix} for k in range(len(times))]
    every = np.concatenate([g.position for _, g in fl] + ([ref.reference] if ref is not None else []))
    with np.errstate(invalid="ignore"):
        lo, hi = np.nan_to_num(np.nanmin(every, axis=0)), np.nan_to_num(np.nanmax(every, axis=0))
    centre = (lo + hi) / 2
    half = float(np.max(hi - lo)) / 2 + 2.5 * max(g.arm_drawn for _, g in fl)
    scene_axes = {f"{a}axis": {"range": [float(centre[k] - half), float(centre[k] + half)], "title": {"text": f"{a} (m)"}}
                  for k, a in enumerate("xyz")}
    go_frame = {"frame": {"duration": 0, "redraw": True}, "mode": "immediate", "transition": {"duration": 0}}
    steps = [{"method": "animate", "label": f"{t:.2f}", "args": [[f"{k}"], go_frame]} for k, t in enumerate(times)]
    play = {"frame": {"duration": 60, "redraw": True}, "fromcurrent": True, "transition": {"duration": 0}}
    g0 = fl[0][1]
    scale = g0.arm_drawn / g0.arm_length
    layout = {
        "height": 620, "margin": {"l": 0, "r": 0, "t": 30, "b": 0},
        "scene": {**scene_axes, "aspectmode": "cube"}, "legend": {"x": 0, "y": 1},
        "title": {"text": (f"arms drawn {scale:.3g}x their length, thrust vector 1.5 arms at hover"
                           if scale > 1.01 else "arms to scale, thrust vector 1.5 arms at hover"),
                  "font": {"size": 11}, "x": 0.5},
        "updatemenus": [{"type": "buttons", "direction": "left", "x": 0.0, "y": 0.0, "xanchor": "left",
                         "yanchor": "top", "pad": {"t": 40, "r": 10}, "showactive": False,
                         "buttons": [{"label": "Play", "method": "animate", "args": [None, play]},
                                     {"label": "Pause", "method": "animate", "args": [[None], go_frame]}]}],
        "sliders": [{"active": 0, "x": 0.12, "len": 0.88, "y": 0.0, "yanchor": "top", "pad": {"t": 30},
                     "currentvalue": {"prefix": "t = ", "suffix": " s", "font": {"size": 13}},
                     "font": {"color": "rgba(0,0,0,0)"}, "tickcolor": "rgba(0,0,0,0)", "ticklen": 0, "steps": steps}],
    }
    return {"data": data, "layout": layout, "frames": frames, "quadlaw": {"moving": moving_ix}}


# -- tables ---------------------------------------------------------------------------------------
_VERDICTS = {"supported": "ok", "not supported": "bad", "mixed": "mixed", "contradicted": "bad"}


def _rows(table: Any) -> tuple[list[str], list[list[Any]]]:
    if hasattr(table, "to_dict") and hasattr(table, "columns"):  # a pandas DataFrame
        cols = [str(c) for c in table.columns]
        return cols, [list(r) for r in table.itertuples(index=False, name=None)]
    if isinstance(table, Sequence) and not isinstance(table, str) and all(isinstance(r, Mapping) for r in table):
        cols: list[str] = []
        for r in table:
            cols += [str(k) for k in r if str(k) not in cols]
        return cols, [[r.get(c) for c in cols] for r in table]
    raise ParameterError(f"a table must be a pandas DataFrame or a sequence of mappings, got {type(table).__name__}")


def _cell(v: Any) -> str:
    text = format_cell(v).replace("\\|", "|")
    cls = _VERDICTS.get(text.strip("*").lower())
    text = html.escape(text.strip("*") if cls else text)
    num = isinstance(v, (int, float, np.number)) and not isinstance(v, bool)
    attrs = (f' class="verdict {cls}"' if cls else "") or (' class="num"' if num else "")
    return f"<td{attrs}>{text}</td>"


def _header(table: Any, col: str) -> str:
    """A column's header with its unit: the frame's ``attrs["units"]``, else a metric's
    (quadlaw.units); a column name that already states a unit is left as it is."""
    given = getattr(table, "attrs", {}).get("units", {}) if hasattr(table, "attrs") else {}
    unit = given.get(col, units.METRICS.get(col))
    if "[" in col or "(" in col:
        return col
    return units.label(col, unit)


def _table_html(title: str, table: Any) -> str:
    cols, rows = _rows(table)
    head = "".join(f"<th>{html.escape(_header(table, c))}</th>" for c in cols)
    body = "\n".join("<tr>" + "".join(_cell(v) for v in r) + "</tr>" for r in rows)
    tab = f'<div class="table"><table><thead><tr>{head}</tr></thead><tbody>\n{body}\n</tbody></table></div>'
    h = f"{html.escape(title)} ({len(rows)} rows)"
    if len(rows) > _FOLD_ROWS:
        return f"<details><summary><h2>{h}</h2></summary>{tab}</details>"
    return f"<h2>{html.escape(title)}</h2>{tab}"


# -- the page -------------------------------------------------------------------------------------
_CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;margin:0 auto;max-width:1280px;padding:0 16px 40px;color:#222}
h1{font-size:1.5em;margin:18px 0 4px}h2{font-size:1.15em;margin:22px 0 6px;display:inline-block}
p.meta{color:#555;margin:2px 0 12px}summary{cursor:pointer}summary h2{margin:14px 0 4px}
summary h3{display:inline-block;margin:10px 0 4px}p.toc{line-height:1.7}p.warn{color:#a00;font-weight:bold}
.table{overflow:auto;max-height:520px;border:1px solid #ddd}
table{border-collapse:collapse;font-size:12.5px;width:100%}th,td{padding:3px 7px;border-bottom:1px solid #eee;text-align:left;vertical-align:top}
th{position:sticky;top:0;background:#f4f4f4}td.num{text-align:right;font-variant-numeric:tabular-nums}
td.verdict{font-weight:600}td.ok{color:#1a7f37}td.bad{color:#c62828}td.mixed{color:#b26a00}
.plot{border:1px solid #e4e4e4;margin:6px 0 18px}label{font-weight:600}select{font-size:1em;margin-left:6px}
ul.notes{color:#555}
"""

# plotly.js travels gzipped and base64-encoded (4.8 MB -> 2.0 MB); the page unpacks it with the
# browser's DecompressionStream (Chrome 80, Firefox 113, Safari 16.4) before it draws.
_LOADER = """
(function(){
  function start(){%(page)s}
  if(window.Plotly){start();return;}
  var box=document.getElementById('plotly-gz');
  if(!('DecompressionStream' in window)){
    var p=document.createElement('p');p.className='warn';
    p.textContent='This browser cannot unpack the embedded plotly.js (it needs DecompressionStream: '+
      'Chrome 80, Firefox 113 or Safari 16.4 and later); the tables above are complete.';
    document.body.insertBefore(p,document.body.firstChild);return;
  }
  var b=atob(box.textContent.trim()),u=new Uint8Array(b.length);
  for(var i=0;i<b.length;i++)u[i]=b.charCodeAt(i);
  new Response(new Blob([u]).stream().pipeThrough(new DecompressionStream('gzip'))).text().then(function(src){
    var e=document.createElement('script');e.text=src;document.head.appendChild(e);start();
  });
})();
"""


@functools.lru_cache(maxsize=1)
def _plotly_gz() -> str:
    """plotly.js, gzipped and base64-encoded (about 2 MB; once per process)."""
    import gzip

    from plotly.offline import get_plotlyjs

    return base64.b64encode(gzip.compress(get_plotlyjs().encode(), 6, mtime=0)).decode("ascii")


_JS = """
(function(){
  var cfg={responsive:true,displaylogo:false};
  function fig(id){return JSON.parse(document.getElementById(id).textContent);}
  function unpack(id){  // a figure of gzipped, base64-encoded JSON (a promise)
    var b=atob(document.getElementById(id).textContent.trim()),u=new Uint8Array(b.length);
    for(var i=0;i<b.length;i++)u[i]=b.charCodeAt(i);
    return new Response(new Blob([u]).stream().pipeThrough(new DecompressionStream('gzip'))).text().then(JSON.parse);
  }
  function steps(v){  // offset + scale * (running sum of d): a trace's rounded values (null: a gap)
    if(!v||!v.d)return v;
    var out=new Array(v.d.length),k=0;
    for(var i=0;i<v.d.length;i++){var d=v.d[i];if(d===null){out[i]=null;continue;}k+=d;out[i]=v.offset+v.scale*k;}
    return out;
  }
  var T=fig('plotly-template');
  var flight=document.getElementById('flight'), pick=document.getElementById('flight-group');
  var R=window.quadlawReport={plots:%(plots)d,groups:%(groups)s,moving:[],ready:false,rendered:0};
  function draw(div){  // a signal figure, once, when it comes near the screen
    if(div.dataset.drawn)return div._done;
    div.dataset.drawn='1';
    div._done=unpack(div.dataset.figure).then(function(f){f.layout.template=T;
      f.data.forEach(function(tr){tr.x=steps(tr.x);tr.y=steps(tr.y);});
      return Plotly.newPlot(div,f.data,f.layout,cfg);}).then(function(){R.rendered++;});
    return div._done;
  }
  var lazy=[].slice.call(document.querySelectorAll('div.plot[data-figure]'));
  R.renderAll=function(){return Promise.all(lazy.map(draw));};
  if('IntersectionObserver' in window){
    var io=new IntersectionObserver(function(es){es.forEach(function(e){
      if(e.isIntersecting){io.unobserve(e.target);draw(e.target);}});},{rootMargin:'800px'});
    lazy.forEach(function(d){io.observe(d);});
  } else R.renderAll();
  var wanted=null;
  function show(id){
    wanted=id;
    return unpack(id).then(function(f){
      if(wanted!==id)return;  // another group was picked meanwhile
      f.layout.template=T;
      R.moving=f.quadlaw.moving;
      f.data.forEach(function(tr){tr.x=steps(tr.x);tr.y=steps(tr.y);tr.z=steps(tr.z);});  // the trails
      Plotly.purge(flight);
      return Plotly.newPlot(flight,{data:f.data,layout:f.layout,frames:f.frames,config:cfg});
    });
  }
  var first=flight?show(pick?pick.value:flight.dataset.first).then(function(){R.rendered++;}):Promise.resolve();
  if(pick)pick.addEventListener('change',function(){show(pick.value);});
  [].slice.call(document.querySelectorAll('details.group')).forEach(function(d){
    d.addEventListener('toggle',function(){  // drawn while closed: fit it to its width now
      var div=d.querySelector('div.plot');if(d.open&&div&&div.dataset.drawn)div._done.then(function(){Plotly.Plots.resize(div);});});
  });
  function openHash(){var d=location.hash&&document.getElementById(location.hash.slice(1));
    if(d&&d.tagName==='DETAILS')d.open=true;}
  window.addEventListener('hashchange',openHash);openHash();
  first.then(function(){R.ready=true;});
})();
"""


def _json(obj: Any) -> str:
    return json.dumps(obj, allow_nan=False, separators=(",", ":")).replace("</", "<\\/")


def _packed(element_id: str, figure: dict[str, Any]) -> str:
    """A figure as a script element of gzipped, base64-encoded JSON (a quarter to a half of the
    bytes: the keys, styles and hover texts repeat); the page's script unpacks it when it draws."""
    import gzip

    raw = json.dumps(figure, allow_nan=False, separators=(",", ":")).encode()
    return (f'<script type="application/gzip" id="{element_id}">'
            f'{base64.b64encode(gzip.compress(raw, 6, mtime=0)).decode("ascii")}</script>')


def read_figures(page: str) -> dict[str, dict[str, Any]]:
    """Every figure of a page that :func:`write_html_report` wrote, by element id (``fl-<k>``: a
    group's 3-D view, ``sg-<k>``: its signals, ``plotly-template``), as plotly JSON."""
    import gzip
    import re

    out: dict[str, dict[str, Any]] = {}
    for kind, key, body in re.findall(r'<script type="application/(json|gzip)" id="([^"]+)">(.*?)</script>', page, re.DOTALL):
        text = gzip.decompress(base64.b64decode(body)).decode() if kind == "gzip" else body.replace("<\\/", "</")
        out[key] = json.loads(text)
    return out


def write_html_report(
    path: str | Path,
    results: Any,
    tables: Mapping[str, Any] | None = None,
    *,
    title: str = "quadlaw results",
    intro: str = "",
    notes: Sequence[str] = (),
    links: Mapping[str, str] | None = None,
    max_points: int = MAX_POINTS,
    point_budget: int = POINT_BUDGET,
    frames: int = FRAMES,
) -> Path:
    """Write ``report.html`` (see the module doc); returns its path.

    results : a SimResult, a mapping label -> SimResult (one group), or group -> {label ->
        SimResult} (e.g. :func:`load_results`), or :func:`result_files` (each group read
        while its figures are built, so that one group is in memory at a time). Results without time series (``save_every=0``)
        are left out of the plots. The legend label is the mapping key; the colour is the
        controller's (``config["controller"]``); rotor-actuator runs are dotted beside ideal ones.
    tables : title -> pandas DataFrame or sequence of mappings, shown in order above the
        plots (a table of more than 15 rows is folded). Cells reading supported / not
        supported / mixed are coloured.
    title, intro, notes : the page's heading, a paragraph under it and a bullet list.
    links : text -> address (relative to the page) of files to link under the heading: the
        full-rate result files the decimated traces come from, the rules, a report.
    max_points : at most this many points per trace (>= 2); point_budget : about this many
        points per page in all. frames : time steps of the 3-D slider (a page of more than
        15 000 / frames flights gets fewer, at least 60).
    """
    from importlib.metadata import version

    if isinstance(max_points, bool) or not isinstance(max_points, int) or max_points < 2:
        raise ParameterError(f"max_points must be an int >= 2, got {max_points!r}")
    if isinstance(frames, bool) or not isinstance(frames, int) or frames < 2:
        raise ParameterError(f"frames must be an int >= 2, got {frames!r}")
    tables = dict(tables or {})
    if isinstance(results, ResultFiles):  # read group by group while the page is built
        groups: Mapping[str, Any] = results
        counts = {g: results.vehicles(g) for g in results}
        groups = ResultFiles({g: results.files[g] for g in results if counts[g]})

        def flights_of(g: str) -> list[dict[str, Any]]:
            return _flights({k: v for k, v in results[g].items() if v.state is not None})
    else:
        groups = _groups(results)
        kept = {g: _flights(items) for g, items in groups.items()}
        counts = {g: len(f) for g, f in kept.items()}

        def flights_of(g: str) -> list[dict[str, Any]]:
            return kept[g]
    n_traces = sum(13 * c for c in counts.values()) or 1
    points = int(min(max_points, max(min(MIN_POINTS, max_points), point_budget // n_traces)))
    n_flights = sum(counts.values())
    steps = frames if n_flights * frames <= FRAME_BUDGET else max(min(60, frames), FRAME_BUDGET // n_flights)

    def build(points: int, steps: int, rel: float = REL_TOLERANCE) -> str:
        parts: list[str] = []
        scripts: list[str] = []
        parts.append(f"<h1>{html.escape(title)}</h1>")
        parts.append(
            f'<p class="meta">{n_flights} flight(s) in {len(groups)} group(s); each signal line within {rel * (1 + QUANTUM / 2) * 100:.2g} % of '
            f"its range of the full series (at most {points} points per trace; a trace's bound is in its hover "
            f"text); quadlaw {html.escape(version('quadlaw'))}, plotly.js embedded, compressed (works offline).</p>"
        )
        if links:
            parts.append('<p class="links">' + " &middot; ".join(
                f'<a href="{html.escape(href, quote=True)}">{html.escape(text)}</a>' for text, href in links.items())
                + "</p>")
        if intro:
            parts.append(f"<p>{html.escape(intro)}</p>")
        if notes:
            parts.append('<ul class="notes">' + "".join(f"<li>{html.escape(n)}</li>" for n in notes) + "</ul>")
        for name, table in tables.items():
            parts.append(_table_html(name, table))
        plots = 0
        if groups:
            names = list(groups)
            parts.append("<h2>Flight in 3-D</h2>")
            if len(names) > 1:
                opts = "".join(f'<option value="fl-{k}">{html.escape(g)}</option>' for k, g in enumerate(names))
                parts.append(f'<p><label for="flight-group">flights of</label><select id="flight-group">{opts}</select></p>')
            parts.append('<div id="flight" class="plot" data-first="fl-0"></div>')
            plots += 1
            signals = []
            for k, g in enumerate(names):  # one group's results in memory at a time
                fl = flights_of(g)
                scripts.append(_packed(f"fl-{k}", _flight_figure(fl, points, steps)))
                signals.append(_packed(f"sg-{k}", _signal_figure(fl, points, rel)))
                del fl
            parts.append("<h2>Signals</h2>")
            if len(names) > 1:  # a contents line: each group one click away
                parts.append('<p class="toc">' + " &middot; ".join(
                    f'<a href="#group-{k}">{html.escape(g)}</a>' for k, g in enumerate(names)) + "</p>")
            for k, g in enumerate(names):  # groups in the order given, the first one open
                parts.append(f'<details class="group" id="group-{k}"{" open" if k == 0 else ""}>'
                             f"<summary><h3>{html.escape(g)}</h3></summary>")
                parts.append(f'<div class="plot signals" id="sig-{k}" data-figure="sg-{k}"></div></details>')
                plots += 1
            scripts.extend(signals)
        import plotly.io as pio

        scripts.append(f'<script type="application/json" id="plotly-template">{_json(pio.templates["plotly_white"].to_plotly_json())}</script>')
        js = _LOADER % {"page": _JS % {"plots": plots, "groups": json.dumps(list(groups))}}
        page = "\n".join([
            "<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
            f"<title>{html.escape(title)}</title>",
            '<meta name="viewport" content="width=device-width, initial-scale=1">',
            f"<style>{_CSS}</style>",
            "</head><body>", *parts, *scripts,
            f'<script type="application/octet-stream" id="plotly-gz">{_plotly_gz()}</script>',
            f"<script>{js}</script>", "</body></html>",
        ])
        return page

    rel = REL_TOLERANCE
    page = build(points, steps, rel)
    loosest = MAX_REL_TOLERANCE / 2
    for _ in range(6):  # over the size limit: fewer points per trace and slider steps, pro rata,
        size = len(page.encode())  # and a looser bound (at most 1/100 of the range)
        if size <= MAX_PAGE_BYTES or (points <= MIN_SHRUNK_POINTS and steps <= 30 and rel >= loosest):
            break
        fixed = len(_plotly_gz()) + 200_000  # plotly.js, the tables and the page's script
        ratio = float(np.clip(0.95 * (MAX_PAGE_BYTES - fixed) / max(size - fixed, 1), 0.25, 0.95))
        points, steps = max(MIN_SHRUNK_POINTS, int(points * ratio)), max(30, int(steps * ratio))
        rel = min(loosest, rel / ratio**2)
        page = build(points, steps, rel)
    return write_text_atomic(path, page)
