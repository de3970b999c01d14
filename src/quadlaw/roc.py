"""Regions of convergence as 2-D maps: each cell one flight, every cell of a map in one
batched :func:`quadlaw.simulate` call.

Two maps (the paper's region-of-convergence argument, measured):

* :func:`step_map`: step size (m, log-spaced) by direction (elevation from -90 to 90 deg at
  a given azimuth), a sharp step from hover at the origin;
* :func:`initial_condition_map`: initial tilt (deg, pitch) by initial speed (m/s, along x),
  hovering at the origin.

A cell survives when the vehicle has not diverged and is within ``tolerance`` m of the
reference at the end. :func:`refine_boundary` bisects, along the first axis, between
neighbouring cells that differ (one more batched call per round).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from . import references as refs

__all__ = ["RocMap", "direction_angles", "initial_condition_map", "refine_boundary", "step_map"]


def direction_angles(direction) -> tuple[float, float]:
    """(elevation, azimuth) in deg of a direction vector (x, y, z)."""
    d = np.asarray(direction, dtype=float)
    d = d / np.linalg.norm(d)
    return math.degrees(math.asin(max(-1.0, min(1.0, d[2])))), math.degrees(math.atan2(d[1], d[0]))


@dataclasses.dataclass(frozen=True)
class RocMap:
    """One map. rows: values of the first axis (``row_label``), cols: of the second;
    survived, diverged: (len(rows), len(cols)) bool; final_error: m (nan if diverged);
    boundary: refined first-axis value of the survival edge per column (nan: no edge);
    extra: the map's settings and, for a step map, ``result`` (the batched SimResult, cells in
    row-major order) and ``rmse`` (m, up to a divergence)."""

    kind: str
    controller: str
    row_label: str
    col_label: str
    rows: np.ndarray
    cols: np.ndarray
    survived: np.ndarray
    diverged: np.ndarray
    final_error: np.ndarray
    boundary: np.ndarray
    extra: dict[str, Any] = dataclasses.field(default_factory=dict)

    @property
    def fraction_survived(self) -> float:
        return float(np.mean(self.survived))


def _fly(params, controller, references, initial_state, duration, tolerance, **sim):
    from .sim import simulate

    res = simulate(params, controller, references, initial_state=initial_state, duration=duration,
                   save_every=0, **sim)
    ok = res.success & (res.metrics["final_error"] < tolerance)
    err = np.where(res.diverged, np.nan, res.metrics["final_error"])
    return ok, np.asarray(res.diverged, dtype=bool), err, res


def _direction(elevation_deg: float, azimuth_deg: float) -> np.ndarray:
    el, az = math.radians(elevation_deg), math.radians(azimuth_deg)
    return np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])


def step_map(
    params, controller, name: str, *, sizes=None, elevations=None, azimuth: float = 0.0,
    duration: float = 20.0, tolerance: float = 0.05, **sim,
) -> RocMap:
    """Survival of sharp steps from hover at the origin, size (m) by elevation (deg) at one azimuth."""
    sizes = np.geomspace(0.25, 64.0, 16) if sizes is None else np.asarray(sizes, dtype=float)
    elevations = np.linspace(-90.0, 90.0, 24) if elevations is None else np.asarray(elevations, dtype=float)
    cells = [(s, el) for s in sizes for el in elevations]
    references = [refs.Step(end=tuple(float(v) for v in s * _direction(el, azimuth))) for s, el in cells]
    ok, div, err, res = _fly(params, controller, references, None, duration, tolerance, **sim)
    shape = (len(sizes), len(elevations))
    return RocMap("step", name, "step size (m)", "elevation (deg)", sizes, elevations,
                  ok.reshape(shape), div.reshape(shape), err.reshape(shape),
                  np.full(len(elevations), np.nan),
                  {"azimuth_deg": azimuth, "duration": duration, "result": res, "rmse": res.metrics["rmse"].reshape(shape)})


def initial_condition_map(
    params, controller, name: str, *, tilts=None, speeds=None, duration: float = 20.0,
    tolerance: float = 0.05, **sim,
) -> RocMap:
    """Survival from an initial pitch (deg) and speed along x (m/s) at the origin, hover reference."""
    tilts = np.linspace(0.0, 80.0, 16) if tilts is None else np.asarray(tilts, dtype=float)
    speeds = np.linspace(0.0, 10.0, 16) if speeds is None else np.asarray(speeds, dtype=float)
    x0 = np.zeros((len(tilts) * len(speeds), 12))
    k = 0
    for a in tilts:
        for v in speeds:
            x0[k, 4], x0[k, 6] = math.radians(a), v
            k += 1
    ok, div, err, _ = _fly(params, controller, refs.Hover(), x0, duration, tolerance, n_vehicles=len(x0), **sim)
    shape = (len(tilts), len(speeds))
    return RocMap("initial", name, "initial tilt (deg)", "initial speed (m/s)", tilts, speeds,
                  ok.reshape(shape), div.reshape(shape), err.reshape(shape),
                  np.full(len(speeds), np.nan), {"duration": duration})


def refine_boundary(m: RocMap, params, controller, *, rounds: int = 2, points: int = 3, **sim) -> RocMap:
    """Bisect, per column, between the last surviving and the first failing row value (the
    first edge from the small end); every column's points of a round in one batched call."""
    lo = np.full(len(m.cols), np.nan)
    hi = np.full(len(m.cols), np.nan)
    for j in range(len(m.cols)):
        bad = np.flatnonzero(~m.survived[:, j])
        if bad.size and bad[0] > 0:
            lo[j], hi[j] = m.rows[bad[0] - 1], m.rows[bad[0]]
    duration, tol = m.extra.get("duration", 20.0), 0.05
    for _ in range(rounds):
        cols = np.flatnonzero(np.isfinite(lo))
        if not cols.size:
            break
        grid = {j: np.linspace(lo[j], hi[j], points + 2)[1:-1] for j in cols}
        cells = [(j, v) for j in cols for v in grid[j]]
        if m.kind == "step":
            az = m.extra["azimuth_deg"]
            references = [refs.Step(end=tuple(float(x) for x in v * _direction(m.cols[j], az))) for j, v in cells]
            ok, _, _, _ = _fly(params, controller, references, None, duration, tol, **sim)
        else:
            x0 = np.zeros((len(cells), 12))
            for k, (j, v) in enumerate(cells):
                x0[k, 4], x0[k, 6] = math.radians(v), m.cols[j]
            ok, _, _, _ = _fly(params, controller, refs.Hover(), x0, duration, tol, n_vehicles=len(x0), **sim)
        k = 0
        for j in cols:
            res = ok[k : k + points]
            vals = grid[j]
            k += points
            fail = np.flatnonzero(~res)
            if fail.size:
                hi[j] = vals[fail[0]]
                if fail[0] > 0:
                    lo[j] = vals[fail[0] - 1]
            else:
                lo[j] = vals[-1]
    boundary = np.where(np.isfinite(lo), 0.5 * (lo + hi), np.nan)
    return dataclasses.replace(m, boundary=boundary)
