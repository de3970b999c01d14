"""A user's controller at compiled speed: a numba step function flown inside the compiled loop.

The simulator calls the step function once per control sample with the documented signature
(:data:`STEP_SIGNATURE`, the loop's own callback order)::

    step(t, state, reference, params, gains, cstate, wrench, aux) -> None

    t         : float             s, time of the control sample
    state     : (12,) float64     measured state [x y z, phi theta psi, velocities, Euler rates]
    reference : (4, 5) float64    rows x y z psi, columns value and derivatives 1-4
    params    : (PACKED_SIZE,)    the controller's nominal vehicle, ``QuadParams.packed``
                                  (offsets ``quadlaw.params.P_*``)
    gains     : (G,) float64      the controller's parameters, laid out by a :class:`Layout`
    cstate    : (C,) float64      the controller's own state per vehicle (integrators, filters),
                                  zero at the start, kept between samples
    wrench    : (4,) float64      out: [T (N), tau_B (N m)]; holds the previous command on entry
    aux       : (4,) float64      out: [phi_c, theta_c, psi_c (rad), limit flags] for the logs

Only the step function is compiled with the user's code; the loop that calls it through a
function pointer is compiled once per machine and cached, like every built-in. The function
must allocate nothing in its hot path (it runs millions of times) and must not raise.
See ``docs/extending.md`` and its template ``examples/extending/my_controller.py``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from typing import Any, ClassVar

import numpy as np
from numba import types
from numba.core import config as numba_config

from ..errors import ParameterError
from ..params import QuadParams
from .controllers import Controller

_V = types.float64[::1]
STEP_SIGNATURE = types.void(types.float64, _V, types.float64[:, ::1], _V, _V, _V, _V, _V)
"""numba signature of a user's step function: ``void(t, state, reference, params, gains,
cstate, wrench, aux)`` with C-contiguous float64 arrays."""
STEP_FUNCTION_TYPE = types.FunctionType(STEP_SIGNATURE)


@dataclasses.dataclass(frozen=True)
class Layout:
    """Named fields of a flat parameter vector, offsets generated from the declaration.

    ``Layout(kp=3, kv=3, mass_scale=1)`` lays out ``kp`` at 0-2, ``kv`` at 3-5 and
    ``mass_scale`` at 6. Read offsets as module constants for compiled code
    (``KP = layout.offset("kp")``: numba freezes module globals at compile time) and build
    vectors by name with :meth:`pack`.
    """

    sizes: Mapping[str, int]

    def __init__(self, **sizes: int) -> None:
        for name, n in sizes.items():
            if not isinstance(n, (int, np.integer)) or isinstance(n, bool) or n < 1:
                raise ParameterError(f"layout field {name!r} must have an int size >= 1, got {n!r}")
        object.__setattr__(self, "sizes", dict(sizes))

    @property
    def size(self) -> int:
        """Total length of the vector."""
        return int(sum(self.sizes.values()))

    def offset(self, name: str) -> int:
        """First index of field ``name``."""
        o = 0
        for field, n in self.sizes.items():
            if field == name:
                return o
            o += n
        raise ParameterError(f"unknown field {name!r}; fields: {', '.join(self.sizes) or '(none)'}")

    def offsets(self, *names: str) -> tuple[int, ...]:
        """Offsets of several fields, in the order asked."""
        return tuple(self.offset(n) for n in names)

    def pack(self, **values: Any) -> np.ndarray:
        """The vector (size,) from every field by name; a scalar fills a field of size > 1."""
        missing = [n for n in self.sizes if n not in values]
        unknown = sorted(set(values) - set(self.sizes))
        if missing or unknown:
            raise ParameterError(
                f"layout needs exactly its fields ({', '.join(self.sizes)}); "
                + (f"missing: {', '.join(missing)}" if missing else "")
                + ("; " if missing and unknown else "")
                + (f"unknown: {', '.join(unknown)}" if unknown else "")
            )
        out = np.empty(self.size)
        for name, n in self.sizes.items():
            v = np.asarray(values[name], dtype=float)
            if v.ndim > 1 or (v.ndim == 1 and v.shape[0] != n):
                raise ParameterError(f"field {name!r} has size {n}, got shape {v.shape}")
            if not np.all(np.isfinite(v)):
                raise ParameterError(f"field {name!r} must be finite, got {values[name]!r}")
            o = self.offset(name)
            out[o : o + n] = v
        return out

    def unpack(self, vector: object) -> dict[str, float | np.ndarray]:
        """The fields of a packed vector by name (size-1 fields as floats)."""
        v = np.asarray(vector, dtype=float)
        if v.shape != (self.size,):
            raise ParameterError(f"vector must have shape ({self.size},), got {v.shape}")
        out: dict[str, float | np.ndarray] = {}
        for name, n in self.sizes.items():
            o = self.offset(name)
            out[name] = float(v[o]) if n == 1 else v[o : o + n].copy()
        return out


class _StepFunction:
    """A compiled step function as numba's first-class function type: the loop takes it as a
    function pointer of :data:`STEP_SIGNATURE`, so one cached loop serves every user's step."""

    def __init__(self, dispatcher: Any) -> None:
        self.dispatcher = dispatcher
        self._numba_type_ = STEP_FUNCTION_TYPE
        self._address: int | None = None

    def __wrapper_address__(self) -> int:  # numba's wrapper-address protocol
        if self._address is None:
            self.dispatcher.compile(STEP_SIGNATURE)
            cres = self.dispatcher.get_compile_result(STEP_SIGNATURE)
            self._address = cres.library.get_pointer_to_function(cres.fndesc.llvm_cfunc_wrapper_name)
        return self._address

    def __call__(self, *args: Any) -> None:  # the loop run as Python (NUMBA_DISABLE_JIT=1)
        self.dispatcher(*args)


