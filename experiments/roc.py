"""Region-of-convergence maps of the report (the library's :mod:`quadlaw.roc`), their CSV
files, the figure and the report section."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from quadlaw import roc
from quadlaw.progress import Phase
from quadlaw.report import markdown_table, write_text_atomic

from . import definitions as D
from . import runner as R

FULL_CONTROLLERS = ("pid", "fl-pd", "fl-backstepping")
QUICK_CONTROLLERS = ("pid", "fl-pd")


def run_maps(data_dir: Path, quick: bool, progress: Phase | None = None, tiny: bool = False) -> list[roc.RocMap]:
    """Every map (ideal actuators); one batched call per map plus one per refinement round;
    ``progress`` counts the controllers. tiny (test-only, with quick): one controller's 2 x 2
    step map."""
    p = R.vehicle()
    sim = {"dt": D.DT, "control_rate": D.CONTROL_RATE, "actuators": "ideal"}
    maps = []
    controllers = (QUICK_CONTROLLERS[:1] if tiny else QUICK_CONTROLLERS) if quick else FULL_CONTROLLERS
    if progress:
        progress.total = len(controllers)
    for c in controllers:
        ctrl = R.make_controller(c, None)
        kw = ({"sizes": np.geomspace(0.25, 64.0, 2), "elevations": np.linspace(-90.0, 90.0, 2)} if tiny else
              {"sizes": np.geomspace(0.25, 64.0, 8), "elevations": np.linspace(-90.0, 90.0, 12)} if quick else {})
        azimuths = (0.0,) if quick else (0.0, 45.0)
        for az in azimuths:
            m = roc.step_map(p, ctrl, c, azimuth=az, **kw, **sim)
            maps.append(m if quick else roc.refine_boundary(m, p, ctrl, **sim))
        if not quick:  # (quick: the step map only)
            m = roc.initial_condition_map(p, ctrl, c, **sim)
            maps.append(roc.refine_boundary(m, p, ctrl, **sim))
        if progress:
            progress.advance(detail=f"{c}: " + ", ".join(
                f"{_title(m)} {m.fraction_survived:.0%}" for m in maps if m.controller == c))
    rows = []
    for m in maps:
        for i, a in enumerate(m.rows):
            for j, b in enumerate(m.cols):
                rows.append({"map": _key(m), "controller": m.controller, m.row_label: a, m.col_label: b,
                             "survived": bool(m.survived[i, j]), "diverged": bool(m.diverged[i, j]),
                             "final_error": m.final_error[i, j]})
    write_text_atomic(Path(data_dir) / "roc" / "roc.csv", pd.DataFrame(rows).to_csv(index=False, na_rep="n/a"))
    write_text_atomic(Path(data_dir) / "roc" / "experiment.json",
                      json.dumps({"name": "roc", "group": "roc", "plot": "roc", "controllers": list(dict.fromkeys(
                          m.controller for m in maps)), "skipped": None}))
    return maps


def _key(m: roc.RocMap) -> str:
    return f"step_az{m.extra['azimuth_deg']:g}" if m.kind == "step" else "initial"


def _title(m: roc.RocMap) -> str:
    return f"steps, azimuth {m.extra['azimuth_deg']:g} deg" if m.kind == "step" else "initial tilt x speed"


def draw(maps: list[roc.RocMap]):
    """One row per controller, one column per map: survived cells light, failed dark (diverged
    darkest), the refined boundary as a line."""
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap

    from quadlaw.report import controller_color

    ctrls = list(dict.fromkeys(m.controller for m in maps))
    keys = list(dict.fromkeys(_key(m) for m in maps))
    fig, axes = plt.subplots(len(ctrls), len(keys), figsize=(4.2 * len(keys), 3.2 * len(ctrls)), squeeze=False,
                             constrained_layout=True)
    cmap = ListedColormap(["#3b3b3b", "#d9a441", "#e8f1e4"])  # diverged, not within 5 cm, survived
    for m in maps:
        ax = axes[ctrls.index(m.controller), keys.index(_key(m))]
        code = np.where(m.survived, 2, np.where(m.diverged, 0, 1))
        ax.pcolormesh(m.cols, m.rows, code, cmap=cmap, vmin=0, vmax=2, shading="nearest")
        ok = np.isfinite(m.boundary)
        if ok.any():
            ax.plot(m.cols[ok], m.boundary[ok], color=controller_color(m.controller), lw=2, marker=".",
                    label="refined boundary")
        if m.kind == "step":
            ax.set_yscale("log")
        ax.set_xlabel(m.col_label)
        ax.set_ylabel(m.row_label)
        ax.set_title(f"{m.controller}: {_title(m)} ({m.fraction_survived:.0%} survive)", fontsize=9)
    from matplotlib.patches import Patch

    fig.legend(handles=[Patch(color="#e8f1e4", label="survived (< 5 cm at 20 s)"),
                        Patch(color="#d9a441", label="bounded, not within 5 cm"),
                        Patch(color="#3b3b3b", label="diverged")],
               loc="outside lower center", ncol=3, fontsize=8)
    fig.suptitle("Regions of convergence from hover at the origin (ideal actuators)")
    return fig


def section(maps: list[roc.RocMap], png: Path | None, out_dir: Path, svg: Path | None = None) -> list[str]:
    rows = []
    for m in maps:
        edge = m.boundary[np.isfinite(m.boundary)]
        rows.append({
            "controller": m.controller,
            "map": _title(m),
            "cells": m.survived.size,
            "survived": f"{m.fraction_survived:.0%}",
            "diverged": f"{np.mean(m.diverged):.0%}",
            f"refined edge, min .. max ({m.row_label.split(' (')[0]})": (
                f"{edge.min():.3g} .. {edge.max():.3g}" if edge.size else "no edge"
            ),
        })
    out = [
        "## Regions of convergence",
        "",
        (
            "`quadlaw.roc` maps, each cell one flight from hover at the origin, each map one batched `simulate` call "
            "(plus one per bisection round of the boundary, full mode): sharp steps, size 0.25-64 m (log, 16) by "
            "elevation -90..90 deg (24) at azimuths 0 and 45 deg; and an initial pitch 0-80 deg by an initial speed "
            "along x 0-10 m/s (16 x 16) with a hover reference. Survive = not diverged and within 5 cm at 20 s. "
            "Data: `data/roc/roc.csv`."
        ),
        "",
        markdown_table(rows),
        "",
    ]
    if png is not None:
        out += [f"![Regions of convergence]({png.relative_to(out_dir).as_posix()})", "",
                ("Light: survived; ochre: bounded but not within 5 cm at 20 s; dark: diverged. The line is the "
                 "bisected edge per column (first failure from the small end)."
                 + (f" ([SVG]({svg.relative_to(out_dir).as_posix()}))" if svg is not None else "")), ""]
    return out
