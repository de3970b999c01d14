"""Figures of simulation results: one result (:meth:`quadlaw.SimResult.plot`), several on one
figure (:func:`quadlaw.compare`), and the command line's ``trajectory.png`` and ``demo.png``.

Every figure is a :class:`matplotlib.figure.Figure` on the Agg canvas (no pyplot, no GUI
backend). A result's panels, row by row (``signals``):

* ``position``: x, y, z (m) and the reference (black, dashed);
* ``error``: position error p - p_ref per axis (m);
* ``attitude``: phi, theta, psi (deg) and the commanded attitude (dotted);
* ``thrust``: total thrust T (N) applied, and commanded (dotted) where it differs (rotors);
* ``torque``: body moments tau_phi, tau_theta, tau_psi (N m), the same way.

A vehicle that diverged gets a cross on its last point in every panel and a dotted vertical line
at its divergence time, with a legend entry "diverged at t = ... s".
"""

from __future__ import annotations

import base64
import io
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import ParameterError
from .colors import REFERENCE_COLOR, REFERENCE_LINESTYLE, controller_color

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from ..sim.result import SimResult

__all__ = ["SIGNALS", "compare", "panels_of", "plot_demo", "plot_result", "plot_trajectory", "png_base64"]

SIGNALS = ("position", "error", "attitude", "thrust", "torque")
_PANELS = {  # signal -> (label, unit) per panel
    "position": (("x", "m"), ("y", "m"), ("z", "m")),
    "error": (("x - x_ref", "m"), ("y - y_ref", "m"), ("z - z_ref", "m")),
    "attitude": (("phi (roll)", "deg"), ("theta (pitch)", "deg"), ("psi (yaw)", "deg")),
    "thrust": (("thrust T", "N"),),
    "torque": (("tau_phi", "N m"), ("tau_theta", "N m"), ("tau_psi", "N m")),
}
_COLUMNS = 3
_SINGLE_COLOR = "#1f77b4"
COMMANDED_COLOR = "#555555"
COMMANDED_LINESTYLE = ":"


def _check_signals(signals: Sequence[str] | str) -> tuple[str, ...]:
    sig = (signals,) if isinstance(signals, str) else tuple(signals)
    if not sig:
        raise ParameterError(f"signals must name at least one of {', '.join(SIGNALS)}")
    for s in sig:
        if s not in SIGNALS:
            raise ParameterError(f"signals: unknown signal {s!r}; allowed: {', '.join(SIGNALS)}")
    if len(set(sig)) != len(sig):
        raise ParameterError(f"signals must not repeat a signal, got {list(sig)}")
    return sig


def panels_of(signals: Sequence[str] | str) -> int:
    """Number of Axes the signals need (3 per signal, 1 for thrust)."""
    return sum(len(_PANELS[s]) for s in _check_signals(signals))


def _check_result(result: Any, vehicle: int, name: str = "result") -> None:
    from ..sim.result import SimResult

    if not isinstance(result, SimResult):
        raise ParameterError(f"{name} must be a SimResult, got {type(result).__name__}")
    if result.state is None:
        raise ParameterError(
            f"{name} has no time series (save_every=0): nothing to plot; run it with save_every >= 1"
        )
    n = result.n_vehicles
    if isinstance(vehicle, bool) or not isinstance(vehicle, (int, np.integer)) or not -n <= vehicle < n:
        raise ParameterError(f"vehicle must be an int in [-{n}, {n}), got {vehicle!r}")


def _figure(signals: tuple[str, ...], panel: tuple[float, float] = (3.6, 2.0)) -> tuple[Figure, list[Axes]]:
    """A Figure with one row per signal (thrust spans its row) and its Axes in reading order."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    rows = len(signals)
    left, right, top, bottom = 0.8, 0.2, 0.7, 0.95
    width, height = panel[0] * _COLUMNS + left + right, panel[1] * rows + top + bottom
    fig = Figure(figsize=(width, height))
    FigureCanvasAgg(fig)
    gs = fig.add_gridspec(rows, _COLUMNS, left=left / width, right=1 - right / width, top=1 - top / height,
                          bottom=bottom / height, hspace=0.5, wspace=0.32)
    axes: list[Axes] = []
    first = None
    for r, s in enumerate(signals):
        spans = [gs[r, :]] if len(_PANELS[s]) == 1 else [gs[r, c] for c in range(_COLUMNS)]
        for spec in spans:
            ax = fig.add_subplot(spec, sharex=first)
            first = first or ax
            axes.append(ax)
    for ax in axes[-len(_PANELS[signals[-1]]):]:
        ax.set_xlabel("t (s)")
    return fig, axes


def _axes_for(signals: tuple[str, ...], ax: Any, panel: tuple[float, float]) -> tuple[Figure, list[Axes], bool]:
    """(figure, axes, new) for drawing ``signals``: new ones, or the caller's ``ax``."""
    if ax is None:
        fig, axes = _figure(signals, panel)
        return fig, axes, True
    axes = [ax] if hasattr(ax, "plot") else list(np.ravel(np.asarray(ax, dtype=object)))
    need = panels_of(signals)
    if len(axes) != need or not all(hasattr(a, "plot") for a in axes):
        raise ParameterError(f"ax must be {need} matplotlib Axes for signals {list(signals)} (one per panel), got {len(axes)}")
    return axes[0].figure, axes, False


