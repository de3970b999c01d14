"""Periodic references: :class:`Sinusoid`, :class:`Circle`, :class:`Helix`, :class:`FigureEight`."""

from __future__ import annotations

import dataclasses
from typing import ClassVar

import numpy as np

from ..errors import check_finite, check_positive
from .base import _TWO_PI, Reference, Vec3, _fmt, _harmonic, _length, _set, _vec3, _zeros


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
            _set(self, f, _vec3(f, getattr(self, f), position=f in ("amplitude", "offset")))
        for i, f in enumerate(self.frequency):
            check_positive(f"frequency[{i}]", f, "Hz")
        _set(self, "yaw", check_finite("yaw", self.yaw))

    def _evaluate(self, t: np.ndarray) -> np.ndarray:
        out = _zeros(t.size)
        for i in range(3):
            w = _TWO_PI * self.frequency[i]
            np.multiply(self.amplitude[i], _harmonic(w * t + self.phase[i], w, "sin"), out=out[:, i, :])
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
        _set(self, "radius", _length("radius", check_positive("radius", self.radius, "m")))
        _set(self, "frequency", check_positive("frequency", self.frequency, "Hz"))
        _set(self, "center", _vec3("center", self.center, position=True))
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
        np.multiply(self.radius, _harmonic(theta, w, "cos"), out=out[:, 0, :])
        np.multiply(self.radius, _harmonic(theta, w, "sin"), out=out[:, 1, :])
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
        _set(self, "amplitude_x", _length("amplitude_x", self.amplitude_x))
        _set(self, "amplitude_y", _length("amplitude_y", self.amplitude_y))
        _set(self, "frequency", check_positive("frequency", self.frequency, "Hz"))
        _set(self, "center", _vec3("center", self.center, position=True))
        _set(self, "yaw", check_finite("yaw", self.yaw))

    def _evaluate(self, t: np.ndarray) -> np.ndarray:
        w = _TWO_PI * self.frequency
        out = _zeros(t.size)
        np.multiply(self.amplitude_x, _harmonic(w * t, w, "sin"), out=out[:, 0, :])
        np.multiply(self.amplitude_y, _harmonic(2.0 * w * t, 2.0 * w, "sin"), out=out[:, 1, :])
        out[:, :3, 0] += self.center
        out[:, 3, 0] = self.yaw
        return out

    def duration_hint(self) -> float:
        return 2.0 / self.frequency

    def describe(self) -> str:
        return (f"{self.name} ax={self.amplitude_x:g} m, ay={self.amplitude_y:g} m, "
                f"f={self.frequency:g} Hz, center {_fmt(self.center)} m")


