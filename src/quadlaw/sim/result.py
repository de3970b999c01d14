"""Simulation results: an object with a status per vehicle, not a tuple.

Per vehicle a :class:`Status` (``ok``, ``diverged``) and a :class:`Reason` code say what
happened; ``message`` says it in words. A diverged run is data: :meth:`SimResult.raise_if_diverged`
turns it into a :class:`~quadlaw.errors.DivergedError` for callers that want an exception
(``simulate(..., throw=True)``).

``status`` is a NumPy *object* array whose elements are :class:`Status` members. ``Status``
is a ``str`` enum, so the string comparisons code has always used keep working, element-wise
and vectorized (``result.status == "ok"``, ``np.where(result.status == "diverged")``,
``list(result.status) == ["ok", ...]``), JSON and CSV see plain ``"ok"``, and
``result.status[i] is Status.OK`` holds. ``reason`` is a plain int64 array of :class:`Reason`
codes (an ``IntEnum`` compares equal to its code, so ``result.reason == Reason.TILT`` is
vectorized and the array saves without pickling; ``Reason(result.reason[i])`` names one).
"""

from __future__ import annotations

import dataclasses
import enum
import json
import operator
import os
import re
import string
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .. import units
from ..plant.conventions import STATE_NAMES, WRENCH_NAMES
from ..errors import DivergedError, ParameterError, ResultFileError
from .result_file import (COMPACT_FORMAT, FORMAT, METRIC_TABLE, PACKED_FORMAT, SERIES, TWO_RATE_FORMAT, Decimation,
                          compact, metric_table, pack, read_result_file)


class Status(enum.StrEnum):
    """Outcome of one vehicle's flight. A ``str``: ``Status.OK == "ok"``."""

    OK = "ok"
    DIVERGED = "diverged"  # stopped by a divergence bound (see Reason)
    CRASHED = "crashed"  # touched the floor faster than its crash speed (``floor=``)


class Reason(enum.IntEnum):
    """Why a vehicle was stopped: the codes of the compiled loop (``sim/_kernel.py`` REASON_*).

    UNKNOWN (-1) is never produced by the simulator: it marks a diverged vehicle loaded from a
    format-1 file whose message names no known reason.
    """

    UNKNOWN = -1
    NONE = 0
    NONFINITE = 1
    TILT = 2
    SINGULAR = 3
    SPEED = 4
    DISTANCE = 5
    CRASH = 6
    CONTROL = 7  # the controller's output (the wrench it commands) is not finite

    @property
    def label(self) -> str:
        """Lower-case name, as in tables and files (``"tilt"``)."""
        return self.name.lower()


REASON_TEXT = {
    Reason.NONFINITE: "the state is not finite",
    Reason.TILT: "the tilt acos(cos phi cos theta) exceeded {tilt:g} deg",
    Reason.SINGULAR: "|cos phi| fell below {cos_phi:g} (Z-X-Y Euler singularity at phi = +-90 deg)",
    Reason.SPEED: "the speed exceeded {speed:g} m/s",
    Reason.DISTANCE: "the distance from the origin exceeded {distance:g} m",
    Reason.CRASH: "it touched the floor faster than {crash_speed:g} m/s",
    Reason.CONTROL: "the controller's output (the commanded wrench) is not finite",
}

METRIC_NAMES = (
    "rmse", "iae", "max_error", "final_error", "time_limited", "time_saturated",
    "chattering_T", "chattering_tau", "peak_thrust", "rms_thrust", "peak_torque", "rms_torque",
    "n_limited",
)
METRIC_UNITS = units.METRICS  # the one source: quadlaw.units

# config entries that follow the "one shared entry or one per vehicle" convention of simulate
_ONE_OR_N = ("vehicle", "reference")
_PER_VEHICLE = "per_vehicle"  # config key: names of entries that are lists with one item per vehicle
_NUMBER = r"[-+]?(?:\d+\.?\d*(?:[eE][-+]?\d+)?|\.\d+(?:[eE][-+]?\d+)?|inf|nan)"


def _reason_pattern(template: str) -> re.Pattern:
    parts = []
    for literal, field, _, _ in string.Formatter().parse(template):
        parts.append(re.escape(literal))
        if field is not None:
            parts.append(_NUMBER)
    return re.compile("".join(parts))


_REASON_PATTERNS = [(code, _reason_pattern(text)) for code, text in REASON_TEXT.items()]


def reason_from_message(message: str) -> Reason:
    """The Reason a simulator message names (``"ok"`` -> NONE; no known text -> UNKNOWN).

    Used to read format-1 files, which stored only the message.
    """
    if message == Status.OK:
        return Reason.NONE
    tail = message.split(" because ", 1)[-1]
    for code, pattern in _REASON_PATTERNS:
        if pattern.fullmatch(tail):
            return code
    return Reason.UNKNOWN


def _as_status(value: Any, n: int) -> np.ndarray:
    """(n,) object array of Status members from strings or Status members."""
    arr = np.asarray(value)
    if arr.shape != (n,):
        raise ParameterError(f"status must have shape ({n},) (one per vehicle), got {arr.shape}")
    out = np.empty(n, dtype=object)
    if n == 0:
        return out
    if arr.dtype == object and all(type(s) is Status for s in arr):
        out[:] = arr
        return out
    names, inverse = np.unique(arr.astype(str), return_inverse=True)
    members = np.empty(names.size, dtype=object)
    for k, s in enumerate(names):
        try:
            members[k] = Status(s)
        except ValueError:
            known = ", ".join(m.value for m in Status)
            raise ParameterError(f"status must be one of {known}, got {str(s)!r}") from None
    out[:] = members[inverse.ravel()]
    return out


