"""Reading a saved :class:`quadlaw.SimResult` back, checked: a file that is empty, truncated,
foreign or inconsistent is refused with one :class:`ResultFileError` naming the file and what
is wrong, before any result is built.

Layout of a file (format 2; format 1 lacks ``reason``), N vehicles, T logged samples::

    t (T,) float            state (N, T, 12)        wrench_cmd, wrench_applied, rotor_speed (N, T, 4)
    attitude_cmd (N, T, 3)  limit_flags (N, T) int  reference (T, 4, 5) or (N, T, 4, 5)
    quaternion (N, T, 4)    body_rate (N, T, 3)     final_state (N, 12)   t_diverged (N,)
    reason (N,) int         spawn_keys (N, k) int   metric_<name> (N,)    meta_json (bytes)
    event_times (N, E)      (a flight with E events)

Format 3 is format 2 made compact (``SimResult.save(path, float32=True, exact=...)``): the
time series (the arrays with a T axis) are stored as float32, save the columns named in
``meta_json["exact"]`` (array -> indices into its trailing axes, flattened: ``state`` column
2 is z, ``reference`` (4, 5) index 10 is z and 11 is dz/dt), which are also stored bit for bit
as ``exact_<array>`` (float64, the columns in that order: for an array of
``meta_json["exact_residual"]`` the difference value - float32(value), exact, which packs
smaller; else the values); ``meta_json["same_as"]`` names an
array stored once for two that are equal (``wrench_applied`` under ideal actuators is
``wrench_cmd``). The time series are stored in Fortran order (each channel's samples
contiguous, which packs better; ``np.load`` gives the same shapes and values). Reading upcasts
to float64 in C order and puts the exact columns back, so an exact
column reads back bit-identical and any other within float32's rounding (2^-24 relative).
Evenly spaced times are ``meta_json["t_rule"]`` (``t = start + arange(n) * step``, kept
only when that gives ``t`` bit for bit) instead of an array.
``np.load`` alone sees the float32 arrays and the exact columns beside them.

Format 4 is format 3 packed for the compressor (``SimResult.save(..., packed=True)``): the
exact columns are stored as their values (no residuals) and their float32 copies as zeros;
each float time series and exact column is stored as a ``uint8`` array of shape (itemsize,
count), its bytes split into planes (the first byte of every number, then the second, ...)
with the time axis innermost, its bit patterns as integers differenced along time ``order``
times (3 for float32, 5 for float64; wrapping, so exact for any bits, NaN and inf included).
Smooth signals then give planes of nearly constant bytes, which deflate packs to about half
of format 3's bytes (``benchmarks/result_files.py``). ``meta_json["packed"]`` holds,
per packed array, its dtype, shape, time axis and order; reading undoes both steps bit for
bit, then reads the file as format 3. ``np.load`` alone sees the planes.

Format 5 is format 4 at two rates (``SimResult.save(..., decimate=Decimation(every, columns))``):
the columns named in ``meta_json["coarse"]`` (array -> indices, as ``exact``) are stored only
every ``meta_json["coarse_every"]``-th logged sample and at the last one
(:func:`coarse_indices`), as ``coarse_<array>`` (the columns in that order, float32 or float64
as the series, packed), their places in the series as zeros. ``meta_json["sample_period"]``
gives every series' period per column (s). Reading puts the stored samples back where they
were taken and fills the samples between two of them on the straight line between them (by
sample number), so a coarse column reads back at every logged time, as in format 4 at its
stored samples and interpolated between them; ``SimResult.decimation`` says which columns.
Its float64 metrics are one array ``metrics_table`` (M, N), row k the metric named
``meta_json["metrics_table"][k]`` (one zip entry instead of M: each costs about 200 bytes).
"""

from __future__ import annotations

import dataclasses
import json
import os
import re
import zipfile
import zlib
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..errors import ResultFileError

