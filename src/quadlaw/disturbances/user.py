"""A user's disturbance at compiled speed: a numba function flown inside the compiled loop.

The simulator calls the function at every RK4 stage (times t, t + dt/2 twice, t + dt) with
the documented signature (:data:`DISTURBANCE_SIGNATURE`)::

    force(t, state, wrench, rotor_speed, vehicle, params, dstate, out) -> None

    t           : float           s, the stage's time
    state       : (12,) float64   the plant's state [x y z, phi theta psi, velocities, Euler rates]
    wrench      : (4,) float64    the wrench the plant receives [T (N), tau_B (N m)]: the command
                                  under ideal actuators, the rotors' under the rotor plant
    rotor_speed : (4,) float64    rad/s, the rotor speeds under the rotor plant (zeros otherwise)
    vehicle     : (PACKED_SIZE,)  the plant's packed parameters (``quadlaw.params.P_*``)
    params      : (P,) float64    the disturbance's parameters, laid out by its :class:`Layout`
    dstate      : (S,) float64    its own state per vehicle, zero at the start, kept between calls
    out         : (6,) float64    out, zero on entry: [f_W (N, world x y z), tau_B (N m, body)]

The force and torque enter the plant as the built-in ``world-force`` and ``body-torque``
kinds do: ``a_xyz += f_W / m`` and ``w_B' += J^-1 tau_B`` (eqs. 16-17's channels). The
function must allocate nothing and must not raise. ``params`` may be one row for every
vehicle, or a function ``(rng, vehicle) -> row`` realized once per vehicle from that
vehicle's generator (the simulator's seeds), as the built-ins draw their random parameters.
See ``docs/extending.md`` and its template ``examples/extending/ground_effect.py``.
"""

from __future__ import annotations

import dataclasses
import inspect
import math
from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np
from numba import types
from numba.core import config as numba_config

from .._jit import njit_borrow, typing_line
from ..errors import ParameterError
from ..plant.kinematics import euler
from ..layout import Field, Layout
from ..plant.model import _inverse_euler_rates_cs, euler_rate_matrix_inverse
from ..plant.params import P_JINV, P_MASS, QuadParams
from .base import Disturbance

_V = types.float64[::1]
DISTURBANCE_SIGNATURE = types.void(types.float64, _V, _V, _V, _V, _V, _V, _V)
"""numba signature of a user's disturbance: ``void(t, state, wrench, rotor_speed, vehicle,
params, dstate, out)`` with C-contiguous float64 arrays."""
DISTURBANCE_ARGUMENTS = ("t", "state", "wrench", "rotor_speed", "vehicle", "params", "dstate", "out")
_FUNCTION_TYPE = types.FunctionType(DISTURBANCE_SIGNATURE)


@njit_borrow
def add_wrench_into(f: np.ndarray, s: np.ndarray, p: np.ndarray, out: np.ndarray) -> None:
    """Channel accelerations (6,) of a world force f[0:3] (N) and a body torque f[3:6] (N m)
    at state s added to out: f_W / m, and R_omega^-1 J^-1 tau_B on the Euler channels."""
    m = p[P_MASS]
    for a in range(3):
        out[a] += f[a] / m
    tx, ty, tz = f[3], f[4], f[5]
    if tx == 0.0 and ty == 0.0 and tz == 0.0:
        return
    k = P_JINV
    ax = p[k] * tx + p[k + 1] * ty + p[k + 2] * tz
    ay = p[k + 3] * tx + p[k + 4] * ty + p[k + 5] * tz
    az = p[k + 6] * tx + p[k + 7] * ty + p[k + 8] * tz
    phi, theta, _ = euler(s)
    e0, e1, e2 = _inverse_euler_rates_cs(math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta), ax, ay, az)
    out[3] += e0
    out[4] += e1
    out[5] += e2


def wrench_accelerations(f: np.ndarray, s: np.ndarray, params: QuadParams) -> np.ndarray:
    """:func:`add_wrench_into` in Python (for evaluation outside the loop): the channel
    accelerations (6,) of a world force f[0:3] (N) and a body torque f[3:6] (N m) at state s,
    f_W / m and R_omega^-1 J^-1 tau_B."""
    f = np.asarray(f, dtype=float)
    J_inv = np.asarray(params.packed[P_JINV:P_JINV + 9], dtype=float).reshape(3, 3)
    phi, theta, _ = euler(np.asarray(s, dtype=float))
    return np.concatenate([f[:3] / params.mass, euler_rate_matrix_inverse(phi, theta) @ (J_inv @ f[3:6])])


