"""Region-of-convergence maps of the report (the library's :mod:`quadlaw.studies.roc`), their CSV
files, the figure and the report section."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pandas as pd

from quadlaw.studies import roc
from quadlaw.progress import Phase
from quadlaw.report import markdown_table, write_text_atomic

from . import definitions as D
from . import runner as R
from .rules import RULES

FULL_CONTROLLERS = D.ALL_CONTROLLERS  # every controller of the report's table
QUICK_CONTROLLERS = ("pid", "fl-pd")
BISECT_ROUNDS = 3  # halvings of each boundary interval (a step map's size axis in log space)


def map_sizes(quick: bool, tiny: bool = False) -> dict[str, dict[str, np.ndarray]]:
    """The cells of each map kind (quick: a coarser step map, no initial-condition map; tiny,
    test-only with quick: a 2 x 2 step map)."""
    if quick and tiny:
        return {"step": {"sizes": np.geomspace(0.25, 64.0, 2), "elevations": np.linspace(-90.0, 90.0, 2)}}
    if quick:
        return {"step": {"sizes": np.geomspace(0.25, 64.0, 8), "elevations": np.linspace(-90.0, 90.0, 12)}}
    return {"step": {}, "initial": {}}  # the library defaults: 16 x 24 and 16 x 16


def build_maps(params, controller, name: str, quick: bool, tiny: bool = False, **sim) -> list[roc.RocMap]:
    """One controller's maps, each one batched call, refined on both axes (full mode)."""
    cells = map_sizes(quick, tiny)
    tol = RULES.tolerance  # the maps keep it: their refinement reads it back
    maps = [roc.step_map(params, controller, name, azimuth=az, tolerance=tol, **cells["step"], **sim)
            for az in ((0.0,) if quick else (0.0, 45.0))]
    if "initial" in cells:
        maps.append(roc.initial_condition_map(params, controller, name, tolerance=tol, **cells["initial"], **sim))
    if quick:
        return maps
    return [roc.refine_boundary(m, params, controller, rounds=BISECT_ROUNDS, **sim) for m in maps]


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
        mine = build_maps(p, R.make_controller(c, None), c, quick, tiny, **sim)
        maps += mine
        if progress:
            progress.advance(detail=f"{c}: " + ", ".join(f"{_title(m)} {m.fraction_survived:.0%}" for m in mine))
    write_maps(maps, Path(data_dir) / "roc")
    return maps


def write_maps(maps: list[roc.RocMap], folder: Path) -> None:
    """roc.csv (every cell), roc_edges.csv (every refined crossing) and experiment.json."""
    rows, edges = [], []
    for m in maps:
        for i, a in enumerate(m.rows):
            for j, b in enumerate(m.cols):
                rows.append({"map": _key(m), "controller": m.controller, m.row_label: a, m.col_label: b,
                             "survived": bool(m.survived[i, j]), "diverged": bool(m.diverged[i, j]),
                             "final_error": m.final_error[i, j]})
        for k in range(len(m.edges.axis)):
            edges.append({"map": _key(m), "controller": m.controller, m.row_label: m.edges.points[k, 0],
                          m.col_label: m.edges.points[k, 1],
                          "bisected": m.row_label if m.edges.axis[k] == roc.ROW else m.col_label,
                          "lo": m.edges.lo[k], "hi": m.edges.hi[k], "survived at lo": bool(m.edges.survived_lo[k])})
    write_text_atomic(folder / "roc.csv", pd.DataFrame(rows).to_csv(index=False, na_rep="n/a"))
    write_text_atomic(folder / "roc_edges.csv", pd.DataFrame(edges).to_csv(index=False, na_rep="n/a"))
    write_text_atomic(folder / "experiment.json",
                      json.dumps({"name": folder.name, "group": "roc", "plot": "roc", "controllers": list(dict.fromkeys(
                          m.controller for m in maps)), "skipped": None}))


def _key(m: roc.RocMap) -> str:
    return f"step_az{m.extra['azimuth_deg']:g}" if m.kind == "step" else "initial"


def _title(m: roc.RocMap) -> str:
    return f"steps, azimuth {m.extra['azimuth_deg']:g} deg" if m.kind == "step" else "initial tilt x speed"


