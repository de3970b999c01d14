"""Figure helpers: tracking plots in the controller colours and atomic PNG + SVG output.

Figures are built with :class:`matplotlib.figure.Figure` directly (no pyplot state, no GUI
backend), so report generation works headless and in parallel processes.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from ..errors import ParameterError
from .colors import REFERENCE_COLOR, REFERENCE_LINESTYLE, controller_color
from .files import atomic_path

__all__ = ["new_figure", "plot_tracking", "save_figure"]

Series = tuple[np.ndarray, np.ndarray]


def new_figure(
    nrows: int = 1,
    ncols: int = 1,
    panel_size: tuple[float, float] = (5.0, 2.8),
    margins: tuple[float, float, float, float] = (0.75, 0.2, 0.6, 0.9),
    **kwargs,
) -> tuple[Figure, np.ndarray]:
    """A Figure and a 2-D array (nrows, ncols) of Axes.

    panel_size : (width, height) inches per panel, labels included. margins : (left, right,
    top, bottom) inches around the grid (room for the suptitle above and a legend below).
    The layout is fixed (no constrained layout, which costs more than the drawing itself).
    """
    left, right, top, bottom = margins
    width = panel_size[0] * ncols + left + right
    height = panel_size[1] * nrows + top + bottom
    fig = Figure(figsize=(width, height))
    axes = np.atleast_2d(fig.subplots(nrows, ncols, squeeze=False, **kwargs))
    fig.subplots_adjust(
        left=left / width,
        right=1 - right / width,
        top=1 - top / height,
        bottom=bottom / height,
        hspace=0.55,
        wspace=0.28,
    )
    return fig, axes


def plot_tracking(
    ax: Axes,
    series: Mapping[str, Series],
    reference: Series | None = None,
    *,
    xlabel: str,
    ylabel: str,
    title: str | None = None,
    gid_suffix: str = "",
    marker: str | None = None,
    linewidth: float = 1.4,
) -> dict[str, Line2D]:
    """Plot one line per controller (its registry colour) and the reference dashed.

    series : controller registry name -> (x, y) arrays; the name is the legend label.
    reference : (x, y) of the reference, drawn black dashed with label ``reference``.
    xlabel, ylabel : axis labels, with units, e.g. ``"t (s)"``, ``"x (m)"``.
    gid_suffix : appended to each line's gid (the gid is ``name + gid_suffix``, and
        ``"reference" + gid_suffix`` for the reference) so tests can find lines again.
    Returns gid -> Line2D.
    """
    lines: dict[str, Line2D] = {}
    for name, (x, y) in series.items():
        (ln,) = ax.plot(x, y, color=controller_color(name), label=name, linewidth=linewidth, marker=marker)
        ln.set_gid(name + gid_suffix)
        lines[name + gid_suffix] = ln
    if reference is not None:
        (ln,) = ax.plot(
            reference[0],
            reference[1],
            color=REFERENCE_COLOR,
            linestyle=REFERENCE_LINESTYLE,
            linewidth=1.0,
            label="reference",
        )
        ln.set_gid("reference" + gid_suffix)
        lines["reference" + gid_suffix] = ln
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title, fontsize="small")
    ax.grid(True, alpha=0.3)
    return lines


def save_figure(fig: Figure, path: str | os.PathLike, dpi: int = 120, *, svgz: bool = False) -> tuple[Path, Path]:
    """Write ``fig`` as PNG and SVG next to each other (``path`` with either suffix or none).

    Each file is written atomically (temporary file + :func:`os.replace`); dates are omitted
    and SVG ids use a fixed salt, so the same figure gives the same bytes. Returns
    (png_path, svg_path).

    svgz : write the SVG gzipped as ``NAME.svgz`` (the same SVG bytes, a fifth of the size for
        the paper's figures; Inkscape and most editors open it, ``gunzip -c NAME.svgz`` gives the
        ``.svg``) instead of ``NAME.svg``.
    """
    import gzip
    import io

    if not isinstance(svgz, bool):
        raise ParameterError(f"svgz must be True or False, got {svgz!r}")
    base = Path(path)
    if base.suffix.lower() in (".png", ".svg", ".svgz"):
        base = base.with_suffix("")
    out = []
    for fmt, meta in (("png", {"Software": None}), ("svg", {"Date": None})):
        target = base.with_name(base.name + "." + fmt + ("z" if fmt == "svg" and svgz else ""))
        with atomic_path(target) as tmp, matplotlib.rc_context({"svg.hashsalt": "quadlaw"}):
            if target.suffix == ".svgz":  # gzip with no time stamp: the same figure, the same bytes
                buf = io.BytesIO()
                fig.savefig(buf, format=fmt, dpi=dpi, metadata=meta)
                Path(tmp).write_bytes(gzip.compress(buf.getvalue(), 9, mtime=0))
            else:
                fig.savefig(tmp, format=fmt, dpi=dpi, metadata=meta)
        out.append(target)
    return out[0], out[1]