FORMAT = "quadlaw.SimResult/2"
COMPACT_FORMAT = "quadlaw.SimResult/3"
PACKED_FORMAT = "quadlaw.SimResult/4"
TWO_RATE_FORMAT = "quadlaw.SimResult/5"
FORMATS = ("quadlaw.SimResult/1", FORMAT, COMPACT_FORMAT, PACKED_FORMAT, TWO_RATE_FORMAT)
_PACKED = (PACKED_FORMAT, TWO_RATE_FORMAT)
METRIC_TABLE = "metrics_table"  # format 5: the float64 metrics, one row each, named by meta_json["metrics_table"]
SERIES = ("state", "wrench_cmd", "wrench_applied", "rotor_speed", "attitude_cmd", "reference", "quaternion",
          "body_rate")  # the float arrays with a time axis, which format 3 may store as float32
_SHAREABLE = {"wrench_applied": "wrench_cmd"}  # stored once when equal
_REQUIRED = ("t", "final_state", "t_diverged")
_META_KEYS = ("status", "message", "config", "seed_entropy", "format")

# name -> (shape with "N", "T" or an int per axis, dtype kinds allowed)
_FLOAT, _INT = "f", "iu"
_LAYOUT: dict[str, tuple[tuple[Any, ...], str]] = {
    "t": (("T",), _FLOAT),
    "state": (("N", "T", 12), _FLOAT),
    "wrench_cmd": (("N", "T", 4), _FLOAT),
    "wrench_applied": (("N", "T", 4), _FLOAT),
    "rotor_speed": (("N", "T", 4), _FLOAT),
    "attitude_cmd": (("N", "T", 3), _FLOAT),
    "limit_flags": (("N", "T"), _INT),
    "quaternion": (("N", "T", 4), _FLOAT),
    "body_rate": (("N", "T", 3), _FLOAT),
    "final_state": (("N", 12), _FLOAT),
    "t_diverged": (("N",), _FLOAT),
    "reason": (("N",), _INT),
    "event_times": (("N", "E"), _FLOAT),
}
_ERRORS = (OSError, EOFError, ValueError, KeyError, zipfile.BadZipFile, zlib.error, UnicodeDecodeError)


def _fail(path: str, what: str) -> ResultFileError:
    return ResultFileError(f"{path}: not a readable quadlaw result file: {what}")


def _shape_rule(shape: tuple[Any, ...], n: int, t: int, value: np.ndarray | None = None) -> tuple[int, ...]:
    """The shape an array must have; "E" (the number of events) is the array's own."""
    return tuple(
        n if a == "N" else t if a == "T" else (value.shape[k] if a == "E" and value is not None and value.ndim > k else a)
        for k, a in enumerate(shape)
    )


Arrays = dict[str, np.ndarray | None]


@dataclasses.dataclass(frozen=True)
class Decimation:
    """The columns of a result's series that its file stores every ``every``-th logged sample
    (format 5; the last sample is stored too).

    every : int >= 2, the stride along the logged samples (10 with a 10 ms log: every 100 ms).
    columns : array name -> column indices into its trailing axes, flattened (the reference's
        (4, 5) as output * 5 + derivative, as ``exact``)."""

    every: int
    columns: dict[str, tuple[int, ...]]

    def __post_init__(self) -> None:
        from ..errors import ParameterError

        if isinstance(self.every, bool) or not isinstance(self.every, (int, np.integer)) or self.every < 2:
            raise ParameterError(f"Decimation.every must be an int >= 2 (logged samples per stored one), got {self.every!r}")
        if not isinstance(self.columns, Mapping):
            raise ParameterError(f"Decimation.columns must map series names to column indices, got {type(self.columns).__name__}")
        cols: dict[str, tuple[int, ...]] = {}
        for name, c in self.columns.items():
            if name not in SERIES:
                raise ParameterError(f"Decimation.columns keys must be time series ({', '.join(SERIES)}), got {name!r}")
            if isinstance(c, (str, bytes)) or not all(isinstance(k, (int, np.integer)) and not isinstance(k, bool)
                                                     and k >= 0 for k in c):
                raise ParameterError(f"Decimation.columns[{name!r}] must be column indices >= 0, got {c!r}")
            if len(set(c)) != len(c):
                raise ParameterError(f"Decimation.columns[{name!r}] names a column twice: {c!r}")
            if c:
                cols[name] = tuple(sorted(int(k) for k in c))
        object.__setattr__(self, "every", int(self.every))
        object.__setattr__(self, "columns", cols)