@dataclasses.dataclass(frozen=True, eq=False)
class UserController(Controller):
    """A controller whose step is the user's numba function (see the module docstring).

    step : an ``@numba.njit`` function with :data:`STEP_SIGNATURE`;
    gains : the (G,) parameter vector, or a function ``(params, dt) -> (G,)`` of the nominal
        vehicle and the control period (s), called once per distinct nominal vehicle;
    state_size : length C of the per-vehicle controller state (>= 0);
    name : for reports and results.
    """

    step: Any
    gains: np.ndarray | Callable[[QuadParams, float], Any]
    state_size: int = 0
    name: str = "user"  # type: ignore[misc]

    compiled: ClassVar[bool] = True

    def __post_init__(self) -> None:
        if not numba_config.DISABLE_JIT and not hasattr(self.step, "get_compile_result"):
            raise ParameterError(
                f"step must be a numba.njit function with signature {STEP_SIGNATURE}, got {type(self.step).__name__}"
            )
        if not callable(self.step):
            raise ParameterError(f"step must be a function, got {type(self.step).__name__}")
        if not isinstance(self.state_size, (int, np.integer)) or isinstance(self.state_size, bool) or self.state_size < 0:
            raise ParameterError(f"state_size must be an int >= 0, got {self.state_size!r}")
        if not isinstance(self.name, str) or not self.name:
            raise ParameterError(f"name must be a non-empty string, got {self.name!r}")
        if not callable(self.gains):
            object.__setattr__(self, "gains", self._checked(self.gains))
        object.__setattr__(self, "_function", _StepFunction(self.step))

    @staticmethod
    def _checked(gains: object) -> np.ndarray:
        g = np.array(gains, dtype=float)
        if g.ndim != 1 or g.shape[0] < 1:
            raise ParameterError(f"gains must be a 1-D vector with at least one entry, got shape {g.shape}")
        if not np.all(np.isfinite(g)):
            raise ParameterError("gains must be finite")
        return np.ascontiguousarray(g)

    def spec(self, params: QuadParams, dt: float) -> np.ndarray:
        """The gains vector for the nominal vehicle ``params`` and control period dt (s)."""
        return self._checked(self.gains(params, dt)) if callable(self.gains) else self.gains

    def describe(self) -> str:
        return self.name

    @property
    def registry_name(self) -> str:
        return self.name

    def output(
        self, params: QuadParams, state: object, reference: object, t: float = 0.0, dt: float = 1e-3
    ) -> np.ndarray:
        """Wrench (N, 4) of one control sample for states (N, 12) and references (N, 4, 5),
        each vehicle from a zero controller state (for checks and analysis)."""
        s = np.ascontiguousarray(np.atleast_2d(np.asarray(state, dtype=float)))
        r = np.ascontiguousarray(np.asarray(reference, dtype=float).reshape(-1, 4, 5))
        if s.shape[1:] != (12,) or r.shape[0] != s.shape[0]:
            raise ParameterError(f"state (N, 12) and reference (N, 4, 5) must match, got {s.shape} and {r.shape}")
        gains = np.ascontiguousarray(self.spec(params, dt), dtype=float)
        packed = np.ascontiguousarray(params.packed)
        out = np.zeros((s.shape[0], 4))
        aux = np.zeros(4)
        for i in range(s.shape[0]):
            cstate = np.zeros(max(1, int(self.state_size)))
            self.step(float(t), s[i], r[i], packed, gains, cstate, out[i], aux)
        return out

    @property
    def function(self) -> _StepFunction:
        """The step as the compiled loop takes it."""
        return self._function  # type: ignore[attr-defined]
