"""The reference interface (:class:`Reference`) and what the references share: the degree-9
smooth step, the validation of vector fields, the state at rest."""

from __future__ import annotations

import abc
import math
from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np
from numpy.polynomial import polynomial as P

from .. import _buffers
from ..errors import ParameterError, check_finite, check_number
from ..plant.conventions import POSITION, PSI, REFERENCE_ORDER, STATE_SIZE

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


def _vec3(name: str, value: Any, position: bool = False) -> Vec3:
    """Validate a length-3 finite vector field and return it as a tuple of floats;
    ``position``: a length in m, each component within MAX_POSITION (:func:`_length`)."""
    if isinstance(value, (str, bytes)) or not np.iterable(value):
        raise ParameterError(f"{name} must be a sequence of 3 numbers (x, y, z), got {value!r}")
    items = [check_number(f"{name}[{i}]", v) for i, v in enumerate(value)]
    if len(items) != 3:
        raise ParameterError(f"{name} must have 3 components (x, y, z), got {len(items)}: {value!r}")
    out = tuple(check_finite(f"{name}[{i}]", v) for i, v in enumerate(items))
    if position:
        for i, v in enumerate(out):
            _length(f"{name}[{i}]", v)
    return out  # type: ignore[return-value]


def _length(name: str, value: float) -> float:
    """A length (m) within MAX_POSITION of zero, else ParameterError naming ``name``."""
    v = check_finite(name, value)
    if abs(v) > MAX_POSITION:
        raise ParameterError(f"{name} must be within {MAX_POSITION:g} m (a flight's positions stay there), got {value!r}")
    return v


def _set(obj: object, field: str, value: Any) -> None:
    object.__setattr__(obj, field, value)


def _fmt(v: Sequence[float]) -> str:
    return "(" + ", ".join(f"{x:g}" for x in v) + ")"


def _harmonic(theta: np.ndarray, omega: float, fn: str) -> np.ndarray:
    """``d^k/dt^k`` of ``sin``/``cos(theta(t))`` with ``theta' = omega``, k = 0..4, shape (n, 5)."""
    k = np.arange(REFERENCE_ORDER)
    out = _buffers.empty((theta.shape[0], REFERENCE_ORDER))  # in place from here: no temporaries
    np.add(theta[:, None], k * (math.pi / 2.0), out=out)
    (np.sin if fn == "sin" else np.cos)(out, out=out)
    return np.multiply(out, omega**k, out=out)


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
    """(n, 4, 5) zeros; a long one from the pool, whose pages stay mapped (``quadlaw._buffers``)."""
    return _buffers.zeros((n, 4, REFERENCE_ORDER))