def coarse_indices(n_t: int, every: int) -> np.ndarray:
    """The logged samples a coarse column stores: 0, every, 2 every, ... and the last (n_t - 1)."""
    idx = np.arange(0, n_t, every)
    if n_t and idx[-1] != n_t - 1:
        idx = np.append(idx, n_t - 1)
    return idx


def upsample(coarse: np.ndarray, idx: np.ndarray, n_t: int) -> np.ndarray:
    """(..., n_t, k) from the samples ``coarse`` (..., len(idx), k) taken at ``idx``: the stored
    values where they were taken, the straight line between two of them (by sample number) elsewhere."""
    if idx.size < 2:
        return np.repeat(coarse, n_t, axis=-2) if idx.size else coarse[..., :0, :]
    j = np.arange(n_t)
    k = np.clip(np.searchsorted(idx, j, side="right") - 1, 0, idx.size - 2)
    w = ((j - idx[k]) / (idx[k + 1] - idx[k]))[:, None]
    a, b = coarse[..., k, :], coarse[..., k + 1, :]
    with np.errstate(invalid="ignore", over="ignore"):
        out = a + w * (b - a)
    out[..., idx, :] = coarse  # bit for bit where stored (also for inf or NaN neighbours)
    return out


def _read_arrays(path: str, names: Sequence[str]) -> tuple[dict[str, Any], Arrays, dict[str, np.ndarray]]:
    try:
        if os.path.getsize(path) == 0:
            raise _fail(path, "the file is empty")
        with open(path, "rb") as fh:
            magic = fh.read(4)
        if magic != b"PK\x03\x04":
            raise _fail(path, "not an .npz archive (no zip header)")
        with np.load(path, allow_pickle=False) as z:
            files = set(z.files)
            if "meta_json" not in files:
                raise _fail(path, f"no meta_json entry (holds {', '.join(sorted(files)) or 'nothing'}); "
                                  "not written by SimResult.save")
            raw_meta = z["meta_json"]
            arrays = {k: (z[k] if k in files else None) for k in names}
            arrays.update({k: z[k] for k in sorted(files) if k.startswith(("exact_", "coarse_"))})
            metrics = {k[len("metric_"):]: z[k] for k in sorted(files) if k.startswith("metric_")}
            if METRIC_TABLE in files:  # (format 5: the float64 metrics in one array, split below)
                arrays[METRIC_TABLE] = z[METRIC_TABLE]
    except ResultFileError:
        raise
    except (FileNotFoundError, IsADirectoryError, PermissionError):
        raise  # the OS's own message names the file
    except _ERRORS as exc:
        msg = " ".join(str(exc).split()) or type(exc).__name__
        raise _fail(path, f"truncated or damaged ({type(exc).__name__}: {msg})") from None
    if raw_meta.dtype != np.uint8 or raw_meta.ndim != 1:
        raise _fail(path, f"meta_json must be a 1-D uint8 array, got {raw_meta.dtype} {raw_meta.shape}")
    try:
        meta = json.loads(raw_meta.tobytes().decode("utf-8"))
    except (UnicodeDecodeError, ValueError) as exc:
        raise _fail(path, f"meta_json is not JSON ({exc})") from None
    if not isinstance(meta, dict):
        raise _fail(path, f"meta_json must be a JSON object, got {type(meta).__name__}")
    return meta, arrays, metrics


def _check_meta(path: str, meta: dict[str, Any]) -> None:
    fmt = meta.get("format")
    if fmt not in FORMATS:
        m = re.fullmatch(r"quadlaw\.SimResult/(\d+)", fmt) if isinstance(fmt, str) else None
        hint = " (written by a newer quadlaw: upgrade to read it)" if m and int(m.group(1)) > max(int(f.rsplit("/", 1)[1]) for f in FORMATS) else ""
        raise _fail(path, f"format must be one of {', '.join(FORMATS)}, got {fmt!r}{hint}")
    missing = [k for k in _META_KEYS if k not in meta]
    if missing:
        raise _fail(path, f"meta_json lacks {', '.join(missing)}")
    for key in ("status", "message"):
        if not isinstance(meta[key], list) or not all(isinstance(v, str) for v in meta[key]):
            raise _fail(path, f"meta_json {key} must be a list of strings")
    if not isinstance(meta["config"], dict):
        raise _fail(path, f"meta_json config must be an object, got {type(meta['config']).__name__}")
    ent = meta["seed_entropy"]
    digits = [ent] if isinstance(ent, str) else ent if isinstance(ent, list) else None
    if not digits or not all(isinstance(e, str) and e.isdigit() for e in digits):
        raise _fail(path, f"meta_json seed_entropy must be a decimal string or a list of them, got {ent!r:.60}")