def draw(maps: list[roc.RocMap]):
    """One row per controller, one column per map (see :func:`draw_grid`)."""
    return draw_grid(maps, lambda m: m.controller, _key, lambda m: f"{m.controller}: {_title(m)}",
                     "Regions of convergence from hover at the origin (ideal actuators)")


def draw_grid(maps: list[roc.RocMap], row_of, col_of, title_of, suptitle: str, color_of=None):
    """Maps on a grid of panels (``row_of(m)``, ``col_of(m)`` name a map's row and column):
    survived cells light, bounded-but-not-within-5-cm ochre, diverged dark, and the bisected
    crossings of the boundary in the controller's colour (a bar: bisected along the row axis,
    a tick: along the column axis)."""
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    from quadlaw.report import controller_color

    color_of = color_of or (lambda m: controller_color(m.controller))
    prow = list(dict.fromkeys(row_of(m) for m in maps))
    pcol = list(dict.fromkeys(col_of(m) for m in maps))
    fig, axes = plt.subplots(len(prow), len(pcol), figsize=(max(4.4 * len(pcol), 9.0), 2.9 * len(prow) + 0.9), squeeze=False,
                             constrained_layout=True)
    cmap = ListedColormap([DIVERGED, BOUNDED, SURVIVED])
    for m in maps:
        ax = axes[prow.index(row_of(m)), pcol.index(col_of(m))]
        code = np.where(m.survived, 2, np.where(m.diverged, 0, 1))
        ax.pcolormesh(m.cols, m.rows, code, cmap=cmap, vmin=0, vmax=2, shading="nearest")
        for axis, marker in ((roc.ROW, "_"), (roc.COL, "|")):
            e = m.edges.along(axis)
            if len(e.axis):
                ax.plot(e.points[:, 1], e.points[:, 0], linestyle="none", marker=marker, markersize=7,
                        markeredgewidth=2.2, color=color_of(m))
        if m.kind == "step":
            ax.set_yscale("log")
        ax.set_xlabel(m.col_label, fontsize=8)
        ax.set_ylabel(m.row_label, fontsize=8)
        ax.tick_params(labelsize=7)
        ax.set_title(f"{title_of(m)}\n{m.fraction_survived:.0%} survive, {m.fraction_diverged:.0%} diverge",
                     fontsize=8.5)
    used = {(prow.index(row_of(m)), pcol.index(col_of(m))) for m in maps}
    for (i, j), ax in np.ndenumerate(axes):
        if (i, j) not in used:
            ax.set_visible(False)
    handles = [Patch(color=SURVIVED, label="survived (< 5 cm at 20 s)"),
               Patch(color=BOUNDED, label="bounded, not within 5 cm"),
               Patch(color=DIVERGED, label="diverged")]
    if any(len(m.edges.axis) for m in maps):
        handles += [Line2D([], [], color="0.3", linestyle="none", marker="_", markersize=7, markeredgewidth=2.2,
                           label="bisected edge (along the row axis)"),
                    Line2D([], [], color="0.3", linestyle="none", marker="|", markersize=7, markeredgewidth=2.2,
                           label="bisected edge (along the column axis)")]
    fig.legend(handles=handles, loc="outside lower center", ncol=3, fontsize=8)
    fig.suptitle(suptitle, fontsize=10)
    return fig


SURVIVED, BOUNDED, DIVERGED = "#e8f1e4", "#d9a441", "#3b3b3b"


def _edge_range(m: roc.RocMap) -> str:
    """min .. max of the row value of the crossings bisected along the row axis."""
    e = m.edges.along(roc.ROW)
    if not len(e.axis):
        return "no edge"
    name, _, unit = m.row_label.partition(" (")
    return f"{name} {e.points[:, 0].min():.3g} .. {e.points[:, 0].max():.3g} {unit.rstrip(')')}"


