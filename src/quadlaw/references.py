"""Trajectory references with analytic derivatives.

Every reference maps time ``t`` (s) to an array of shape ``(4, 5)`` (or ``(len(t), 4, 5)``):
rows ``[x, y, z, psi]``, columns the value and its first four time derivatives (position in m
up to snap in m/s^4; yaw in rad up to its second derivative, yaw columns 3 and 4 are zero),
see :mod:`quadlaw.conventions`. All derivatives are exact (closed form), never differenced.

Each class is a frozen dataclass registered in :data:`quadlaw.registry.REFERENCES` under its
``name``; vector fields accept any length-3 sequence and are stored as tuples of floats.
"""

from __future__ import annotations

import abc
import dataclasses
import math
from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np
from numpy.polynomial import polynomial as P

from .conventions import POSITION, PSI, REFERENCE_ORDER, STATE_SIZE
from .errors import ParameterError, check_finite, check_nonnegative, check_number, check_positive
from .registry import REFERENCES

__all__ = [
    "Reference", "Hover", "Setpoint", "Step", "Sinusoid", "Circle", "Helix", "FigureEight",
    "MinimumSnap", "smoothstep9",
]

Vec3 = tuple[float, float, float]
_TWO_PI = 2.0 * math.pi
MIN_RISE_TIME = 1e-6  # s
MAX_POSITION = 1e9  # m from the origin: beyond it a position error's square loses meaning
# s(tau) = 126 tau^5 - 420 tau^6 + 540 tau^7 - 315 tau^8 + 70 tau^9 (ascending coefficients).
_SMOOTHSTEP9 = np.array([0, 0, 0, 0, 0, 126, -420, 540, -315, 70], dtype=float)


def smoothstep9(tau: float | np.ndarray) -> np.ndarray:
    """Degree-9 smooth step and its first four derivatives with respect to ``tau``.

    ``s(tau) = 126 tau^5 - 420 tau^6 + 540 tau^7 - 315 tau^8 + 70 tau^9`` on ``[0, 1]``, with
    ``s(0) = 0``, ``s(1) = 1`` and derivatives 1-4 zero at both ends (``s' = 630 tau^4 (1-tau)^4``).
    Outside ``[0, 1]`` it is clamped (0 before, 1 after, derivatives 0).
    Returns an array of shape ``(5,) + shape(tau)``.
    """
    tau = np.asarray(tau, dtype=float)
    tc = np.clip(tau, 0.0, 1.0)
    outside = (tau < 0.0) | (tau > 1.0)
    out = np.empty((REFERENCE_ORDER,) + tau.shape)
    for k in range(REFERENCE_ORDER):
        out[k] = P.polyval(tc, P.polyder(_SMOOTHSTEP9, k))
        if k:
            out[k] = np.where(outside, 0.0, out[k])
    return out


def _vec3(name: str, value: Any) -> Vec3:
    """Validate a length-3 finite vector field and return it as a tuple of floats."""
    if isinstance(value, (str, bytes)) or not np.iterable(value):
        raise ParameterError(f"{name} must be a sequence of 3 numbers (x, y, z), got {value!r}")
    items = [check_number(f"{name}[{i}]", v) for i, v in enumerate(value)]
    if len(items) != 3:
        raise ParameterError(f"{name} must have 3 components (x, y, z), got {len(items)}: {value!r}")
    return tuple(check_finite(f"{name}[{i}]", v) for i, v in enumerate(items))  # type: ignore[return-value]


def _set(obj: object, field: str, value: Any) -> None:
    object.__setattr__(obj, field, value)


def _fmt(v: Sequence[float]) -> str:
    return "(" + ", ".join(f"{x:g}" for x in v) + ")"


def _harmonic(theta: np.ndarray, omega: float, fn: str) -> np.ndarray:
    """``d^k/dt^k`` of ``sin``/``cos(theta(t))`` with ``theta' = omega``, k = 0..4, shape (n, 5)."""
    k = np.arange(REFERENCE_ORDER)
    shifted = theta[:, None] + k * (math.pi / 2.0)
    base = np.sin(shifted) if fn == "sin" else np.cos(shifted)
    return base * omega**k


