"""Closed-loop performance metrics from sampled time series (pure numpy).

Conventions
-----------
* ``t`` is a 1-D, finite, strictly increasing array of times (s); every other array has time
  on its first axis (``shape[0] == len(t)``).
* A vector signal of shape ``(K, d)`` is reduced per sample with the Euclidean norm over the
  last axis (except :func:`chattering_index`, which sums per-component variations).
* Signals are piecewise linear between samples; integrals use the trapezoidal rule, so
  non-uniform sampling is handled. Optional windows ``[t_start, t_end]`` (s) must lie inside
  ``[t[0], t[-1]]``; the signal is linearly interpolated at the window ends.
* Boolean flags (:func:`time_true`, :func:`time_fraction`) are zero-order held:
  ``flag[k]`` holds on ``[t[k], t[k+1])``.
* An undefined metric (zero-length window, zero step, never rising...) is ``float('nan')``.
  Non-finite signal values (a diverged run) propagate into the metric; they are not errors.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import ParameterError, check_finite

__all__ = [
    "StepInfo",
    "chattering_index",
    "control_effort",
    "iae",
    "max_error",
    "rmse",
    "step_info",
    "time_fraction",
    "time_true",
    "tracking_metrics",
]

_NAN = float("nan")


# ----------------------------------------------------------------------------- validation
def _check_t(t) -> np.ndarray:
    try:
        ta = np.asarray(t, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"t must be a 1-D array of floats (s), got {t!r}") from exc
    if ta.ndim != 1 or ta.size == 0:
        raise ParameterError(f"t must be a non-empty 1-D array (s), got shape {ta.shape}")
    if not np.all(np.isfinite(ta)):
        k = int(np.flatnonzero(~np.isfinite(ta))[0])
        raise ParameterError(f"t must be finite, got t[{k}] = {ta[k]!r}")
    d = np.diff(ta)
    if np.any(d <= 0):
        k = int(np.flatnonzero(d <= 0)[0])
        raise ParameterError(
            f"t must be strictly increasing, got t[{k}] = {ta[k]!r} >= t[{k + 1}] = {ta[k + 1]!r}"
        )
    return ta


def _check_signal(name: str, x, k: int, max_ndim: int = 2) -> np.ndarray:
    try:
        xa = np.asarray(x, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"{name} must be a numeric array, got {x!r}") from exc
    if xa.ndim < 1 or xa.ndim > max_ndim:
        allowed = "(K,)" if max_ndim == 1 else "(K,) or (K, d)"
        raise ParameterError(f"{name} must have shape {allowed}, got shape {xa.shape}")
    if xa.shape[0] != k:
        raise ParameterError(
            f"{name} must have len(t) = {k} samples along axis 0, got shape {xa.shape}"
        )
    return xa


def _window(ta: np.ndarray, t_start, t_end) -> tuple[float, float]:
    span_tol = 1e-9 * max(ta[-1] - ta[0], abs(ta[-1]), abs(ta[0]), 1e-300)
    ts = ta[0] if t_start is None else check_finite("t_start", t_start)
    te = ta[-1] if t_end is None else check_finite("t_end", t_end)
    if ts < ta[0] - span_tol or ts > ta[-1] + span_tol:
        raise ParameterError(f"t_start must be in [t[0], t[-1]] = [{ta[0]}, {ta[-1]}] s, got {t_start!r}")
    if te < ta[0] - span_tol or te > ta[-1] + span_tol:
        raise ParameterError(f"t_end must be in [t[0], t[-1]] = [{ta[0]}, {ta[-1]}] s, got {t_end!r}")
    ts, te = min(max(ts, ta[0]), ta[-1]), min(max(te, ta[0]), ta[-1])
    if te < ts:
        raise ParameterError(f"t_end must be >= t_start = {ts} s, got {t_end!r}")
    return float(ts), float(te)


def _interp_rows(ta: np.ndarray, x2: np.ndarray, tq: float) -> np.ndarray:
    """Linear interpolation of the rows of ``x2`` (K, d) at time ``tq`` in [t[0], t[-1]]."""
    i = int(np.searchsorted(ta, tq, side="right")) - 1
    i = min(max(i, 0), ta.size - 1)
    if ta[i] == tq or i == ta.size - 1:
        return x2[i].copy()
    frac = (tq - ta[i]) / (ta[i + 1] - ta[i])
    with np.errstate(invalid="ignore", over="ignore"):
        return x2[i] + frac * (x2[i + 1] - x2[i])


def _windowed(t, x, name, t_start, t_end):
    """Validated window: times ``tw`` (n,) and samples ``xw`` (n, d) incl. interpolated ends."""
    ta = _check_t(t)
    xa = _check_signal(name, x, ta.size)
    x2 = xa.reshape(ta.size, -1)
    ts, te = _window(ta, t_start, t_end)
    inner = (ta > ts) & (ta < te)
    if te == ts:
        return np.array([ts]), _interp_rows(ta, x2, ts)[None, :]
    tw = np.concatenate(([ts], ta[inner], [te]))
    xw = np.vstack((_interp_rows(ta, x2, ts)[None, :], x2[inner], _interp_rows(ta, x2, te)[None, :]))
    return tw, xw


def _trapz(f: np.ndarray, tw: np.ndarray) -> float:
    if tw.size < 2:
        return 0.0
    return float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(tw)))


# ----------------------------------------------------------------------------- error metrics
def rmse(t, error, t_start=None, t_end=None) -> float:
    """Time-weighted RMS of ``|error|`` over the window: ``sqrt(int |e|^2 dt / (t_end - t_start))``.

    ``error`` has shape (K,) or (K, d) (Euclidean norm per sample); result in units of error.
    ``nan`` for a zero-length window.
    """
    return _rms(_windowed(t, error, "error", t_start, t_end))


def _rms(tw_xw) -> float:
    tw, xw = tw_xw
    dur = tw[-1] - tw[0]
    if not dur > 0:
        return _NAN
    return float(np.sqrt(_trapz(np.sum(xw * xw, axis=1), tw) / dur))


def iae(t, error, t_start=None, t_end=None) -> float:
    """Integral of absolute error ``int |e| dt`` (trapezoid), units of error times s."""
    tw, xw = _windowed(t, error, "error", t_start, t_end)
    return _trapz(np.linalg.norm(xw, axis=1), tw)


def max_error(t, error, t_start=None, t_end=None) -> float:
    """Largest ``|e|`` over the window (units of error)."""
    return _peak(_windowed(t, error, "error", t_start, t_end))


def _peak(tw_xw) -> float:
    return float(np.max(np.linalg.norm(tw_xw[1], axis=1)))


def tracking_metrics(t, position, reference_position, t_start=None, t_end=None) -> dict[str, float]:
    """``{'rmse', 'iae', 'max_error'}`` of the position error ``position - reference_position``.

    Both arrays have shape (K, 3) (any (K,) or (K, d) is accepted if the shapes agree); m, m s, m.
    """
    ta = _check_t(t)
    p = _check_signal("position", position, ta.size)
    r = _check_signal("reference_position", reference_position, ta.size)
    if p.shape != r.shape:
        raise ParameterError(
            f"reference_position must have the shape of position {p.shape}, got shape {r.shape}"
        )
    e = p - r
    return {
        "rmse": rmse(ta, e, t_start, t_end),
        "iae": iae(ta, e, t_start, t_end),
        "max_error": max_error(ta, e, t_start, t_end),
    }


# ----------------------------------------------------------------------------- command metrics
def control_effort(t, u, t_start=None, t_end=None) -> tuple[float, float]:
    """``(peak |u|, RMS |u|)`` over the window, Euclidean norm per sample for (K, d) commands."""
    w = _windowed(t, u, "u", t_start, t_end)
    return _peak(w), _rms(w)


def chattering_index(t, u, t_start=None, t_end=None) -> float:
    """Total variation of the command per second, ``sum_k |u[k+1] - u[k]| / duration``.

    For (K, d) commands the per-component total variations are summed. Units of u per s.
    ``nan`` for a zero-length window. A square wave of amplitude a and frequency f gives 4 a f.
    """
    tw, xw = _windowed(t, u, "u", t_start, t_end)
    dur = tw[-1] - tw[0]
    if not dur > 0:
        return _NAN
    return float(np.sum(np.abs(np.diff(xw, axis=0))) / dur)


def _flag_durations(t, flag, t_start, t_end):
    ta = _check_t(t)
    fa = np.asarray(flag)
    if fa.ndim < 1 or fa.shape[0] != ta.size:
        raise ParameterError(
            f"flag must have len(t) = {ta.size} samples along axis 0, got shape {fa.shape}"
        )
    if fa.dtype != bool:
        try:
            ff = fa.astype(float)
        except (TypeError, ValueError) as exc:
            raise ParameterError(f"flag must be boolean, got dtype {fa.dtype}") from exc
        if not np.all(np.isfinite(ff)):
            raise ParameterError("flag must be boolean (or finite 0/1), got non-finite values")
        fa = ff != 0
    on = fa.reshape(ta.size, -1).any(axis=1)
    ts, te = _window(ta, t_start, t_end)
    seg = np.clip(np.minimum(ta[1:], te) - np.maximum(ta[:-1], ts), 0.0, None)
    return float(np.sum(seg[on[:-1]])), te - ts


def time_true(t, flag, t_start=None, t_end=None) -> float:
    """Seconds during which ``flag`` is true (zero-order hold; (K, d) flags: any component)."""
    return _flag_durations(t, flag, t_start, t_end)[0]


def time_fraction(t, flag, t_start=None, t_end=None) -> float:
    """Fraction in [0, 1] of the window during which ``flag`` is true (``nan`` if zero length)."""
    on, dur = _flag_durations(t, flag, t_start, t_end)
    return on / dur if dur > 0 else _NAN


# ----------------------------------------------------------------------------- step response
@dataclass(frozen=True)
class StepInfo:
    """Step-response characteristics (times in s from ``t[0]``, percentages of ``|step|``)."""

    overshoot: float  #: % of |step| beyond the target, >= 0
    undershoot: float  #: % of |step| opposite to the step direction (below y_initial), >= 0
    rise_time: float  #: s from the first 10 % to the first 90 % crossing (nan if never 90 %)
    settling_time: float  #: s from t[0] to the last exit of the band (0 if never out)
    peak: float  #: value of y at its extreme excursion in the step direction
    peak_time: float  #: s from t[0] to the (first) peak
    steady_state_error: float  #: |y_final - y[-1]| (0 when y_final is None)
    settled: bool  #: the last sample lies inside the settling band


def _first_crossing(t: np.ndarray, z: np.ndarray, level: float) -> float:
    """First time the normalised response ``z`` reaches ``level`` (interpolated), else nan."""
    idx = np.flatnonzero(z >= level)
    if idx.size == 0:
        return _NAN
    i = int(idx[0])
    if i == 0:
        return float(t[0])
    frac = (level - z[i - 1]) / (z[i] - z[i - 1])
    return float(t[i - 1] + frac * (t[i] - t[i - 1]))


def step_info(
    t,
    y,
    y_final=None,
    y_initial=None,
    settling_threshold: float = 0.02,
    rise_limits: tuple[float, float] = (0.1, 0.9),
) -> StepInfo:
    """Step-response metrics of a scalar response ``y`` (K,) towards the target ``y_final``.

    ``y_final`` is the target (reference) value, default ``y[-1]``; ``y_initial`` defaults to
    ``y[0]``. Levels are fractions of the step ``y_final - y_initial`` (negative steps work).
    Matches ``control.step_info(y, T=t, yfinal=y_final)`` (which assumes ``y_initial = 0``)
    except that crossing times are linearly interpolated between samples. A zero step, or a
    non-finite response, gives nan step metrics and ``settled = False``.
    """
    ta = _check_t(t)
    ya = _check_signal("y", y, ta.size, max_ndim=1)
    thr = check_finite("settling_threshold", settling_threshold)
    if not 0 < thr < 1:
        raise ParameterError(f"settling_threshold must be in (0, 1), got {settling_threshold!r}")
    try:
        lo, hi = (float(v) for v in rise_limits)
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"rise_limits must be a pair (lo, hi), got {rise_limits!r}") from exc
    if not 0 <= lo < hi <= 1:
        raise ParameterError(f"rise_limits must satisfy 0 <= lo < hi <= 1, got {rise_limits!r}")
    target_given = y_final is not None
    yf = check_finite("y_final", y_final) if target_given else float(ya[-1])
    y0 = check_finite("y_initial", y_initial) if y_initial is not None else float(ya[0])
    sse = abs(yf - float(ya[-1])) if target_given else 0.0
    step = yf - y0
    if step == 0 or not np.all(np.isfinite(ya)) or not np.isfinite(yf) or not np.isfinite(y0):
        return StepInfo(_NAN, _NAN, _NAN, _NAN, _NAN, _NAN, float(sse), False)

    z = (ya - y0) / step  # normalised: 0 at y_initial, 1 at the target
    i_pk = int(np.argmax(z))
    overshoot = 100.0 * max(0.0, float(z[i_pk]) - 1.0)
    undershoot = 100.0 * max(0.0, -float(np.min(z)))
    t_lo, t_hi = _first_crossing(ta, z, lo), _first_crossing(ta, z, hi)
    rise_time = t_hi - t_lo if np.isfinite(t_hi) else _NAN

    band = thr * abs(step)
    e = ya - yf
    out = np.flatnonzero(np.abs(e) > band)
    settled = bool(abs(e[-1]) <= band)
    if out.size == 0:
        settling_time = 0.0
    elif not settled:
        settling_time = _NAN
    else:
        j = int(out[-1])
        level = np.sign(e[j]) * band
        frac = (e[j] - level) / (e[j] - e[j + 1])
        settling_time = float(ta[j] + frac * (ta[j + 1] - ta[j]) - ta[0])

    return StepInfo(
        overshoot=float(overshoot),
        undershoot=float(undershoot),
        rise_time=float(rise_time),
        settling_time=float(settling_time),
        peak=float(ya[i_pk]),
        peak_time=float(ta[i_pk] - ta[0]),
        steady_state_error=float(sse),
        settled=settled,
    )