# The region maps of the full run on main at d8e0b6a, before the bounded feedforward (the FL laws'
# default `closed-loop` then; fl-smc's too): (survived, diverged) per controller and map, as its
# REPORT.md printed them (a full run of that commit; its REPORT.md is not in git).
MAPS_BEFORE = {
    ("pid", "steps, azimuth 0 deg"): ("93%", "0%"), ("pid", "steps, azimuth 45 deg"): ("96%", "0%"),
    ("pid", "initial tilt x speed"): ("100%", "0%"),
    ("fl-pd", "steps, azimuth 0 deg"): ("77%", "23%"), ("fl-pd", "steps, azimuth 45 deg"): ("78%", "22%"),
    ("fl-pd", "initial tilt x speed"): ("100%", "0%"),
    ("fl-backstepping", "steps, azimuth 0 deg"): ("77%", "23%"),
    ("fl-backstepping", "steps, azimuth 45 deg"): ("80%", "20%"),
    ("fl-backstepping", "initial tilt x speed"): ("100%", "0%"),
    ("fl-smc", "steps, azimuth 0 deg"): ("47%", "53%"), ("fl-smc", "steps, azimuth 45 deg"): ("48%", "52%"),
    ("fl-smc", "initial tilt x speed"): ("31%", "69%"),
    ("fl-smc-eq", "steps, azimuth 0 deg"): ("66%", "0%"), ("fl-smc-eq", "steps, azimuth 45 deg"): ("68%", "0%"),
    ("fl-smc-eq", "initial tilt x speed"): ("22%", "0%"),
    ("pid-lqr", "steps, azimuth 0 deg"): ("93%", "0%"), ("pid-lqr", "steps, azimuth 45 deg"): ("96%", "0%"),
    ("pid-lqr", "initial tilt x speed"): ("100%", "0%"),
    ("se3", "steps, azimuth 0 deg"): ("100%", "0%"), ("se3", "steps, azimuth 45 deg"): ("100%", "0%"),
    ("se3", "initial tilt x speed"): ("100%", "0%"),
}


def peaks(m: roc.RocMap) -> str:
    """The largest peak commanded thrust (N) and torque (N m) over a map's surviving cells, read
    from the flights of its cells (the map's result), or n/a."""
    res = m.extra.get("result")
    ok = np.asarray(m.survived, dtype=bool).ravel()
    if res is None or not ok.any() or len(res.metrics["peak_thrust"]) != ok.size:
        return "n/a"
    return f"{np.max(res.metrics['peak_thrust'][ok]):.3g} / {np.max(res.metrics['peak_torque'][ok]):.3g}"


def refined_map(m: roc.RocMap) -> bool:
    """A full run's map (the library's default cells), comparable with :data:`MAPS_BEFORE`."""
    return m.survived.shape in ((16, 24), (16, 16))


def section(maps: list[roc.RocMap], png: Path | None, out_dir: Path, svg: Path | None = None) -> list[str]:
    rows = []
    for m in maps:
        rows.append({
            "controller": m.controller,
            "map": _title(m),
            "cells": m.survived.size,
            "survived": f"{m.fraction_survived:.0%}",
            "diverged": f"{m.fraction_diverged:.0%}",
            "bisected crossings (rows / cols)": f"{int(np.sum(m.edges.axis == roc.ROW))} / "
                                                f"{int(np.sum(m.edges.axis == roc.COL))}",
            "bisected edge along the row axis, min .. max": _edge_range(m),
            "peak thrust (N) / peak torque (N m), max over the surviving cells": peaks(m),
            "before the feedforward fix (d8e0b6a): survived / diverged": (
                " / ".join(MAPS_BEFORE[(m.controller, _title(m))]) if refined_map(m) and (m.controller, _title(m))
                in MAPS_BEFORE else "n/a"),
        })
    refined = any(len(m.edges.axis) for m in maps)
    out = [
        "## Regions of convergence",
        "",
        (
            "`quadlaw.studies.roc` maps for every controller of the claims table, each cell one flight from hover at the "
            "origin, each map one batched `simulate` call (the simulator flies one controller per call, so one "
            "call per map and controller): sharp steps, size 0.25-64 m (log, 16) by elevation -90..90 deg (24) at "
            "azimuths 0 and 45 deg; and an initial pitch 0-80 deg by an initial speed along x 0-10 m/s (16 x 16) "
            "with a hover reference. Survive = not diverged and within 5 cm at 20 s. "
            + (f"Between every two neighbouring cells that differ, on both axes, the edge is bisected "
               f"{BISECT_ROUNDS} times (step size in log space), all pairs of a map in one call per round. "
               if refined else "Quick mode: 8 x 12 step maps at azimuth 0, no bisection, no initial-condition map. ")
            + "Data: `data/roc/roc.csv` (cells) and `data/roc/roc_edges.csv` (bisected crossings)."
        ),
        "",
        markdown_table(rows),
        "",
    ]
    if png is not None:
        out += [f"![Regions of convergence]({png.relative_to(out_dir).as_posix()})", "",
                ("Look at where the light region ends: light = survived, ochre = bounded but not within 5 cm at "
                 "20 s, dark = diverged. The bars and ticks in the controller's colour are the bisected crossings "
                 "between neighbouring cells that differ (bar: refined along the row axis, tick: along the column "
                 "axis)."
                 + (f" ([SVG]({svg.relative_to(out_dir).as_posix()}))" if svg is not None else "")), ""]
    return out