class Reference(abc.ABC):
    """Abstract trajectory reference: ``evaluate(t)`` gives ``(..., 4, 5)`` (see module doc)."""

    name: ClassVar[str]
    # False if initial_state() deliberately starts away from evaluate(0) (e.g. Setpoint)
    starts_on_reference: ClassVar[bool] = True

    def evaluate(self, t: float | Sequence[float] | np.ndarray) -> np.ndarray:
        """Reference at time(s) ``t`` (s): shape ``(4, 5)`` for a scalar, ``(len(t), 4, 5)`` for 1-D."""
        arr = np.asarray(t, dtype=float)
        if arr.ndim > 1:
            raise ParameterError(f"t must be a scalar or a 1-D array of times (s), got shape {arr.shape}")
        if not np.all(np.isfinite(arr)):
            bad = arr[~np.isfinite(arr)] if arr.ndim else arr
            raise ParameterError(f"t must be finite (s), got {np.size(bad)} non-finite value(s), e.g. {bad.flat[0]}")
        out = self._evaluate(np.atleast_1d(arr))
        return out[0] if arr.ndim == 0 else out

    @abc.abstractmethod
    def _evaluate(self, t: np.ndarray) -> np.ndarray:
        """Vectorized evaluation for a 1-D array ``t``, returns ``(len(t), 4, 5)``."""

    def initial_state(self) -> np.ndarray:
        """State (12,) at rest at the reference position and yaw at t = 0 (the "hover start")."""
        r = self.evaluate(0.0)
        return _rest_state(r[:3, 0], r[3, 0])

    def breaks(self) -> tuple[float, ...]:
        """Times (s) at which some column of ``evaluate`` is not differentiable (default: none).

        A jump or a kink in any column, declared so that checks comparing a column with
        differences of the previous one (:func:`quadlaw.checks.check_reference`) skip them.
        """
        return ()

    @abc.abstractmethod
    def duration_hint(self) -> float:
        """A natural simulation duration (s)."""

    @abc.abstractmethod
    def describe(self) -> str:
        """One line for reports."""


def _rest_state(position: Sequence[float], yaw: float) -> np.ndarray:
    x = np.zeros(STATE_SIZE)
    x[POSITION] = position
    x[PSI] = yaw
    return x


def _zeros(n: int) -> np.ndarray:
    return np.zeros((n, 4, REFERENCE_ORDER))


@dataclasses.dataclass(frozen=True)
class Hover(Reference):
    """Hold ``position`` (m) with constant ``yaw`` (rad); all derivatives are zero."""

    name: ClassVar[str] = "hover"
    position: Vec3 = (0.0, 0.0, 0.0)
    yaw: float = 0.0

    def __post_init__(self) -> None:
        _set(self, "position", _vec3("position", self.position))
        _set(self, "yaw", check_finite("yaw", self.yaw))

    def _evaluate(self, t: np.ndarray) -> np.ndarray:
        out = _zeros(t.size)
        out[:, :3, 0] = self.position
        out[:, 3, 0] = self.yaw
        return out

    def duration_hint(self) -> float:
        return 10.0

    def describe(self) -> str:
        return f"{self.name} at {_fmt(self.position)} m, yaw {self.yaw:g} rad"


@dataclasses.dataclass(frozen=True)
class Setpoint(Hover):
    """Go to the target ``position`` (m) and ``yaw`` (rad), starting from rest at the origin.

    The reference itself is constant (like :class:`Hover`); only :meth:`initial_state` differs:
    the vehicle starts at the origin with zero yaw, so there is a distance to cover.
    """

    name: ClassVar[str] = "setpoint"
    starts_on_reference: ClassVar[bool] = False
    position: Vec3 = (1.0, 0.0, 0.0)
    yaw: float = 0.0

    def initial_state(self) -> np.ndarray:
        return _rest_state((0.0, 0.0, 0.0), 0.0)