def _check_arrays(path: str, meta: dict[str, Any], arrays: Arrays, metrics: dict[str, np.ndarray]) -> None:
    missing = [k for k in _REQUIRED if arrays.get(k) is None]
    if missing:
        raise _fail(path, f"missing array(s) {', '.join(missing)}")
    if meta["format"] != FORMATS[0] and arrays.get("reason") is None:
        raise _fail(path, "missing array reason (formats 2 and 3 store one reason code per vehicle)")
    n = len(meta["status"])
    if len(meta["message"]) != n:
        raise _fail(path, f"meta_json has {n} status entries but {len(meta['message'])} messages")
    t = arrays["t"]
    if t.ndim != 1:
        raise _fail(path, f"t must have shape (T,), got {t.shape}")
    n_t = t.shape[0]
    for name, value in arrays.items():
        if value is None or name not in _LAYOUT:
            continue
        shape, kinds = _LAYOUT[name]
        want = _shape_rule(shape, n, n_t, value)
        if value.dtype.kind not in kinds:
            raise _fail(path, f"{name} must have dtype {'float' if kinds == _FLOAT else 'int'}, got {value.dtype}")
        if value.shape != want:
            raise _fail(path, f"{name} must have shape {want} (N = {n} vehicles, T = {n_t} samples), got {value.shape}")
    ref = arrays.get("reference")
    if ref is not None:
        if ref.dtype.kind != "f":
            raise _fail(path, f"reference must have dtype float, got {ref.dtype}")
        if ref.shape not in ((n_t, 4, 5), (n, n_t, 4, 5)):
            raise _fail(path, f"reference must have shape ({n_t}, 4, 5) or ({n}, {n_t}, 4, 5), got {ref.shape}")
    keys = arrays.get("spawn_keys")
    if keys is not None:
        if keys.dtype.kind not in _INT or keys.ndim != 2 or keys.shape[0] not in (0, n):
            raise _fail(path, f"spawn_keys must be an int array of shape ({n}, k), got {keys.dtype} {keys.shape}")
    for name, value in metrics.items():
        if value.dtype.kind not in "iuf" or value.shape != (n,):
            raise _fail(path, f"metric_{name} must be a number per vehicle, shape ({n},), got {value.dtype} {value.shape}")