# ----------------------------------------------------------------------------- the region claim
MODE_LAWS = ("fl-pd", "fl-backstepping", "fl-smc")  # the paper's laws, mapped with every mode
COARSE = {"sizes": np.geomspace(0.25, 64.0, 8), "elevations": np.linspace(-90.0, 90.0, 12)}  # mode and ablation maps


@dataclasses.dataclass(frozen=True)
class Area:
    """The surviving area of a map as a fraction of the whole map (rows in the map's row
    scale, log for step sizes), from the cells and the bisected edges along the row axis:
    ``value`` places each such boundary in the middle of its last bisection interval, ``lo``
    and ``hi`` at the interval's ends (an edge not bisected: its whole cell gap)."""

    value: float
    lo: float
    hi: float

    def __str__(self) -> str:
        return f"{self.value:.1%} ({self.lo:.1%}-{self.hi:.1%})"


def region_area(m: roc.RocMap) -> Area:
    """The surviving area of one map with the bisection resolution as its uncertainty."""
    log = m.extra.get("row_scale", "linear") == "log"
    y = np.log(m.rows) if log else np.asarray(m.rows, dtype=float)
    mid = (y[:-1] + y[1:]) / 2.0
    bounds = np.concatenate([[y[0]], mid, [y[-1]]])
    width = np.diff(bounds)  # each cell's extent along the row axis
    span = bounds[-1] - bounds[0]
    base = float(np.sum(m.survived * width[:, None]))
    corr = unc = 0.0
    refined = {}
    e = m.edges.along(roc.ROW)
    for k in range(len(e.axis)):
        j = int(np.argmin(np.abs(m.cols - e.points[k, 1])))
        lo, hi = (np.log(e.lo[k]), np.log(e.hi[k])) if log else (e.lo[k], e.hi[k])
        lo, hi = min(lo, hi), max(lo, hi)
        i = int(np.searchsorted(y, lo, side="right") - 1)
        refined[(min(max(i, 0), len(y) - 2), j)] = (lo, hi)
    for (i, j), (ii, jj), axis in roc.edge_pairs(m.survived, axes=(roc.ROW,)):
        lo, hi = refined.get((i, j), (y[i], y[i + 1]))
        b = (lo + hi) / 2.0
        sign = 1.0 if m.survived[i, j] else -1.0  # cell i survives: the region reaches b instead of mid[i]
        corr += sign * (b - mid[i])
        unc += (hi - lo) / 2.0
    total = span * m.survived.shape[1]
    v = (base + corr) / total
    return Area(v, max(0.0, v - unc / total), min(1.0, v + unc / total))


def _map_key(m: roc.RocMap) -> str:
    return _title(m)