@dataclasses.dataclass(frozen=True)
class Step(Reference):
    """Step from ``start`` to ``end`` (m) and from ``yaw`` to ``yaw_end`` (rad) at ``t_step`` (s).

    ``rise_time == 0``: sharp step, the value jumps at ``t >= t_step`` and all derivatives are
    zero. ``rise_time > 0`` (s): ``p = start + (end - start) s(tau)``, ``tau = (t - t_step) /
    rise_time``, with :func:`smoothstep9` ``s``; the k-th derivative is scaled by
    ``rise_time^-k``. ``yaw_end=None`` keeps the yaw constant. The initial state is at ``start``.
    """

    name: ClassVar[str] = "step"
    start: Vec3 = (0.0, 0.0, 0.0)
    end: Vec3 = (1.0, 0.0, 0.0)
    t_step: float = 0.0
    rise_time: float = 0.0
    yaw: float = 0.0
    yaw_end: float | None = None

    def __post_init__(self) -> None:
        _set(self, "start", _vec3("start", self.start))
        _set(self, "end", _vec3("end", self.end))
        _set(self, "t_step", check_finite("t_step", self.t_step))
        _set(self, "rise_time", check_nonnegative("rise_time", self.rise_time, "s"))
        if 0.0 < self.rise_time < MIN_RISE_TIME:  # its snap, rise_time^-4, would overflow or swamp
            raise ParameterError(
                f"rise_time must be 0 (a sharp step) or a finite number >= {MIN_RISE_TIME:g} s, got {self.rise_time!r}"
            )
        _set(self, "yaw", check_finite("yaw", self.yaw))
        if self.yaw_end is not None:
            _set(self, "yaw_end", check_finite("yaw_end", self.yaw_end))

    @property
    def final_yaw(self) -> float:
        """Yaw after the step (rad)."""
        return self.yaw if self.yaw_end is None else self.yaw_end

    def _evaluate(self, t: np.ndarray) -> np.ndarray:
        if self.rise_time > 0.0:
            s = smoothstep9((t - self.t_step) / self.rise_time)  # (5, n)
            s = s * self.rise_time ** -np.arange(REFERENCE_ORDER)[:, None]
        else:
            s = np.zeros((REFERENCE_ORDER, t.size))
            s[0] = t >= self.t_step
        out = _zeros(t.size)
        dp = np.subtract(self.end, self.start)
        out[:, :3, :] = dp[None, :, None] * s.T[:, None, :]
        out[:, :3, 0] += self.start
        out[:, 3, :3] = (self.final_yaw - self.yaw) * s[:3].T
        out[:, 3, 0] += self.yaw
        return out

    def initial_state(self) -> np.ndarray:
        return _rest_state(self.start, self.yaw)

    def breaks(self) -> tuple[float, ...]:
        # a sharp step jumps; the smooth step's snap is continuous but has a kink at both ends
        return (self.t_step,) if self.rise_time == 0.0 else (self.t_step, self.t_step + self.rise_time)

    def duration_hint(self) -> float:
        return max(10.0, self.t_step + self.rise_time + 5.0)

    def describe(self) -> str:
        shape = f"smooth over {self.rise_time:g} s" if self.rise_time > 0 else "sharp"
        return (f"{self.name} {_fmt(self.start)} -> {_fmt(self.end)} m at t={self.t_step:g} s "
                f"({shape}), yaw {self.yaw:g} -> {self.final_yaw:g} rad")