def _draw(
    axes: list[Axes], result: SimResult, signals: tuple[str, ...], vehicle: int, color: str, label: str,
    single: bool,
) -> None:
    """Draw one vehicle of one result into ``axes`` (one per panel)."""
    t = result.t
    x = result.state[vehicle]
    series: dict[str, list[tuple[np.ndarray, np.ndarray | None, np.ndarray | None]]] = {}
    ref = result.reference_of(vehicle) if result.reference is not None else None
    cmd = result.wrench_cmd[vehicle] if result.wrench_cmd is not None else None
    app = result.wrench_applied[vehicle] if result.wrench_applied is not None else None
    att = result.attitude_cmd[vehicle] if result.attitude_cmd is not None else None
    for s in signals:
        if s == "position":
            series[s] = [(x[:, a], None if ref is None else ref[:, a, 0], None) for a in range(3)]
        elif s == "error":
            e = result.position_error(vehicle)
            series[s] = [(e[:, a], None, None) for a in range(3)]
        elif s == "attitude":
            series[s] = [(np.degrees(x[:, 3 + a]), None, None if att is None else np.degrees(att[:, a])) for a in range(3)]
        else:
            cols = (0,) if s == "thrust" else (1, 2, 3)
            main = cmd if app is None else app  # what the vehicle got; the command where it differs
            series[s] = [(main[:, c], None, None if app is None or np.allclose(app[:, c], cmd[:, c], equal_nan=True)
                          else cmd[:, c]) for c in cols]
    td = result.t_diverged[vehicle]
    k = 0
    for s in signals:
        for (y, yref, extra), (name, unit) in zip(series[s], _PANELS[s]):
            ax = axes[k]
            k += 1
            ax.plot(t, y, color=color, linewidth=1.3, label=label)
            if yref is not None and "reference" not in ax.get_legend_handles_labels()[1]:  # once per panel
                ax.plot(t, yref, color=REFERENCE_COLOR, linestyle=REFERENCE_LINESTYLE, linewidth=1.0, label="reference")
            if extra is not None:  # commanded: dotted, grey for one result, the result's colour in a comparison
                ax.plot(t, extra, color=COMMANDED_COLOR if single else color, linestyle=COMMANDED_LINESTYLE,
                        linewidth=1.1, label="commanded" if single else "_commanded")
            if np.isfinite(td):  # where it stopped: a cross on its last point, a dotted line at the time
                mark = "#d62728" if single else color
                first = k == 1  # one legend entry per result
                ax.axvline(td, color=mark, linestyle=":", linewidth=1.2,
                           label=f"{'' if single else label + ' '}diverged at t = {td:.3g} s" if first else "_diverged")
                ok = np.flatnonzero(np.isfinite(y))
                if ok.size:
                    ax.plot(t[ok[-1]], y[ok[-1]], linestyle="none", marker="x", markersize=8, markeredgewidth=2,
                            color=mark, label="_diverged")
            ax.set_ylabel(f"{name} ({unit})", fontsize="small")
            ax.tick_params(labelsize="small")
            ax.grid(True, alpha=0.3)


def _legend(fig: Figure, axes: list[Axes]) -> None:
    """One legend for the figure, below the panels: every distinct label once (and one entry
    for the dotted commanded lines of a comparison)."""
    from matplotlib.lines import Line2D

    handles, labels = [], []
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
        if "commanded" not in labels:
            if any(ln.get_label() == "_commanded" for ln in ax.get_lines()):
                handles.append(Line2D([], [], color=COMMANDED_COLOR, linestyle=COMMANDED_LINESTYLE, linewidth=1.1))
                labels.append("commanded")
    for old in fig.legends:
        old.remove()
    fig.legend(handles, labels, loc="lower center", ncol=min(len(labels), 6), fontsize="small", frameon=False)