def region_claim(maps: list[roc.RocMap], mode_maps: list[roc.RocMap] = (), rules=None):
    """C8, the conclusion's "much wider performance regions" with feedback linearization, judged
    on the maps: per map kind and FL law, the ratio pid's area / the law's area (smaller is
    better on the one scale); a case holds if it is at most ``region_much`` even at the
    unfavourable ends of both areas' uncertainty. ``mode_maps`` (step maps at azimuth 0 of
    each law with each derivative mode, and pid's) give the claim's sensitivity row."""
    from .claims import MIXED, NOT_FLOWN, NOT_SUPPORTED, SUPPORTED, ClaimResult
    from .rules import RULES

    rules = rules or RULES

    def judge(ms: list[roc.RocMap], laws=MODE_LAWS) -> tuple[str, dict, list[str]]:
        by = {(m.controller, _map_key(m)): region_area(m) for m in ms}
        numbers, holds, partial, parts = {}, [], [], []
        for (c, k), a in by.items():
            numbers[f"{k}: {c} surviving area (bisection range)"] = str(a)
        for m in ms:
            if peaks(m) != "n/a":
                numbers[f"{_map_key(m)}: {m.controller} peak thrust (N) / peak torque (N m), max over the surviving "
                        "cells"] = peaks(m)
        for law in laws:
            for k in dict.fromkeys(key for _, key in by):
                p, f = by.get(("pid", k)), by.get((law, k))
                if p is None or f is None:
                    continue
                r = p.value / f.value if f.value > 0 else math.inf
                worst = p.hi / f.lo if f.lo > 0 else math.inf
                best = p.lo / f.hi if f.hi > 0 else math.inf
                numbers[f"{k}: area pid / {law} (range)"] = f"{r:.3g} ({best:.3g}-{worst:.3g})"
                holds.append(worst <= rules.region_much)
                partial.append(best <= rules.region_much or r < 1.0 - rules.better_tol)
                parts.append(f"{law} {k}: {r:.2f}")
        if not holds:
            return NOT_FLOWN, numbers, parts
        v = SUPPORTED if all(holds) else MIXED if any(holds) or any(partial) else NOT_SUPPORTED
        return v, numbers, parts

    verdict, numbers, parts = judge(list(maps))
    sens = {}
    for mode in D.MODES:
        ms = [m for m in mode_maps if m.controller == "pid" or m.controller.endswith(D.MODE_SEP + mode)]
        if any(m.controller != "pid" for m in ms):
            relabelled = [dataclasses.replace(m, controller=m.controller.split(D.MODE_SEP)[0]) for m in ms]
            sens[f"mode {mode}"] = judge(relabelled)[0]
    res = ClaimResult(
        "C8",
        "Conclusion: feedback linearization gives much wider performance regions than PID.",
        "On the region maps (steps at azimuths 0 and 45 deg, initial tilt x speed): per map and law (fl-pd, "
        "fl-backstepping, fl-smc), the surviving area (not diverged and within "
        f"{rules.tolerance * 100:g} cm at 20 s) with the bisection resolution as its range; the ratio pid's area / "
        f"the law's area graded on the one scale. A case holds if it is much better (<= {rules.region_much:g}) at the "
        "unfavourable ends of both ranges. Supported if every case holds, mixed if some do or pid's area is smaller "
        "in some, not supported otherwise. Mode rows: every law with that mode (its default included) on 8 x 12 "
        "step maps at azimuth 0 (bisected 3 times), against pid's map of the same cells.",
        verdict,
        numbers,
        "; ".join(parts) or "not flown",
    )
    return res, sens


def run_extra_maps(data_dir: Path, progress: Phase | None = None) -> tuple[list[roc.RocMap], list[roc.RocMap]]:
    """(mode maps, ablation maps), full mode only, each a coarse step map (:data:`COARSE`)
    refined :data:`BISECT_ROUNDS` times: pid and every law of :data:`MODE_LAWS` with every
    derivative mode, its default included, at azimuth 0 (C8's sensitivity row); fl-pd and Remark 1's
    ablations at azimuth 45 deg, where the terms of eq. (11) do not vanish."""
    p = R.vehicle()
    sim = {"dt": D.DT, "control_rate": D.CONTROL_RATE, "actuators": "ideal"}
    mode_labels = ("pid",) + tuple(f"{c}{D.MODE_SEP}{m}" for c in MODE_LAWS for m in D.MODES)
    jobs = [(c, 0.0, "modes") for c in mode_labels] + [(c, 45.0, "ablations") for c in ("fl-pd", *D.ABLATIONS)]
    if progress:
        progress.total = len(jobs)
    modes, ablations = [], []
    for c, az, kind in jobs:
        ctrl = R.make_controller(c, None)
        m = roc.step_map(p, ctrl, c, azimuth=az, tolerance=RULES.tolerance, **COARSE, **sim)
        m = roc.refine_boundary(m, p, ctrl, rounds=BISECT_ROUNDS, **sim)
        (modes if kind == "modes" else ablations).append(m)
        if progress:
            progress.advance(detail=f"{c} (azimuth {az:g}): {m.fraction_survived:.0%} survive")
    write_maps(modes, Path(data_dir) / "roc_modes")
    write_maps(ablations, Path(data_dir) / "roc_ablations")
    return modes, ablations