@dataclasses.dataclass(frozen=True)
class Sinusoid(Reference):
    """Per-axis sine: ``p_i(t) = offset_i + amplitude_i sin(2 pi frequency_i t + phase_i)``.

    ``amplitude`` (m), ``frequency`` (Hz, each > 0), ``phase`` (rad), ``offset`` (m), ``yaw`` (rad).
    """

    name: ClassVar[str] = "sinusoid"
    amplitude: Vec3 = (1.0, 0.0, 0.0)
    frequency: Vec3 = (0.2, 0.2, 0.2)
    phase: Vec3 = (0.0, 0.0, 0.0)
    offset: Vec3 = (0.0, 0.0, 0.0)
    yaw: float = 0.0

    def __post_init__(self) -> None:
        for f in ("amplitude", "frequency", "phase", "offset"):
            _set(self, f, _vec3(f, getattr(self, f)))
        for i, f in enumerate(self.frequency):
            check_positive(f"frequency[{i}]", f, "Hz")
        _set(self, "yaw", check_finite("yaw", self.yaw))

    def _evaluate(self, t: np.ndarray) -> np.ndarray:
        out = _zeros(t.size)
        for i in range(3):
            w = _TWO_PI * self.frequency[i]
            out[:, i, :] = self.amplitude[i] * _harmonic(w * t + self.phase[i], w, "sin")
            out[:, i, 0] += self.offset[i]
        out[:, 3, 0] = self.yaw
        return out

    def duration_hint(self) -> float:
        moving = [f for a, f in zip(self.amplitude, self.frequency) if a != 0.0] or list(self.frequency)
        return 2.0 / min(moving)

    def describe(self) -> str:
        return (f"{self.name} amplitude {_fmt(self.amplitude)} m, frequency {_fmt(self.frequency)} Hz, "
                f"phase {_fmt(self.phase)} rad, offset {_fmt(self.offset)} m")


@dataclasses.dataclass(frozen=True)
class Circle(Reference):
    """Counter-clockwise (seen from above) horizontal circle starting on the circle.

    ``x = cx + r cos(w t + phase)``, ``y = cy + r sin(w t + phase)``, ``z = cz``, ``w = 2 pi f``;
    ``radius`` r (m, > 0), ``frequency`` f (Hz, > 0), ``center`` (m), ``phase`` (rad), ``yaw`` (rad).
    """

    name: ClassVar[str] = "circle"
    radius: float = 1.0
    frequency: float = 0.2
    center: Vec3 = (0.0, 0.0, 0.0)
    phase: float = 0.0
    yaw: float = 0.0

    def __post_init__(self) -> None:
        _set(self, "radius", check_positive("radius", self.radius, "m"))
        _set(self, "frequency", check_positive("frequency", self.frequency, "Hz"))
        _set(self, "center", _vec3("center", self.center))
        _set(self, "phase", check_finite("phase", self.phase))
        _set(self, "yaw", check_finite("yaw", self.yaw))

    @property
    def omega(self) -> float:
        """Angular rate ``2 pi f`` (rad/s)."""
        return _TWO_PI * self.frequency

    @property
    def centripetal_acceleration(self) -> float:
        """``r w^2`` (m/s^2)."""
        return self.radius * self.omega**2

    def _evaluate(self, t: np.ndarray) -> np.ndarray:
        w = self.omega
        theta = w * t + self.phase
        out = _zeros(t.size)
        out[:, 0, :] = self.radius * _harmonic(theta, w, "cos")
        out[:, 1, :] = self.radius * _harmonic(theta, w, "sin")
        out[:, :3, 0] += self.center
        out[:, 3, 0] = self.yaw
        return out

    def duration_hint(self) -> float:
        return 2.0 / self.frequency

    def describe(self) -> str:
        return (f"{self.name} r={self.radius:g} m, f={self.frequency:g} Hz (period {1 / self.frequency:g} s), "
                f"center {_fmt(self.center)} m, a_c={self.centripetal_acceleration:.3g} m/s^2")


@dataclasses.dataclass(frozen=True)
class Helix(Circle):
    """:class:`Circle` climbing at ``climb_rate`` (m/s): ``z = cz + climb_rate t``."""

    name: ClassVar[str] = "helix"
    climb_rate: float = 0.2

    def __post_init__(self) -> None:
        super().__post_init__()
        _set(self, "climb_rate", check_finite("climb_rate", self.climb_rate))

    def _evaluate(self, t: np.ndarray) -> np.ndarray:
        out = super()._evaluate(t)
        out[:, 2, 0] += self.climb_rate * t
        out[:, 2, 1] = self.climb_rate
        return out

    def describe(self) -> str:
        return super().describe() + f", climb {self.climb_rate:g} m/s"