def _title(result: SimResult, vehicle: int) -> str:
    c = result.config
    name = c.get("controller", "?")
    n = result.n_vehicles
    who = f"vehicle {vehicle} of {n}, " if n > 1 else ""
    status = result.message[vehicle]
    return f"{name}: {who}{status}"


def plot_result(
    result: SimResult, signals: Sequence[str] | str = SIGNALS, vehicle: int = 0, ax: Any = None,
    *, label: str | None = None, color: str | None = None, panel_size: tuple[float, float] = (3.6, 2.0),
) -> Figure:
    """One vehicle of a result against time (see the module doc); returns the Figure.

    ``ax``: None (a new figure), or the Axes to draw into, one per panel in reading order
    (:func:`panels_of`), for example those of a previous call, to overlay results.
    ``label``, ``color``: of this result's lines (default: "vehicle" in blue, the reference and
    the commands in black and grey; with either given, the controller's colour and name).
    ``panel_size``: (width, height) inches per panel of a new figure.
    """
    sig = _check_signals(signals)
    _check_result(result, vehicle)
    fig, axes, new = _axes_for(sig, ax, panel_size)
    name = str(result.config.get("controller", "vehicle"))
    single = new and label is None and color is None
    if single:
        color, label = _SINGLE_COLOR, "vehicle"
    _draw(axes, result, sig, int(vehicle), color or controller_color(name), label or name, single)
    if new:
        fig.suptitle(_title(result, int(vehicle)), fontsize="medium")
    _legend(fig, axes)
    return fig


def compare(
    results: Sequence[SimResult] | Mapping[str, SimResult], labels: Sequence[str] | None = None,
    signals: Sequence[str] | str = SIGNALS, vehicle: int = 0,
) -> Figure:
    """Several results (e.g. controllers on one task) on one figure, one colour each.

    ``results``: a sequence, or a mapping label -> result. ``labels`` default to each
    result's controller name (``#2``, ``#3`` appended to repeats). The colour is the
    controller's (:func:`quadlaw.report.controller_color`), or the label's where two results
    share a controller. ``vehicle`` is plotted from each result.
    """
    if isinstance(results, Mapping):
        if labels is not None:
            raise ParameterError("labels must be None when results is a mapping (its keys are the labels)")
        labels, items = [str(k) for k in results], list(results.values())
    else:
        items = list(results)
    if not items:
        raise ParameterError("results must hold at least one SimResult, got none")
    sig = _check_signals(signals)
    for j, r in enumerate(items):
        _check_result(r, vehicle, f"results[{j}]")
    names = [str(r.config.get("controller", "result")) for r in items]
    if labels is None:
        seen: dict[str, int] = {}
        labels = []
        for nm in names:
            seen[nm] = seen.get(nm, 0) + 1
            labels.append(nm if seen[nm] == 1 else f"{nm} #{seen[nm]}")
    labels = [str(x) for x in labels]
    if len(labels) != len(items):
        raise ParameterError(f"labels must have one entry per result ({len(items)}), got {len(labels)}")
    if len(set(labels)) != len(labels):
        raise ParameterError(f"labels must be distinct, got {labels}")
    fig, axes = _figure(sig)
    for r, nm, lab in zip(items, names, labels):
        color = controller_color(nm) if names.count(nm) == 1 else controller_color(lab)
        _draw(axes, r, sig, int(vehicle), color, lab, single=False)
    fig.suptitle(" vs ".join(labels), fontsize="medium")
    _legend(fig, axes)
    return fig


def png_base64(fig: Figure, dpi: int = 72) -> str:
    """The figure as a base64 PNG (for HTML)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, metadata={"Software": None})
    return base64.b64encode(buf.getvalue()).decode("ascii")


# -- the command line's files ---------------------------------------------------------------------
def plot_trajectory(result: SimResult, path: str, title: str = "", vehicle: int = 0) -> None:
    """``quadlaw run``'s trajectory.png: :func:`plot_result` of one vehicle, every signal."""
    fig = plot_result(result, SIGNALS, vehicle)
    td = result.t_diverged[vehicle]
    if title:
        fig.suptitle(f"{title}  (diverged at t = {td:.3f} s)" if np.isfinite(td) else title, fontsize="medium")
    fig.savefig(path, format="png", dpi=120)


def plot_demo(results: dict[str, Any], path: str, title: str) -> None:
    """``quadlaw demo``'s demo.png: :func:`compare` of the controllers (all but the torques)."""
    fig = compare(results, signals=("position", "error", "attitude", "thrust"))
    fig.suptitle(title, fontsize="medium")
    fig.savefig(path, format="png", dpi=120)