class DisturbanceFunction:
    """A user's disturbance as numba's first-class function type: the loop takes it as a
    function pointer, compiled once per process (one per function: instances share it)."""

    def __init__(self, dispatcher: Any, what: str) -> None:
        self.dispatcher = dispatcher
        self.what = what
        self._numba_type_ = _FUNCTION_TYPE
        self._address: int | None = None

    def prepare(self) -> None:
        """Compile the function now (announced) and take its address; a compile error is one
        line naming it. Once per function, whichever thread asks first (the others wait)."""
        if self._address is not None or not hasattr(self.dispatcher, "compile"):
            return
        from .._compile import FUNCTION_LOCK, ensure_signature

        with FUNCTION_LOCK:
            if self._address is not None:
                return
            ensure_signature(self.dispatcher, DISTURBANCE_SIGNATURE.args, self.what, cached=False)
            try:
                self.dispatcher.compile(DISTURBANCE_SIGNATURE.args)
            except Exception as e:  # noqa: BLE001 - numba's TypingError, LoweringError, ...
                raise ParameterError(
                    f"{self.what} does not compile as ({', '.join(DISTURBANCE_ARGUMENTS)}): "
                    f"void(float64, float64[::1] x 7): {typing_line(e)}"
                ) from None
            cres = self.dispatcher.get_compile_result(DISTURBANCE_SIGNATURE)
            self._address = cres.library.get_pointer_to_function(cres.fndesc.llvm_cfunc_wrapper_name)

    def __wrapper_address__(self) -> int:  # numba's wrapper-address protocol
        if self._address is None:
            self.prepare()
        return self._address

    def __call__(self, *args: Any) -> None:  # the loop run as Python (NUMBA_DISABLE_JIT=1)
        self.dispatcher(*args)


_ADAPTED: dict[int, tuple[Any, DisturbanceFunction]] = {}


def _adapted(fn: Any) -> DisturbanceFunction:
    """The loop's form of a user's function, one per function per process."""
    found = _ADAPTED.get(id(fn))
    if found is not None and found[0] is fn:
        return found[1]
    name = getattr(getattr(fn, "py_func", fn), "__name__", "force")

    def loop_force(t, s, u, w, pv, prm, ds, out):
        fn(t, s, u, w, pv, prm, ds, out)

    if not numba_config.DISABLE_JIT:
        import numba

        loop_force = numba.njit(nogil=True, error_model="numpy")(loop_force)
    out = DisturbanceFunction(loop_force, f"the disturbance {name!r} of a UserDisturbance")
    _ADAPTED[id(fn)] = (fn, out)
    return out