def compact(arrays: Arrays, float32: bool, exact: dict[str, tuple[int, ...]],
            for_packing: bool = False, decimate: Decimation | None = None) -> tuple[dict[str, np.ndarray], dict]:
    """The arrays of format 3 and the meta_json entries that undo them (see the module doc).

    for_packing : the exact columns as values (never residuals) and their float32 copies
        zeros (format 4: a differenced value packs smaller than a residual beside its copy).
    decimate : the columns stored at the coarse rate (format 5, with ``for_packing``)."""
    out = {k: v for k, v in arrays.items() if v is not None}
    coarse = {k: c for k, c in (decimate.columns if decimate else {}).items() if k in out}
    same = {k: src for k, src in _SHAREABLE.items()
            if k in out and src in out and k not in coarse and src not in coarse
            and np.array_equal(out[k], out[src], equal_nan=True)}
    for k in same:
        del out[k]
    kept: dict[str, list[int]] = {}
    residual: list[str] = []
    with np.errstate(over="ignore"):  # beyond float32: inf there (an exact column keeps the value)
        low = {name: out[name].astype(np.float32) for name in SERIES
               if float32 and name in out and out[name].dtype == np.float64}
    for name, cols in exact.items():
        if name not in out or not cols:
            continue
        v = out[name]
        flat = v.reshape(_flat_shape(name, v.shape))
        cut = np.ascontiguousarray(flat[..., list(cols)], dtype=np.float64)
        kept[name] = [int(c) for c in cols]
        if name in low and for_packing:
            low_flat = low[name].reshape(flat.shape)
            low_flat[..., list(cols)] = 0.0  # reading puts the values back over these zeros
            low[name] = low_flat.reshape(v.shape)
        elif name in low:  # the difference to the float32 value: half its bits are zeros, it packs smaller
            base = low[name].reshape(flat.shape)[..., list(cols)].astype(np.float64)
            with np.errstate(invalid="ignore", over="ignore"):
                diff = cut - base
                if np.array_equal(base + diff, cut, equal_nan=True):  # (not so for inf or beyond float32)
                    cut = diff
                    residual.append(name)
        out[f"exact_{name}"] = cut
    out.update(low)
    if coarse:
        idx = coarse_indices(out["t"].shape[0], decimate.every)
        for name, cols in coarse.items():
            v = out[name] if name in low else out[name].copy()
            flat = v.reshape(_flat_shape(name, v.shape))
            out[f"coarse_{name}"] = np.ascontiguousarray(flat[..., list(cols)][..., idx, :])
            flat[..., list(cols)] = 0.0  # reading puts the samples back over these zeros
            out[name] = flat.reshape(v.shape)
    for name in [*SERIES, *(f"exact_{n}" for n in kept), *(f"coarse_{n}" for n in coarse)]:  # time-contiguous: each channel packs better
        if name in out:
            out[name] = np.asfortranarray(out[name])
    rule: dict[str, Any] = {}
    t = out.get("t")
    if t is not None and t.ndim == 1 and t.size > 2:  # evenly spaced: three numbers instead of T
        start, step = float(t[0]), float(t[1] - t[0])
        if np.array_equal(_even(start, step, t.size), t):
            rule = {"start": start, "step": step, "n": int(t.size)}
            del out["t"]
    extra = {"float32": bool(float32), "exact": kept, "exact_residual": residual, "same_as": same, "t_rule": rule}
    if coarse:
        extra.update(coarse={k: list(c) for k, c in coarse.items()}, coarse_every=decimate.every)
    return out, extra


def _flat_shape(name: str, shape: tuple[int, ...]) -> tuple[int, ...]:
    """A series' shape with its trailing axes flattened into one (the reference's (4, 5) into 20),
    the columns that ``exact`` indexes; written out, so an empty series (T = 0) reshapes too."""
    k = len(shape) - (2 if name == "reference" else 1)
    return (*shape[:k], int(np.prod(shape[k:])))


def _even(start: float, step: float, n: int) -> np.ndarray:
    return start + np.arange(n) * step


