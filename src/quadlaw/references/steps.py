"""References that hold or change a position: :class:`Hover`, :class:`Setpoint`, :class:`Step`."""

from __future__ import annotations

import dataclasses
from typing import ClassVar

import numpy as np

from .. import _buffers
from ..errors import ParameterError, check_finite, check_nonnegative
from ..plant.conventions import REFERENCE_ORDER
from .base import MIN_RISE_TIME, Reference, Vec3, _fmt, _rest_state, _set, _vec3, _zeros, smoothstep9


@dataclasses.dataclass(frozen=True)
class Hover(Reference):
    """Hold ``position`` (m) with constant ``yaw`` (rad); all derivatives are zero."""

    name: ClassVar[str] = "hover"
    position: Vec3 = (0.0, 0.0, 0.0)
    yaw: float = 0.0

    def __post_init__(self) -> None:
        _set(self, "position", _vec3("position", self.position, position=True))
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
        _set(self, "start", _vec3("start", self.start, position=True))
        _set(self, "end", _vec3("end", self.end, position=True))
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
        dp = np.subtract(self.end, self.start)
        if self.rise_time == 0.0:
            # the smooth path's products with s = (t >= t_step, 0, 0, 0, 0), as two rows (before
            # and after the jump), each sample's row taken: the same bits (dp * 0.0 keeps dp's sign)
            dyaw = self.final_yaw - self.yaw
            rows = np.zeros((2, 4, REFERENCE_ORDER))
            for k, s0 in enumerate((0.0, 1.0)):
                rows[k, :3, 0] = dp * s0 + self.start
                rows[k, :3, 1:] = (dp * 0.0)[:, None]
                rows[k, 3, 0] = dyaw * s0 + self.yaw
                rows[k, 3, 1:3] = dyaw * 0.0
            out = _buffers.empty((t.size, 4, REFERENCE_ORDER))  # every row written here
            after = t >= self.t_step
            k = t.size - int(np.count_nonzero(after))
            if after[k:].all():  # sorted times (the simulator's): two slices instead of a gather
                out[:k] = rows[0]
                out[k:] = rows[1]
            else:
                np.take(rows, after.astype(np.intp), axis=0, out=out)
            return out
        out = _zeros(t.size)
        s = smoothstep9((t - self.t_step) / self.rise_time)  # (5, n)
        s = s * self.rise_time ** -np.arange(REFERENCE_ORDER)[:, None]
        # products written in place: no temporary of the table's size
        np.multiply(dp[None, :, None], s.T[:, None, :], out=out[:, :3, :])
        out[:, :3, 0] += self.start
        np.multiply(self.final_yaw - self.yaw, s[:3].T, out=out[:, 3, :3])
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