def _check_arguments(fn: Any) -> None:
    py = getattr(fn, "py_func", fn)
    try:
        sig = inspect.signature(py)
    except (TypeError, ValueError):
        return
    positional = [p for p in sig.parameters.values() if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
    if len(positional) != len(DISTURBANCE_ARGUMENTS):
        raise ParameterError(
            f"force {getattr(py, '__name__', py)!r} must take {len(DISTURBANCE_ARGUMENTS)} arguments "
            f"({', '.join(DISTURBANCE_ARGUMENTS)}) (quadlaw.disturbances.user.DISTURBANCE_SIGNATURE), "
            f"got {len(positional)}: {sig}"
        )


@dataclasses.dataclass(frozen=True, eq=False)
class UserDisturbance(Disturbance):
    """A disturbance whose force and torque are the user's numba function (module docstring).

    force : an ``@numba.njit`` function with :data:`DISTURBANCE_SIGNATURE`;
    layout : the :class:`quadlaw.Layout` of its parameters;
    params : the values, as a dict for ``layout.pack`` or a (P,) vector, or a function
        ``(rng, vehicle) -> dict or (P,)`` drawn once per vehicle from its generator;
    state_size : length S of its own per-vehicle state (>= 0);
    name : for reports;
    bounds : (6,) hard bound of its channel accelerations (m/s^2, rad/s^2; inf: unbounded),
        what ``bound()`` returns.
    """

    force: Any
    layout: Layout
    params: Any = None
    state_size: int = 0
    name: str = "user"  # type: ignore[misc]
    bounds: Sequence[float] = (np.inf,) * 6

    user: ClassVar[bool] = True

    def __post_init__(self) -> None:
        if not numba_config.DISABLE_JIT and not hasattr(self.force, "get_compile_result"):
            raise ParameterError(
                f"force must be a numba.njit function with signature {DISTURBANCE_SIGNATURE}, "
                f"got {type(self.force).__name__}"
            )
        _check_arguments(self.force)
        if not isinstance(self.layout, Layout):
            raise ParameterError(f"layout must be a quadlaw.Layout, got {type(self.layout).__name__}")
        if isinstance(self.state_size, bool) or not isinstance(self.state_size, (int, np.integer)) or self.state_size < 0:
            raise ParameterError(f"state_size must be an int >= 0, got {self.state_size!r}")
        if not isinstance(self.name, str) or not self.name:
            raise ParameterError(f"name must be a non-empty string, got {self.name!r}")
        b = np.asarray(self.bounds, dtype=float)
        if b.shape != (6,) or np.any(np.isnan(b)) or np.any(b < 0):
            raise ParameterError(f"bounds must be 6 values >= 0 (inf: unbounded), got {self.bounds!r}")
        if not callable(self.params):
            object.__setattr__(self, "params", self._row(self.params))
        object.__setattr__(self, "_function", _adapted(self.force))

    def _row(self, values: object) -> np.ndarray:
        if values is None:
            values = {}
        if isinstance(values, dict):
            row = self.layout.pack(values)
        else:
            row = np.array(values, dtype=float)
        if row.shape != (self.layout.stop,):
            raise ParameterError(
                f"params of disturbance {self.name!r} must have {self.layout.stop} entries (layout "
                f"{self.layout.name!r}: {', '.join(self.layout.names)}), got shape {row.shape}"
            )
        if not np.all(np.isfinite(row)):
            raise ParameterError(f"params of disturbance {self.name!r} must be finite, got {row.tolist()}")
        return np.ascontiguousarray(row)

    # -- what the loop flies -------------------------------------------------------------------
    @property
    def function(self) -> DisturbanceFunction:
        """The function as the compiled loop takes it."""
        return self._function  # type: ignore[attr-defined]

    def rows(self, n_vehicles: int, rngs: Sequence[np.random.Generator], params: Sequence[QuadParams]) -> np.ndarray:
        """Parameter rows (1 or n_vehicles, P): one shared row, or one draw per vehicle."""
        if not callable(self.params):
            return self.params[None, :]
        return np.ascontiguousarray(np.stack([self._row(self.params(rngs[i], params[i])) for i in range(n_vehicles)]))

    def terms(self, n_vehicles: int, rngs: Sequence[np.random.Generator], params: Sequence[QuadParams]) -> list:
        """None: a user disturbance flies through its own function pointer, not the kinds' table."""
        return []

    def bound(self) -> np.ndarray:
        return np.asarray(self.bounds, dtype=float).copy()

    def describe(self) -> str:
        return self.name

    def evaluate(
        self, t: object, state: object, params: QuadParams, rng: np.random.Generator | None = None,
        wrench: object | None = None, rotor_speed: object | None = None,
    ) -> np.ndarray:
        """Channel accelerations (K, 6) at times t (K,) and states (K, 12) of one vehicle's
        realisation (drawn from ``rng``, default seed 0) from a zero own state, with the
        applied ``wrench`` (4,) or (K, 4) (default: hover) and ``rotor_speed`` (default: zeros)."""
        tt = np.atleast_1d(np.asarray(t, dtype=float))
        k = tt.shape[0]
        ss = np.ascontiguousarray(np.broadcast_to(np.asarray(state, dtype=float), (k, 12)))
        hover = [params.hover_thrust, 0.0, 0.0, 0.0]
        uu = np.ascontiguousarray(np.broadcast_to(np.asarray(hover if wrench is None else wrench, dtype=float), (k, 4)))
        ww = np.ascontiguousarray(np.broadcast_to(
            np.zeros(4) if rotor_speed is None else np.asarray(rotor_speed, dtype=float), (k, 4)))
        row = self.rows(1, [rng or np.random.default_rng(0)], [params])[0].copy()
        ds = np.zeros(self.state_size)
        pv = np.ascontiguousarray(params.packed)
        out = np.zeros((k, 6))
        f = np.zeros(6)
        for j in range(k):
            f[:] = 0.0
            self.force(float(tt[j]), ss[j].copy(), uu[j].copy(), ww[j].copy(), pv, row, ds, f)
            out[j] = wrench_accelerations(f, ss[j], params)
        return out


_COMPOSED: dict[tuple[int, ...], tuple[tuple[Any, ...], Any]] = {}


def _composed_function(parts: Sequence[UserDisturbance]) -> Any:
    """One numba function calling each part's function on its slice of the parameters and of
    the own state, each into a zeroed scratch (the last 6 floats of the own state), summed into
    out; one per combination of functions per process."""
    fns = tuple(d.force for d in parts)
    key = tuple(id(f) for f in fns)
    found = _COMPOSED.get(key)
    if found is not None and all(a is b for a, b in zip(found[0], fns)):
        return found[1]
    p_edges = np.cumsum([0] + [d.layout.stop for d in parts]).tolist()
    s_edges = np.cumsum([0] + [int(d.state_size) for d in parts]).tolist()

    def pair(first: Any, k: int) -> Any:
        """first (parts before k, already composed) then part k."""
        fn, p0, p1, s0, s1, scratch = fns[k], p_edges[k], p_edges[k + 1], s_edges[k], s_edges[k + 1], s_edges[-1]

        def both(t, s, u, w, pv, prm, ds, out):
            first(t, s, u, w, pv, prm, ds, out)
            tmp = ds[scratch : scratch + 6]
            for c in range(6):
                tmp[c] = 0.0
            fn(t, s, u, w, pv, prm[p0:p1], ds[s0:s1], tmp)
            for c in range(6):
                out[c] += tmp[c]

        return both if numba_config.DISABLE_JIT else numba.njit(nogil=True)(both)

    def first_part() -> Any:
        fn, p1, s1 = fns[0], p_edges[1], s_edges[1]

        def head(t, s, u, w, pv, prm, ds, out):
            fn(t, s, u, w, pv, prm[0:p1], ds[0:s1], out)

        return head if numba_config.DISABLE_JIT else numba.njit(nogil=True)(head)

    import numba

    composed = first_part()
    for k in range(1, len(fns)):
        composed = pair(composed, k)
    _COMPOSED[key] = (fns, composed)
    return composed


def compose(parts: Sequence[UserDisturbance]) -> UserDisturbance:
    """Several user disturbances as one (their forces and torques add): the parameters and own
    states side by side, each part realized from the vehicle's generator in order."""
    parts = tuple(parts)
    if len(parts) == 1:
        return parts[0]
    fields = [Field(f"{k}.{f.name}", f.size, f.unit, f.doc) for k, d in enumerate(parts) for f in d.layout.fields]
    layout = Layout(" + ".join(d.layout.name for d in parts), fields)

    def rows(rng: np.random.Generator, vehicle: QuadParams) -> np.ndarray:
        return np.concatenate([d.rows(1, [rng], [vehicle])[0] for d in parts])

    shared = not any(callable(d.params) for d in parts)
    params: Any = np.concatenate([d.params for d in parts]) if shared else rows
    bounds = np.sum([d.bound() for d in parts], axis=0)
    return UserDisturbance(
        _composed_function(parts), layout, params, state_size=sum(int(d.state_size) for d in parts) + 6,
        name=" + ".join(d.name for d in parts), bounds=tuple(bounds),
    )


def split_user(disturbances: Sequence[Disturbance]) -> tuple[list[Disturbance], UserDisturbance | None]:
    """The built-in disturbances and the user disturbances among them as one (None if none)."""
    users = [d for d in disturbances if isinstance(d, UserDisturbance)]
    rest = [d for d in disturbances if not isinstance(d, UserDisturbance)]
    return rest, (compose(users) if users else None)