def _expand(path: str, meta: dict[str, Any], arrays: Arrays) -> None:
    """Undo :func:`compact` in place: float64 again, the exact columns back, shared arrays."""
    exact = meta.get("exact", {})
    same = meta.get("same_as", {})
    residual = meta.get("exact_residual", [])
    if not isinstance(exact, dict) or not isinstance(same, dict) or not isinstance(residual, list):
        raise _fail(path, "meta_json exact and same_as must be objects, exact_residual a list")
    for name in [*SERIES, *(k for k in arrays if k.startswith(("exact_", "coarse_")))]:  # float64, C order again
        v = arrays.get(name)
        if v is not None and v.dtype.kind == "f":
            arrays[name] = np.ascontiguousarray(v, dtype=np.float64)
    for name, cols in exact.items():
        v, cut = arrays.get(name), arrays.pop(f"exact_{name}", None)
        if name not in SERIES or v is None or cut is None:
            raise _fail(path, f"meta_json exact names {name!r}, which the file does not hold with exact_{name}")
        flat = v.reshape(_flat_shape(name, v.shape))
        if (not isinstance(cols, list) or cut.shape != flat.shape[:-1] + (len(cols),)
                or not all(isinstance(c, int) and 0 <= c < flat.shape[-1] for c in cols)):
            raise _fail(path, f"exact_{name} {cut.shape} does not match {name} {v.shape} and columns {cols!r:.60}")
        if name in residual:  # exact_<name> holds value - float32(value)
            cut = flat[..., cols] + cut
        flat[..., cols] = cut  # a view of arrays[name]
    rule = meta.get("t_rule") or {}
    coarse = meta.get("coarse", {}) if meta["format"] == TWO_RATE_FORMAT else {}
    every = meta.get("coarse_every")
    if not isinstance(coarse, dict) or (coarse and (isinstance(every, bool) or not isinstance(every, int) or every < 2)):
        raise _fail(path, f"meta_json coarse must be an object and coarse_every an int >= 2, got {every!r:.40}")
    if rule:
        if (not isinstance(rule, dict) or set(rule) != {"start", "step", "n"} or not isinstance(rule["n"], int)
                or rule["n"] < 0 or not all(isinstance(rule[k], (int, float)) for k in ("start", "step"))):
            raise _fail(path, f"meta_json t_rule must be {{start, step, n}}, got {rule!r:.80}")
        arrays["t"] = _even(float(rule["start"]), float(rule["step"]), rule["n"])
    for name, cols in coarse.items():
        v, cut = arrays.get(name), arrays.pop(f"coarse_{name}", None)
        if name not in SERIES or v is None or cut is None or arrays.get("t") is None:
            raise _fail(path, f"meta_json coarse names {name!r}, which the file does not hold with coarse_{name}")
        flat = v.reshape(_flat_shape(name, v.shape))
        idx = coarse_indices(flat.shape[-2], every)
        if (not isinstance(cols, list) or cut.shape != flat.shape[:-2] + (idx.size, len(cols))
                or not all(isinstance(c, int) and 0 <= c < flat.shape[-1] for c in cols)):
            raise _fail(path, f"coarse_{name} {cut.shape} does not match {name} {v.shape}, columns {cols!r:.60} "
                              f"and every {every}th sample")
        flat[..., cols] = upsample(cut, idx, flat.shape[-2])  # a view of arrays[name]
    for name, src in same.items():
        if _SHAREABLE.get(name) != src or arrays.get(src) is None:
            raise _fail(path, f"meta_json same_as {name!r}: {src!r} is not an array of the file that it may share")
        arrays[name] = arrays[src].copy()


def metric_table(metrics: dict[str, np.ndarray]) -> tuple[np.ndarray | None, list[str]]:
    """(the (M, N) table of the float64 metrics, their names) for format 5; (None, []) if none."""
    names = [k for k, v in metrics.items() if np.asarray(v).dtype == np.float64 and np.ndim(v) == 1]
    if not names:
        return None, []
    return np.stack([np.asarray(metrics[k]) for k in names]), names


def _split_metric_table(path: str, meta: dict[str, Any], table: np.ndarray, metrics: dict[str, np.ndarray]) -> None:
    names = meta.get("metrics_table")
    if (not isinstance(names, list) or not all(isinstance(n, str) for n in names) or table.dtype != np.float64
            or table.ndim != 2 or table.shape[0] != len(names)):
        raise _fail(path, f"metrics_table {table.dtype} {table.shape} does not match meta_json metrics_table {names!r:.60}")
    clash = sorted(set(names) & set(metrics))
    if clash:
        raise _fail(path, f"metrics_table and metric_<name> arrays both hold {', '.join(clash)}")
    metrics.update({n: table[k] for k, n in enumerate(names)})


def read_result_file(path: str | os.PathLike, names: Sequence[str]) -> tuple[dict[str, Any], Arrays, dict[str, np.ndarray]]:
    """(meta, arrays by name (None if absent), metrics) of a checked result file."""
    where = os.fspath(path)
    meta, arrays, metrics = _read_arrays(where, names)
    _check_meta(where, meta)
    if meta["format"] in _PACKED:
        _unpack(where, meta, arrays)
    if meta["format"] in (COMPACT_FORMAT, *_PACKED):
        try:
            _expand(where, meta, arrays)
        except (ValueError, TypeError) as exc:  # an array whose shape the meta does not fit
            raise _fail(where, f"inconsistent compact arrays ({exc})") from None
    table = arrays.pop(METRIC_TABLE, None)
    if meta["format"] == TWO_RATE_FORMAT and table is not None:
        _split_metric_table(where, meta, table, metrics)
    for k in [k for k in arrays if k.startswith(("exact_", "coarse_"))]:
        del arrays[k]  # (a format-2 file holds none)
    _check_arrays(where, meta, arrays, metrics)
    return meta, arrays, metrics