def draw_modes(maps: list[roc.RocMap]):
    """Mode maps: one row per law (pid alone on the first), one column per derivative mode."""
    from quadlaw.report import controller_color

    def law(m):
        return m.controller.split(D.MODE_SEP)[0]

    def mode(m):
        return m.controller.split(D.MODE_SEP)[1] if D.MODE_SEP in m.controller else "pid"

    return draw_grid(maps, law, mode, lambda m: f"{m.controller} (steps, azimuth 0)",
                     "Step maps of the paper's laws with each attitude-derivative mode (8 x 12, bisected)",
                     color_of=lambda m: controller_color(law(m)))


def draw_ablations(maps: list[roc.RocMap]):
    """Remark 1's ablations: one panel per law, step maps at azimuth 45 deg."""
    from quadlaw.report import controller_color

    return draw_grid(maps, lambda m: 0, lambda m: m.controller, lambda m: f"{m.controller} (steps, azimuth 45)",
                     "Remark 1: step maps of fl-pd and its ablations of eq. (11) (8 x 12, bisected)",
                     color_of=lambda m: controller_color("fl-pd"))


def extra_section(modes: list[roc.RocMap], ablations: list[roc.RocMap], pngs: dict[str, Path], out_dir: Path
                  ) -> list[str]:
    """The report's lines for the mode and ablation maps: areas with their ranges."""
    if not modes and not ablations:
        return []
    rows = [{"map": m.controller, "azimuth (deg)": m.extra["azimuth_deg"], "surviving area (bisection range)":
             str(region_area(m)), "diverged cells": f"{m.fraction_diverged:.0%}",
             "peak thrust (N) / peak torque (N m), max over the surviving cells": peaks(m)} for m in modes + ablations]
    out = ["### Region maps of every derivative mode and of Remark 1's ablations", "",
           ("8 sizes 0.25-64 m x 12 elevations, each map's boundary bisected 3 times along both axes; the area is "
            "the surviving fraction of the map (log size x elevation) with the bisection resolution as its range. "
            "Data: `data/roc_modes/`, `data/roc_ablations/`."), "", markdown_table(rows), ""]
    for key, title in (("modes", "Step maps with each attitude-derivative mode"),
                       ("ablations", "Step maps of the ablated laws")):
        if key in pngs:
            out += [f"![{title}]({pngs[key].relative_to(out_dir).as_posix()})", "",
                    f"([SVG]({pngs[key].with_suffix('.svgz').relative_to(out_dir).as_posix()}))", ""]
    return out


def region_flips(maps, mode_maps, res, sens_row: dict[str, str]) -> str:
    """C8's "flips if": the mode rows that change it, and the nearest factor on ``region_much``."""
    from .claims import NOT_FLOWN, RULE_STEPS
    from .rules import RULES

    if res.verdict == NOT_FLOWN:
        return "not flown"
    out = [f"{k} ({v})" for k, v in sens_row.items() if v != res.verdict]
    for f in RULE_STEPS:
        v = region_claim(maps, (), RULES.replace(region_much=RULES.region_much * f))[0].verdict
        if v != res.verdict:
            out.insert(0 if f in (0.9, 1.1) else len(out), f"rule region_much {RULES.region_much:g} -> "
                       f"{RULES.region_much * f:g} ({v})")
            break
    return "; ".join(out) or "no mode row and no region_much within x0.5-2 flips it"