@dataclasses.dataclass(frozen=True)
class FigureEight(Reference):
    """Lissajous figure eight: ``x = cx + ax sin(w t)``, ``y = cy + ay sin(2 w t)``, ``z = cz``.

    ``amplitude_x`` ax (m), ``amplitude_y`` ay (m), ``frequency`` f (Hz, > 0, ``w = 2 pi f``),
    ``center`` (m), ``yaw`` (rad).
    """

    name: ClassVar[str] = "figure-eight"
    amplitude_x: float = 1.0
    amplitude_y: float = 0.5
    frequency: float = 0.1
    center: Vec3 = (0.0, 0.0, 0.0)
    yaw: float = 0.0

    def __post_init__(self) -> None:
        _set(self, "amplitude_x", check_finite("amplitude_x", self.amplitude_x))
        _set(self, "amplitude_y", check_finite("amplitude_y", self.amplitude_y))
        _set(self, "frequency", check_positive("frequency", self.frequency, "Hz"))
        _set(self, "center", _vec3("center", self.center))
        _set(self, "yaw", check_finite("yaw", self.yaw))

    def _evaluate(self, t: np.ndarray) -> np.ndarray:
        w = _TWO_PI * self.frequency
        out = _zeros(t.size)
        out[:, 0, :] = self.amplitude_x * _harmonic(w * t, w, "sin")
        out[:, 1, :] = self.amplitude_y * _harmonic(2.0 * w * t, 2.0 * w, "sin")
        out[:, :3, 0] += self.center
        out[:, 3, 0] = self.yaw
        return out

    def duration_hint(self) -> float:
        return 2.0 / self.frequency

    def describe(self) -> str:
        return (f"{self.name} ax={self.amplitude_x:g} m, ay={self.amplitude_y:g} m, "
                f"f={self.frequency:g} Hz, center {_fmt(self.center)} m")


_DEGREE = 7
_NCOEF = _DEGREE + 1


def _deriv_row(k: int, tau: float) -> np.ndarray:
    """Row r with ``r @ c = d^k/dtau^k sum_j c_j tau^j`` at ``tau``."""
    return np.array([math.perm(j, k) * tau ** (j - k) if j >= k else 0.0 for j in range(_NCOEF)])