class _ReasonTable:
    """Which integers are Reason codes: table[c - offset] for offset <= c < offset + table.size."""

    def __init__(self) -> None:
        codes = [int(r) for r in Reason]
        self.offset = min(codes)
        self.table = np.zeros(max(codes) - self.offset + 1, dtype=bool)
        self.table[[c - self.offset for c in codes]] = True


_REASON_VALID = _ReasonTable()


def _as_reason(value: Any, n: int) -> np.ndarray:
    arr = np.asarray(value)
    if arr.shape != (n,):
        raise ParameterError(f"reason must have shape ({n},) (one per vehicle), got {arr.shape}")
    if arr.size and not np.issubdtype(arr.dtype, np.integer):
        raise ParameterError(f"reason must hold integer Reason codes, got dtype {arr.dtype}")
    codes = arr.astype(np.int64)
    lo, hi = _REASON_VALID.offset, _REASON_VALID.table.size + _REASON_VALID.offset
    bad = (codes < lo) | (codes >= hi)
    if not bad.any():  # a table look-up, far cheaper than np.isin: it runs on every simulate()
        bad = ~_REASON_VALID.table[codes - lo]
    if bad.any():
        raise ParameterError(f"reason must hold Reason codes {[int(r) for r in Reason]}, got {int(codes[bad][0])}")
    return codes


def _vehicle_index(idx: Any, n: int) -> np.ndarray:
    """Normalise an int, slice, bool mask or index array into an int64 index array."""
    if isinstance(idx, bool):
        raise ParameterError(f"idx must be an int, a slice, a bool mask or an index array, got {idx!r}")
    if isinstance(idx, (int, np.integer)):
        i = operator.index(idx)
        if not -n <= i < n:
            raise ParameterError(f"idx must be a vehicle index in [-{n}, {n}), got {i}")
        return np.array([i % n], dtype=np.int64)
    if isinstance(idx, slice):
        return np.arange(n, dtype=np.int64)[idx]
    arr = np.asarray(idx)
    if arr.ndim != 1:
        raise ParameterError(f"idx must be 1-D (a bool mask or an index array), got shape {arr.shape}")
    if arr.dtype == bool:
        if arr.shape != (n,):
            raise ParameterError(f"idx as a bool mask must have shape ({n},) (one per vehicle), got {arr.shape}")
        return np.flatnonzero(arr).astype(np.int64)
    if arr.size == 0:
        return np.zeros(0, dtype=np.int64)
    if not np.issubdtype(arr.dtype, np.integer):
        raise ParameterError(f"idx must hold integer vehicle indices, got dtype {arr.dtype}")
    if arr.min() < -n or arr.max() >= n:
        bad = arr[(arr < -n) | (arr >= n)][0]
        raise ParameterError(f"idx must hold vehicle indices in [-{n}, {n}), got {int(bad)}")
    return (arr % n).astype(np.int64)


def _per_vehicle_keys(config: dict[str, Any], n: int) -> list[str]:
    """Config entries that hold one item per vehicle."""
    keys = [k for k in config.get(_PER_VEHICLE, []) if k in config]
    for k in _ONE_OR_N:
        v = config.get(k)
        if k not in keys and isinstance(v, list) and n > 1 and len(v) == n:
            keys.append(k)
    return keys


def _mark_per_vehicle(config: dict[str, Any], keys: Sequence[str], n: int) -> None:
    """Record ``keys`` as per-vehicle, except where the one-or-N convention already says so."""
    explicit = [k for k in keys if not (k in _ONE_OR_N and n > 1)]
    config.pop(_PER_VEHICLE, None)
    if explicit:
        config[_PER_VEHICLE] = sorted(explicit)