_UINT = {4: np.uint32, 8: np.uint64}
# How many times each packed series is differenced in time, by item size: a smooth signal's
# higher differences need fewer bits, and these orders pack the paper's 10 ms series smallest
# (docs/architecture.md, "Measured costs behind the code's choices").
_ORDER = {4: 3, 8: 5}
MAX_ORDER = 8


def _time_axis(name: str, ndim: int) -> int:
    """The T axis of a series (``reference`` ends in (4, 5)) or of an ``exact_`` or ``coarse_``
    array (ends in k)."""
    return ndim - 3 if name == "reference" else ndim - 2


def pack(arrays: dict[str, np.ndarray]) -> dict[str, dict[str, Any]]:
    """Replace, in place, the float series and exact columns of a format-3 array set by their
    byte planes (format 4, see the module doc); returns ``meta_json["packed"]``."""
    info: dict[str, dict[str, Any]] = {}
    for name in list(arrays):
        v = arrays[name]
        base = name.removeprefix("exact_").removeprefix("coarse_")
        if base not in SERIES or v.dtype.itemsize not in _UINT or v.dtype.kind != "f" or v.ndim < 2:
            continue
        axis = _time_axis(name, v.ndim)
        if axis < 0:
            continue
        moved = np.ascontiguousarray(np.moveaxis(v, axis, -1))  # each channel's samples contiguous
        bits = moved.view(_UINT[v.dtype.itemsize]).copy()
        order = _ORDER[v.dtype.itemsize]
        for _ in range(order):  # wraps: exact for any bit pattern
            bits[..., 1:] = np.diff(bits, axis=-1)
        planes = bits.reshape(-1).view(np.uint8).reshape(-1, v.dtype.itemsize).T
        arrays[name] = np.ascontiguousarray(planes)
        info[name] = {"dtype": v.dtype.name, "shape": list(v.shape), "time_axis": axis, "order": order}
    return info


def _unpack(path: str, meta: dict[str, Any], arrays: Arrays) -> None:
    """Undo :func:`pack` in place (format 4 -> format 3), checking each entry against its array."""
    info = meta.get("packed")
    if not isinstance(info, dict):
        raise _fail(path, "meta_json packed must be an object (format 4)")
    for name, spec in info.items():
        v = arrays.get(name)
        ok = (isinstance(spec, dict) and spec.get("dtype") in ("float32", "float64")
              and isinstance(spec.get("shape"), list) and all(isinstance(n, int) and n >= 0 for n in spec["shape"])
              and isinstance(spec.get("time_axis"), int) and 0 <= spec["time_axis"] < len(spec["shape"])
              and isinstance(spec.get("order"), int) and not isinstance(spec["order"], bool)
              and 0 <= spec["order"] <= MAX_ORDER)
        if not ok:
            raise _fail(path, f"meta_json packed[{name!r}] must give dtype (float32 or float64), shape, "
                              f"time_axis and order (0..{MAX_ORDER}), got {spec!r:.80}")
        dtype = np.dtype(spec["dtype"])
        shape = tuple(spec["shape"])
        count = int(np.prod(shape))
        if v is None or v.dtype != np.uint8 or v.shape != (dtype.itemsize, count):
            got = "nothing" if v is None else f"{v.dtype} {v.shape}"
            raise _fail(path, f"packed {name} must be uint8 of shape ({dtype.itemsize}, {count}), got {got}")
        axis = spec["time_axis"]
        moved_shape = tuple(n for k, n in enumerate(shape) if k != axis) + (shape[axis],)
        bits = np.ascontiguousarray(v.T).view(_UINT[dtype.itemsize]).reshape(moved_shape)
        for _ in range(spec["order"]):
            bits = np.cumsum(bits, axis=-1, dtype=bits.dtype)  # wraps as the differences did
        arrays[name] = np.moveaxis(bits.view(dtype), -1, axis)