@dataclasses.dataclass(frozen=True)
class MinimumSnap(Reference):
    """Minimum-snap piecewise polynomial through ``waypoints`` (m) at ``times`` (s), constant ``yaw``.

    Per axis and segment ``i`` a degree-7 polynomial in ``tau = (t - t_i) / T_i`` minimizes
    ``sum_i int (d^4 p / dt^4)^2 dt`` subject to: ``p(t_i) = w_i`` at every waypoint, velocity,
    acceleration and jerk zero at the first and last waypoint, and derivatives 1-3 continuous at
    interior waypoints. The optimality conditions (Euler-Lagrange ``p^(8) = 0`` plus natural
    conditions) are degree 7 with derivatives 1-6 continuous at interior waypoints; together with
    the constraints this is a square linear system (8 unknowns per segment), solved exactly.
    Before ``times[0]`` / after ``times[-1]`` the first / last waypoint is held.
    """

    name: ClassVar[str] = "min-snap"
    waypoints: Sequence[Sequence[float]]
    times: Sequence[float]
    yaw: float = 0.0
    _coeffs: np.ndarray = dataclasses.field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        try:
            w = np.array(self.waypoints, dtype=float)
        except (TypeError, ValueError):
            raise ParameterError(f"waypoints must be an (n, 3) array of numbers, got {self.waypoints!r}") from None
        if w.ndim != 2 or w.shape[1] != 3 or w.shape[0] < 2:
            raise ParameterError(f"waypoints must have shape (n, 3) with n >= 2, got shape {w.shape}")
        if not np.all(np.isfinite(w)):
            raise ParameterError(f"waypoints must be finite, got {w.tolist()!r}")
        try:
            ts = np.array(self.times, dtype=float)
        except (TypeError, ValueError):
            raise ParameterError(f"times must be a 1-D array of numbers (s), got {self.times!r}") from None
        if ts.shape != (w.shape[0],):
            raise ParameterError(f"times must have one entry per waypoint ({w.shape[0]}), got shape {ts.shape}")
        if not np.all(np.isfinite(ts)):
            raise ParameterError(f"times must be finite, got {ts.tolist()!r}")
        if not np.all(np.diff(ts) > 0):
            raise ParameterError(f"times must be strictly increasing, got {ts.tolist()!r}")
        _set(self, "waypoints", tuple(tuple(float(v) for v in row) for row in w))
        _set(self, "times", tuple(float(v) for v in ts))
        _set(self, "yaw", check_finite("yaw", self.yaw))
        _set(self, "_coeffs", self._solve(w, np.diff(ts)))

    @staticmethod
    def _solve(w: np.ndarray, durations: np.ndarray) -> np.ndarray:
        """Coefficients (m, 3, 8) in local time tau of the minimum-snap polynomials."""
        m = durations.size
        a = np.zeros((_NCOEF * m, _NCOEF * m))
        b = np.zeros((_NCOEF * m, 3))
        row = 0

        def add(seg: int, k: int, tau: float, scale: float = 1.0) -> None:
            a[row, _NCOEF * seg:_NCOEF * (seg + 1)] += scale * _deriv_row(k, tau)

        for i in range(m):  # positions at both ends of each segment
            add(i, 0, 0.0); b[row] = w[i]; row += 1
            add(i, 0, 1.0); b[row] = w[i + 1]; row += 1
        for k in (1, 2, 3):  # rest at the ends
            add(0, k, 0.0); row += 1
            add(m - 1, k, 1.0); row += 1
        for i in range(1, m):  # continuity of derivatives 1-6, scaled by T_{i-1}^k
            for k in range(1, 7):
                add(i - 1, k, 1.0)
                add(i, k, 0.0, -(durations[i - 1] / durations[i]) ** k)
                row += 1
        assert row == _NCOEF * m
        c = np.linalg.solve(a, b)  # (8m, 3)
        return c.reshape(m, _NCOEF, 3).transpose(0, 2, 1).copy()

    def _evaluate(self, t: np.ndarray) -> np.ndarray:
        ts = np.asarray(self.times)
        durations = np.diff(ts)
        seg = np.clip(np.searchsorted(ts, t, side="right") - 1, 0, durations.size - 1)
        tau = np.clip((t - ts[seg]) / durations[seg], 0.0, 1.0)
        inside = (t >= ts[0]) & (t <= ts[-1])
        coeffs = self._coeffs[seg]  # (n, 3, 8)
        j = np.arange(_NCOEF)
        out = _zeros(t.size)
        for k in range(REFERENCE_ORDER):
            fact = np.array([math.perm(int(jj), k) for jj in j], dtype=float)
            powers = np.where(j >= k, tau[:, None] ** np.maximum(j - k, 0), 0.0) * fact  # (n, 8)
            val = np.einsum("nj,naj->na", powers, coeffs) / durations[seg, None] ** k
            out[:, :3, k] = val if k == 0 else np.where(inside[:, None], val, 0.0)
        out[:, 3, 0] = self.yaw
        return out

    def duration_hint(self) -> float:
        return self.times[-1] + 2.0

    def breaks(self) -> tuple[float, ...]:
        # the snap jumps to and from zero at the first and last waypoint (only 1-3 are pinned)
        return (self.times[0], self.times[-1])

    def describe(self) -> str:
        return (f"{self.name} through {len(self.waypoints)} waypoints over "
                f"[{self.times[0]:g}, {self.times[-1]:g}] s, yaw {self.yaw:g} rad")


for _cls, _summary in (
    (Hover, "Hold a fixed position and yaw"),
    (Setpoint, "Go from rest at the origin to a fixed target position and yaw"),
    (Step, "Sharp or degree-9 smooth step between two positions (and yaws)"),
    (Sinusoid, "Independent sine on each axis: offset + A sin(2 pi f t + phase)"),
    (Circle, "Horizontal counter-clockwise circle of radius r at frequency f"),
    (Helix, "Horizontal circle climbing at a constant rate"),
    (FigureEight, "Horizontal Lissajous figure eight: x ~ sin(wt), y ~ sin(2wt)"),
    (MinimumSnap, "Minimum-snap degree-7 piecewise polynomial through timed waypoints"),
):
    REFERENCES.register(_cls.name, _cls, _summary)
del _cls, _summary