@dataclasses.dataclass
class SimResult:
    """Outcome of :func:`quadlaw.simulate` for a batch of N vehicles.

    Attributes (S = number of logged samples; arrays are NaN after a vehicle diverged):

    t : (S,) s; state : (N, S, 12); wrench_cmd, wrench_applied : (N, S, 4) [N, N m];
    rotor_speed : (N, S, 4) rad/s or None (ideal actuators); quaternion : (N, S, 4) q_WB
    (scalar first) and body_rate : (N, S, 3) w_B rad/s on the SO(3) plant (else None; ``state``
    holds the Euler view there); attitude_cmd : (N, S, 3)
    [phi_c, theta_c, psi_c] rad; limit_flags : (N, S) int (bits: 1 vertical, 2 tilt,
    4 thrust, 8 angle clamp of the small-angle cascade on the commanded roll/pitch); reference : (S, 4, 5) shared or (N, S, 4, 5) per vehicle; final_state : (N, 12);
    status : (N,) object array of :class:`Status` (compares equal to ``"ok"``/``"diverged"``);
    message : list of N strings; t_diverged : (N,) s (NaN if not); metrics : dict of (N,)
    arrays (see METRIC_NAMES); config : what was run; reason : (N,) int64 :class:`Reason`
    codes (default: read from ``message``); seeds : per-vehicle SeedSequence spawn keys (N, k)
    (rows padded with -1 when results with keys of different lengths were concatenated) and
    ``seed_entropy``, one int, or a tuple of N ints after concatenating results of different
    root seeds (replay one vehicle alone with ``seed=[result.seed_sequence(i)]``);
    event_times : (N, E) s, when each of the flight's ``events`` fired (NaN: did not), or None
    without events; decimation : the columns read from a file that stored them at a coarser
    rate (:class:`quadlaw.sim.result_file.Decimation`; between their stored samples they are
    interpolated), or None.
    """

    t: np.ndarray
    state: np.ndarray | None
    wrench_cmd: np.ndarray | None
    wrench_applied: np.ndarray | None
    rotor_speed: np.ndarray | None
    attitude_cmd: np.ndarray | None
    limit_flags: np.ndarray | None
    reference: np.ndarray | None
    final_state: np.ndarray
    status: np.ndarray
    message: list[str]
    t_diverged: np.ndarray
    metrics: dict[str, np.ndarray]
    config: dict[str, Any]
    seed_entropy: int | tuple[int, ...] = 0
    spawn_keys: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 1), np.int64))
    reason: np.ndarray | None = None
    quaternion: np.ndarray | None = None
    body_rate: np.ndarray | None = None
    event_times: np.ndarray | None = None
    decimation: Decimation | None = None

    def __post_init__(self) -> None:
        n = self.n_vehicles
        self.message = list(self.message)
        if len(self.message) != n:
            raise ParameterError(f"message must have {n} entries (one per vehicle), got {len(self.message)}")
        self.status = _as_status(self.status, n)
        if self.event_times is not None:
            et = np.asarray(self.event_times, dtype=float)
            if et.ndim != 2 or et.shape[0] != n:
                raise ParameterError(f"event_times must have shape ({n}, E) (one row per vehicle), got {et.shape}")
            self.event_times = et
        if self.reason is None:
            cache: dict[str, Reason] = {}
            codes = np.zeros(n, dtype=np.int64)
            for i in np.flatnonzero(self.status != Status.OK):
                m = self.message[i]
                tail = m.split(" because ", 1)[-1]
                if tail not in cache:
                    cache[tail] = reason_from_message(m)
                codes[i] = cache[tail]
            self.reason = codes
        else:
            self.reason = _as_reason(self.reason, n)
        if isinstance(self.seed_entropy, (tuple, list, np.ndarray)):
            ent = tuple(int(e) for e in self.seed_entropy)
            if len(ent) != n:
                raise ParameterError(f"seed_entropy as a sequence must have {n} entries (one per vehicle), got {len(ent)}")
            self.seed_entropy = ent[0] if ent and all(e == ent[0] for e in ent) else ent
        else:
            self.seed_entropy = int(self.seed_entropy)

    # -- convenience ------------------------------------------------------------------------
    @property
    def n_vehicles(self) -> int:
        return int(self.final_state.shape[0])

    @property
    def success(self) -> np.ndarray:
        """(N,) bool: the vehicle did not diverge."""
        return self.status == Status.OK

    @property
    def diverged(self) -> np.ndarray:
        """(N,) bool: stopped by a divergence bound."""
        return self.status == Status.DIVERGED

    @property
    def state_names(self) -> tuple[str, ...]:
        """Names of the 12 columns of ``state`` and ``final_state`` (``quadlaw.plant.conventions``)."""
        return STATE_NAMES

    @property
    def quaternion_names(self) -> tuple[str, ...] | None:
        """("qw", "qx", "qy", "qz") on the SO(3) plant (``quaternion``'s columns), else None."""
        return None if self.quaternion is None else ("qw", "qx", "qy", "qz")

    @property
    def crashed(self) -> np.ndarray:
        """(N,) bool: touched the floor faster than its crash speed."""
        return self.status == Status.CRASHED

    def entropy_of(self, i: int) -> int:
        """Root seed entropy of vehicle i."""
        return self.seed_entropy if isinstance(self.seed_entropy, int) else self.seed_entropy[i]

    def seed_sequence(self, i: int) -> np.random.SeedSequence:
        """The SeedSequence of vehicle i, to replay it alone (``simulate(..., seed=[...])``)."""
        key = tuple(int(k) for k in self.spawn_keys[i] if k >= 0)
        return np.random.SeedSequence(self.entropy_of(i), spawn_key=key)

    def reference_of(self, i: int) -> np.ndarray:
        """(S, 4, 5) reference of vehicle i."""
        if self.reference is None:
            raise ParameterError("this result has no logged reference (save_every=0)")
        return self.reference if self.reference.ndim == 3 else self.reference[i]

    def position_error(self, i: int = 0) -> np.ndarray:
        """(S, 3) position minus reference position of vehicle i, m."""
        if self.state is None:
            raise ParameterError("this result has no logged states (save_every=0)")
        return self.state[i, :, 0:3] - self.reference_of(i)[:, 0:3, 0]

    def summary(self) -> str:
        """How many vehicles ran, diverged, and why (first ten), then what was flown and the
        metrics with their units (for a batch: mean, min and max over the vehicles that stayed
        ok; a diverged or crashed vehicle's NaN metrics never enter them)."""
        n_div = int(self.diverged.sum())
        n_crash = int(self.crashed.sum())
        lines = [f"{self.n_vehicles} vehicle(s), {n_div} diverged" + (f", {n_crash} crashed" if n_crash else "")]
        for i in np.flatnonzero(self.status != Status.OK)[:10]:
            lines.append(f"  vehicle {i}: {self.message[i]}")
        if n_div > 10:
            lines.append(f"  ... and {n_div - 10} more (see result.message)")
        lines.append(self._flown())
        rows = self._metric_rows()
        if rows:
            n_ok = int(np.sum(self.status == Status.OK))  # neither diverged nor crashed
            head = ("value",) if self.n_vehicles == 1 else ("mean", "min", "max")
            width = max(len(r[0]) for r in rows)
            over = "" if self.n_vehicles == 1 else f"   (over the {n_ok} vehicle(s) ok)"
            lines.append(f"  {'metric':<{width}}  {'unit':<7}" + "".join(f"{h:>11}" for h in head) + over)
            for name, unit, vals in rows:
                lines.append(f"  {name:<{width}}  {unit:<7}" + "".join(f"{v:>11.4g}" for v in vals))
        return "\n".join(lines)

    def _flown(self) -> str:
        """One line: controller, duration, time step, actuators (from the config)."""
        c = self.config
        parts = [str(c.get("controller", "?"))]
        if "duration" in c:
            parts.append(f"{float(c['duration']):g} s")
        if "dt" in c:
            parts.append(f"dt {1e3 * float(c['dt']):g} ms")
        if "control_period" in c and "dt" in c and c["control_period"] != c["dt"]:
            parts.append(f"control {1.0 / float(c['control_period']):g} Hz")
        if "actuators" in c:
            parts.append(f"{c['actuators']} actuators")
        return ", ".join(parts)

    def _metric_rows(self) -> list[tuple[str, str, tuple[float, ...]]]:
        """(name, unit, (value,) or (mean, min, max) over the vehicles ok) per metric."""
        ok = self.status == Status.OK
        rows = []
        for name, v in self.metrics.items():
            v = np.asarray(v, dtype=float)
            if self.n_vehicles == 1:
                rows.append((name, METRIC_UNITS.get(name, ""), (float(v[0]),)))
            elif ok.any():
                w = v[ok]
                rows.append((name, METRIC_UNITS.get(name, ""), (float(w.mean()), float(w.min()), float(w.max()))))
        return rows

    def __repr__(self) -> str:
        n, n_div = self.n_vehicles, int(self.diverged.sum())
        logged = f"{self.t.size} logged samples" if self.state is not None else "no time series (save_every=0)"
        return f"<SimResult: {n} vehicle(s), {self._flown()}, {n_div} diverged, {logged}>"

    def _repr_html_(self) -> str:
        """For notebooks: status, the metrics with units, and a small plot of vehicle 0."""
        import html

        n, n_div = self.n_vehicles, int(self.diverged.sum())
        esc = html.escape
        colour = "#2ca02c" if n_div == 0 else "#d62728"
        out = [f"<div><b>SimResult</b>: {n} vehicle(s), {esc(self._flown())}, "
               f'<span style="color:{colour}"><b>{n_div} diverged</b></span>']
        bad = np.flatnonzero(self.diverged)
        if bad.size:
            out.append("<ul>" + "".join(f"<li>vehicle {i}: {esc(self.message[i])}</li>" for i in bad[:5])
                       + (f"<li>... and {bad.size - 5} more</li>" if bad.size > 5 else "") + "</ul>")
        rows = self._metric_rows()
        if rows:
            head = ("value",) if n == 1 else ("mean", "min", "max")
            cap = "" if n == 1 else f"<caption>over the {n - n_div} vehicle(s) ok</caption>"
            out.append(f"<table>{cap}<tr><th>metric</th><th>unit</th>" + "".join(f"<th>{h}</th>" for h in head) + "</tr>")
            for name, unit, vals in rows:
                out.append(f"<tr><td>{esc(name)}</td><td>{esc(unit)}</td>"
                           + "".join(f'<td style="text-align:right">{v:.4g}</td>' for v in vals) + "</tr>")
            out.append("</table>")
        if self.state is not None and self.t.size > 1:
            from ..report.plots import png_base64, plot_result

            fig = plot_result(self, ("position", "error"), 0, panel_size=(2.6, 1.5))
            out.append(f'<img alt="position and error of vehicle 0" src="data:image/png;base64,{png_base64(fig)}"/>')
        out.append("</div>")
        return "".join(out)

    def plot(self, signals: Sequence[str] | str = ("position", "error", "attitude", "thrust", "torque"),
             vehicle: int = 0, ax: Any = None):
        """A matplotlib Figure of vehicle ``vehicle`` against time: any of ``position`` (with the
        reference), ``error``, ``attitude`` (with the commanded attitude), ``thrust``, ``torque``
        (see :mod:`quadlaw.report.plots`). ``ax``: Axes to draw into, one per panel (3 per
        signal, 1 for thrust), e.g. to overlay results; default a new figure. A result without
        logs (``save_every=0``) has nothing to plot: a ParameterError says so."""
        from ..report.plots import plot_result

        return plot_result(self, signals, vehicle, ax)

    def raise_if_diverged(self, max_listed: int = 5) -> None:
        """Raise :class:`~quadlaw.errors.DivergedError` if any vehicle is not ok.

        The message names the first ``max_listed`` such vehicles, each with its divergence
        time and reason; the exception carries all of them (``vehicles``, ``t_diverged``,
        ``reasons``) and this result (``result``).
        """
        if isinstance(max_listed, bool) or not isinstance(max_listed, (int, np.integer)) or max_listed < 1:
            raise ParameterError(f"max_listed must be an int >= 1, got {max_listed!r}")
        bad = np.flatnonzero(self.status != Status.OK)
        if bad.size == 0:
            return
        lines = [f"{bad.size} of {self.n_vehicles} vehicle(s) did not finish ok:"]
        for i in bad[:max_listed]:
            why = Reason(int(self.reason[i])).label
            lines.append(f"  vehicle {i} ({self.status[i]}, {why}) at t = {self.t_diverged[i]:.3f} s: {self.message[i]}")
        if bad.size > max_listed:
            lines.append(f"  ... and {bad.size - max_listed} more (see result.message)")
        raise DivergedError(
            "\n".join(lines), vehicles=bad, t_diverged=self.t_diverged[bad],
            reasons=[Reason(int(r)) for r in self.reason[bad]], result=self,
        )

    # -- batches ------------------------------------------------------------------------------
    _PER_VEHICLE_ARRAYS = (
        "state", "wrench_cmd", "wrench_applied", "rotor_speed", "attitude_cmd", "limit_flags",
        "final_state", "t_diverged", "reason", "quaternion", "body_rate", "event_times",
    )
    _LOGGED = (
        "state", "wrench_cmd", "wrench_applied", "rotor_speed", "attitude_cmd", "limit_flags", "reference",
        "quaternion", "body_rate",
    )

    def select(self, idx: int | slice | np.ndarray | Sequence[int]) -> SimResult:
        """The vehicles ``idx`` (an int, a slice, an (N,) bool mask or an index array) as a result.

        Every per-vehicle array, message, status, reason, seed and per-vehicle config entry is
        taken; a shared (S, 4, 5) reference stays shared, a per-vehicle one stays (n, S, 4, 5)
        even for one vehicle. An int keeps the batch axis (a result of one vehicle).
        ``SimResult.concat([r.select(a), r.select(b)])`` equals ``r.select(concatenate([a, b]))``.
        """
        n = self.n_vehicles
        ix = _vehicle_index(idx, n)
        arrays = {k: (None if getattr(self, k) is None else getattr(self, k)[ix]) for k in self._PER_VEHICLE_ARRAYS}
        ref = self.reference
        if ref is not None and ref.ndim == 4:
            ref = ref[ix]
        config = dict(self.config)
        keys = _per_vehicle_keys(config, n)
        for k in keys:
            config[k] = [config[k][i] for i in ix]
        _mark_per_vehicle(config, keys, ix.size)
        if "n_vehicles" in config:
            config["n_vehicles"] = int(ix.size)
        ent = self.seed_entropy if isinstance(self.seed_entropy, int) else tuple(self.seed_entropy[i] for i in ix)
        keys_rows = self.spawn_keys[ix] if self.spawn_keys.shape[0] == n else self.spawn_keys
        return SimResult(
            t=self.t, reference=ref, status=self.status[ix], message=[self.message[i] for i in ix],
            metrics={k: v[ix] for k, v in self.metrics.items()}, config=config,
            seed_entropy=ent, spawn_keys=keys_rows, decimation=self.decimation, **arrays,
        )

    @classmethod
    def concat(cls, results: Sequence[SimResult]) -> SimResult:
        """One result of the vehicles of ``results``, in order.

        They must share the logged time grid ``t``, the logged fields (each present in all or
        in none) and the metric names; otherwise a ParameterError names what differs. Seeds
        are kept per vehicle. Config entries equal in every part are kept; entries that differ
        (or are per vehicle in some part) become lists with one item per vehicle, listed in
        ``config["per_vehicle"]`` (``vehicle`` and ``reference`` follow simulate's convention:
        one shared entry, or one per vehicle); ``n_vehicles`` is the total.
        """
        parts = list(results)
        if not parts:
            raise ParameterError("results must hold at least one SimResult, got none")
        for j, r in enumerate(parts):
            if not isinstance(r, SimResult):
                raise ParameterError(f"results[{j}] must be a SimResult, got {type(r).__name__}")
        first = parts[0]
        for j, r in enumerate(parts[1:], start=1):
            if r.t.shape != first.t.shape or not np.array_equal(r.t, first.t):
                raise ParameterError(
                    f"results[{j}] has a different time grid t ({r.t.size} samples"
                    f"{f' to {r.t[-1]:g} s' if r.t.size else ''}) than results[0] ({first.t.size} samples"
                    f"{f' to {first.t[-1]:g} s' if first.t.size else ''}); concat needs the same t"
                )
            for k in cls._LOGGED:
                if (getattr(r, k) is None) != (getattr(first, k) is None):
                    has = "has" if getattr(r, k) is not None else "has no"
                    raise ParameterError(f"results[{j}] {has} logged {k}, unlike results[0]; concat needs the same fields")
            ev_r, ev_0 = r.event_times, first.event_times
            if (ev_r is None) != (ev_0 is None) or (ev_r is not None and ev_r.shape[1] != ev_0.shape[1]):
                raise ParameterError(f"results[{j}] has other events than results[0]; concat needs the same events")
            if r.decimation != first.decimation:
                raise ParameterError(f"results[{j}] was read with other decimated columns than results[0] "
                                     f"({r.decimation} against {first.decimation}); concat needs the same")
            if set(r.metrics) != set(first.metrics):
                diff = sorted(set(r.metrics) ^ set(first.metrics))
                raise ParameterError(f"results[{j}] has different metrics than results[0]: {', '.join(diff)}")
            if (r.spawn_keys.shape[0] == r.n_vehicles) != (first.spawn_keys.shape[0] == first.n_vehicles):
                raise ParameterError(f"results[{j}] records spawn_keys per vehicle and results[0] does not (or vice versa)")
        sizes = [r.n_vehicles for r in parts]
        n = sum(sizes)

        def cat(name: str) -> np.ndarray | None:
            vals = [getattr(r, name) for r in parts]
            return None if vals[0] is None else np.concatenate(vals, axis=0)

        arrays = {k: cat(k) for k in cls._PER_VEHICLE_ARRAYS}
        refs = [r.reference for r in parts]
        if refs[0] is None:
            ref = None
        elif all(x.ndim == 3 for x in refs) and all(np.array_equal(x, refs[0]) for x in refs):
            ref = refs[0]
        else:
            ref = np.concatenate(
                [x if x.ndim == 4 else np.broadcast_to(x, (m,) + x.shape) for x, m in zip(refs, sizes)], axis=0
            )
        status = np.concatenate([r.status for r in parts])
        # seeds: per-vehicle entropies and spawn keys padded with -1 to a common width
        ent = tuple(r.entropy_of(i) for r in parts for i in range(r.n_vehicles))
        if first.spawn_keys.shape[0] == first.n_vehicles:
            width = max(r.spawn_keys.shape[1] for r in parts)
            spawn = np.full((n, width), -1, dtype=np.int64)
            row = 0
            for r in parts:
                spawn[row : row + r.n_vehicles, : r.spawn_keys.shape[1]] = r.spawn_keys
                row += r.n_vehicles
        else:
            spawn = first.spawn_keys
        # config
        config: dict[str, Any] = {}
        per_vehicle: list[str] = []
        names = list(dict.fromkeys(k for r in parts for k in r.config if k != _PER_VEHICLE))
        per_part = [_per_vehicle_keys(r.config, r.n_vehicles) for r in parts]
        for k in names:
            if k == "n_vehicles":
                config[k] = n
                continue
            vals = [r.config.get(k) for r in parts]
            split = any(k in pv for pv in per_part)
            if not split and all(v == vals[0] for v in vals):
                config[k] = vals[0]
                continue
            items: list[Any] = []
            for r, v, pv in zip(parts, vals, per_part):
                if k in pv:
                    items.extend(v)
                elif k in _ONE_OR_N and isinstance(v, list) and len(v) == 1:
                    items.extend(v * r.n_vehicles)
                else:
                    items.extend([v] * r.n_vehicles)
            config[k] = items
            per_vehicle.append(k)
        _mark_per_vehicle(config, per_vehicle, n)
        return cls(
            t=first.t, reference=ref, status=status, message=[m for r in parts for m in r.message],
            metrics={k: np.concatenate([r.metrics[k] for r in parts]) for k in first.metrics},
            config=config, seed_entropy=ent or first.seed_entropy, spawn_keys=spawn,
            decimation=first.decimation, **arrays,
        )

    # -- tables -------------------------------------------------------------------------------
    def to_pandas(self):
        """Long table: one row per (vehicle, logged time) with states, wrenches and reference;
        ``frame.attrs["units"]`` maps each column to its unit (angles in rad, rates in rad/s);
        for a result read at two rates (``decimation``), ``frame.attrs["sample_period"]`` maps
        each column to the period it was stored at (s)."""
        import pandas as pd

        if self.state is None:
            raise ParameterError("this result has no time series (save_every=0); use metrics_frame()")
        N, S = self.state.shape[:2]
        cols: dict[str, np.ndarray] = {
            "vehicle": np.repeat(np.arange(N), S),
            "t": np.tile(self.t, N),
        }
        for c, name in enumerate(STATE_NAMES):
            cols[name] = self.state[:, :, c].ravel()
        for c, name in enumerate(WRENCH_NAMES):
            cols[f"{name}_cmd"] = self.wrench_cmd[:, :, c].ravel()
            cols[f"{name}_applied"] = self.wrench_applied[:, :, c].ravel()
        if self.rotor_speed is not None:
            for c in range(4):
                cols[f"omega{c + 1}"] = self.rotor_speed[:, :, c].ravel()
        if self.quaternion is not None:  # the SO(3) plant's attitude beside its Euler view
            for c, name in enumerate(("qw", "qx", "qy", "qz")):
                cols[name] = self.quaternion[:, :, c].ravel()
            for c, name in enumerate(("p", "q", "r")):
                cols[f"{name}_body"] = self.body_rate[:, :, c].ravel()
        for c, name in enumerate(("phi_c", "theta_c", "psi_c")):
            cols[name] = self.attitude_cmd[:, :, c].ravel()
        cols["limit_flags"] = self.limit_flags.ravel()
        ref = self.reference if self.reference.ndim == 4 else np.broadcast_to(self.reference, (N,) + self.reference.shape)
        for a, name in enumerate(("x", "y", "z", "psi")):
            cols[f"{name}_ref"] = ref[:, :, a, 0].ravel()
        df = pd.DataFrame(cols)
        df.attrs["units"] = units.known(df.columns)  # column -> unit (quadlaw.units)
        if self.decimation is not None:  # column -> the period (s) it was stored at
            df.attrs["sample_period"] = {c: p for c, p in self._column_periods().items() if c in df.columns}
        return df

    _COLUMN_NAMES = {  # a series' flattened column -> its to_pandas column
        "state": STATE_NAMES, "wrench_cmd": tuple(f"{n}_cmd" for n in WRENCH_NAMES),
        "wrench_applied": tuple(f"{n}_applied" for n in WRENCH_NAMES),
        "rotor_speed": ("omega1", "omega2", "omega3", "omega4"), "attitude_cmd": ("phi_c", "theta_c", "psi_c"),
        "quaternion": ("qw", "qx", "qy", "qz"), "body_rate": ("p_body", "q_body", "r_body"),
        "reference": {0: "x_ref", 5: "y_ref", 10: "z_ref", 15: "psi_ref"},
    }

    def sample_periods(self) -> dict[str, list[float]]:
        """Each logged series' period per column (trailing axes flattened), s: t's step, or
        ``decimation.every`` times it for the columns read from a coarser file. Needs evenly
        spaced t (at least two samples)."""
        if self.t.size < 2 or not np.allclose(np.diff(self.t), self.t[1] - self.t[0], rtol=1e-9, atol=0.0):
            raise ParameterError(f"sample_periods needs evenly spaced t with at least two samples, got {self.t.size} samples")
        step = float(self.t[1] - self.t[0])
        coarse = self.decimation.columns if self.decimation is not None else {}
        out = {}
        for name in SERIES:
            arr = getattr(self, name)
            if arr is None:
                continue
            width = int(np.prod(arr.shape[arr.ndim - (2 if name == "reference" else 1):]))
            slow = set(coarse.get(name, ()))
            out[name] = [round(step * (self.decimation.every if c in slow else 1), 12) for c in range(width)]
        return out

    def _column_periods(self) -> dict[str, float]:
        periods = self.sample_periods()
        out = {}
        for name, names in self._COLUMN_NAMES.items():
            for c, col in (names.items() if isinstance(names, dict) else enumerate(names)):
                if name in periods and c < len(periods[name]):
                    out[col] = periods[name][c]
        return out

    def metrics_frame(self):
        """One row per vehicle: status, reason, divergence time, running metrics, the firing time
        of each event (``event_<k>_t``, s; NaN: it did not fire) and the message.

        ``status`` holds the Status members (they print and compare as ``"ok"``...);
        ``reason`` the lower-case Reason names (``"none"``, ``"tilt"``...), readable in a CSV;
        ``frame.attrs["units"]`` maps each column to its unit.
        """
        import pandas as pd

        df = pd.DataFrame({k: v for k, v in self.metrics.items()})
        df.insert(0, "vehicle", np.arange(self.n_vehicles))
        df.insert(1, "status", self.status)
        df.insert(2, "reason", [Reason(int(r)).label for r in self.reason])
        df.insert(3, "t_diverged", self.t_diverged)
        if self.event_times is not None:  # when each event fired (s, NaN: did not)
            for e in range(self.event_times.shape[1]):
                df[f"event_{e}_t"] = self.event_times[:, e]
        df["message"] = self.message
        df.attrs["units"] = units.known(df.columns, units.METRICS)
        return df

    # -- files --------------------------------------------------------------------------------
    _ARRAYS = (
        "t", "state", "wrench_cmd", "wrench_applied", "rotor_speed", "attitude_cmd",
        "limit_flags", "reference", "final_state", "t_diverged", "spawn_keys", "reason",
        "quaternion", "body_rate", "event_times",
    )

    def save(self, path: str | os.PathLike, *, float32: bool = False,
             exact: Mapping[str, Sequence[int]] | None = None, packed: bool = False,
             decimate: Decimation | None = None) -> Path:
        """Write an ``.npz`` (NumPy's open zip-of-arrays format, metadata as JSON inside).

        Format ``quadlaw.SimResult/2``: the arrays of :attr:`_ARRAYS` (``reason`` as int64
        codes), ``metric_<name>`` arrays, and ``meta_json`` (status, message, config, seed
        entropy as a decimal string or a list of them, format tag). The file is written to a
        temporary name and renamed, so an existing file is never half-overwritten.

        float32 : store the time series (state, wrenches, rotor speeds, attitude commands,
            reference, quaternion, body rates) as float32, about half the bytes; they read back
            within 2^-24 relative, t, final states and metrics bit-identical (format 3,
            :mod:`quadlaw.sim.result_file`); a ``wrench_applied`` equal to ``wrench_cmd`` (ideal
            actuators) is then stored once.
        exact : array -> column indices (into its trailing axes, flattened; the reference's
            (4, 5) as output * 5 + derivative) kept bit for bit beside the float32 array, e.g.
            ``{"state": (0, 1, 2)}`` for the positions a figure is drawn from (format 3 too).
        packed : with ``float32`` or ``exact``, store each time series by byte planes, the
            differenced in time (format 4): about half the bytes of format 3 for smooth signals,
            every value read back as in format 3, but ``np.load`` alone sees the planes.
        decimate : with ``packed``, the columns stored only every ``decimate.every``-th logged
            sample and at the last (format 5, :class:`quadlaw.sim.result_file.Decimation`);
            reading interpolates between their stored samples, and ``meta_json["sample_period"]``
            gives each column's period. Default: the result's own ``decimation`` (a result read
            from such a file is saved at the rates it was read at, never as if it were finer).
        """
        for flag, value in (("float32", float32), ("packed", packed)):
            if not isinstance(value, bool):
                raise ParameterError(f"{flag} must be True or False, got {value!r}")
        if packed and not (float32 or exact):
            raise ParameterError("packed=True needs float32=True or exact columns (it packs the compact format 3)")
        exact = dict(exact or {})
        for name, cols in exact.items():
            if name not in SERIES:
                raise ParameterError(f"exact keys must be time series ({', '.join(SERIES)}), got {name!r}")
            arr = getattr(self, name)
            if arr is None:  # not logged (rotor speeds under ideal actuators): nothing to keep
                exact[name] = ()
                continue
            width = int(np.prod(arr.shape[arr.ndim - (2 if name == "reference" else 1):]))
            if isinstance(cols, (str, bytes)) or not all(isinstance(c, (int, np.integer)) and not isinstance(c, bool)
                                                       and 0 <= c < width for c in cols):
                raise ParameterError(f"exact[{name!r}] must be column indices in 0..{width - 1}, got {cols!r}")
            exact[name] = tuple(int(c) for c in cols)
        decimate = self._check_decimate(self.decimation if decimate is None else decimate, exact, packed)
        path = Path(path)
        if path.suffix != ".npz":
            path = path.with_suffix(".npz")
        arrays = {k: getattr(self, k) for k in self._ARRAYS if getattr(self, k) is not None}
        extra: dict[str, Any] = {}
        if decimate is not None:  # format 5 is packed (a result read at two rates is saved so too)
            packed = True
        if float32 or exact or decimate is not None:
            arrays, extra = compact(arrays, float32, exact, for_packing=packed, decimate=decimate)
            if packed:
                extra["packed"] = pack(arrays)
            if decimate is not None:
                extra["sample_period"] = dataclasses.replace(self, decimation=decimate).sample_periods()
        table, in_table = metric_table(self.metrics) if decimate is not None else (None, [])
        if table is not None:
            arrays[METRIC_TABLE] = table
            extra["metrics_table"] = in_table
        for k, v in self.metrics.items():
            if k not in in_table:
                arrays[f"metric_{k}"] = v
        ent = self.seed_entropy
        meta = {
            "status": [str(s) for s in self.status],
            "message": self.message,
            "config": self.config,
            "seed_entropy": str(ent) if isinstance(ent, int) else [str(e) for e in ent],
            "format": (TWO_RATE_FORMAT if decimate is not None else PACKED_FORMAT if packed
                       else COMPACT_FORMAT if extra else FORMAT),
            **extra,
        }
        arrays["meta_json"] = np.frombuffer(json.dumps(meta, default=str).encode(), dtype=np.uint8)
        from .._files import atomic_path

        with atomic_path(path) as tmp:  # the temporary keeps the .npz suffix (numpy would add one)
            np.savez_compressed(tmp, **arrays)
        return path

    def _check_decimate(self, decimate: Decimation | None, exact: Mapping[str, Sequence[int]],
                        packed: bool) -> Decimation | None:
        """``decimate`` checked against this result's series, None if it names none of them."""
        if decimate is None:
            return None
        if not isinstance(decimate, Decimation):
            raise ParameterError(f"decimate must be a quadlaw.sim.result_file.Decimation, got {type(decimate).__name__}")
        cols = {k: c for k, c in decimate.columns.items() if getattr(self, k) is not None}
        if not cols:
            return None
        if self.decimation is None and not packed:
            raise ParameterError("decimate needs packed=True and float32=True (it is format 5, format 4 at two rates)")
        if self.t.size < 2:  # nothing to thin
            return None
        if not np.allclose(np.diff(self.t), self.t[1] - self.t[0], rtol=1e-9, atol=0.0):
            raise ParameterError("decimate needs evenly spaced logged times t")
        for name, c in cols.items():
            arr = getattr(self, name)
            width = int(np.prod(arr.shape[arr.ndim - (2 if name == "reference" else 1):]))
            if max(c) >= width:
                raise ParameterError(f"decimate.columns[{name!r}] must be column indices in 0..{width - 1}, got {c!r}")
            both = sorted(set(c) & set(exact.get(name, ())))
            if both:
                raise ParameterError(f"decimate.columns[{name!r}] and exact[{name!r}] both name columns {both}: "
                                     "a column is stored bit for bit or at the coarse rate, not both")
        return Decimation(decimate.every, cols)

    @classmethod
    def load(cls, path: str | os.PathLike) -> SimResult:
        """Read a file written by :meth:`save` (format 2, its compact form 3, packed form 4 or
        form 5 at two rates, or format 1 of earlier versions). Format 5's coarse columns read
        back at every logged time, interpolated between their stored samples; the result's
        ``decimation`` names them.

        Format-1 files have no reason codes: they are read from the messages (NONE for ok
        vehicles, the code whose text the message gives for diverged ones, UNKNOWN if none).
        A file that is not one of ours, is truncated, or whose format tag, keys, shapes or
        dtypes do not agree raises :class:`quadlaw.errors.ResultFileError` naming the file.
        """
        meta, get, metrics = read_result_file(path, cls._ARRAYS)
        ent = meta["seed_entropy"]
        try:
            return cls(
                t=get["t"], state=get["state"], wrench_cmd=get["wrench_cmd"],
                wrench_applied=get["wrench_applied"], rotor_speed=get["rotor_speed"],
                attitude_cmd=get["attitude_cmd"], limit_flags=get["limit_flags"],
                reference=get["reference"], final_state=get["final_state"],
                status=np.array(meta["status"], dtype=str).reshape(-1), message=list(meta["message"]),
                t_diverged=get["t_diverged"], metrics=metrics, config=meta["config"],
                seed_entropy=int(ent) if isinstance(ent, str) else tuple(int(e) for e in ent),
                spawn_keys=get["spawn_keys"] if get["spawn_keys"] is not None else np.zeros((0, 1), np.int64),
                reason=get["reason"], quaternion=get["quaternion"], body_rate=get["body_rate"],
                event_times=get["event_times"],
                decimation=(Decimation(meta["coarse_every"], meta["coarse"])
                            if meta["format"] == TWO_RATE_FORMAT and meta.get("coarse") else None),
            )
        except ParameterError as exc:  # a status or reason the result itself refuses
            raise ResultFileError(f"{os.fspath(path)}: not a readable quadlaw result ({exc})") from None
