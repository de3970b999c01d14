"""The calling conventions of a compiled controller step, and the function-pointer form the
simulator takes.

A user's step has :data:`STEP_SIGNATURE` (arguments and units: :mod:`quadlaw.control.user`)::

    step(t, state, reference, params, gains, cstate, wrench, aux) -> None

The loop calls every step, a built-in family's or a user's, with one more argument,
:data:`LOOP_SIGNATURE`::

    step(t, state, reference, params, gains, cstate, wrench, aux, trig) -> None

``trig`` (6,) holds (cos phi, sin phi, cos theta, sin theta, cos psi, sin psi) of ``state``
(:func:`quadlaw.plant.kinematics.euler_trig`), which the loop has computed for the plant already:
a cascade needs all six, and computing them again is a measurable share of a step. A
user's step is wrapped in a small adapter that drops ``trig``. The loop takes the step as
numba's first-class function type (:class:`StepFunction`), so that one compiled loop serves
every controller: the loop is compiled once per machine for a group of options (disturbances,
rotors, floor, plant), each family's step once per machine, and a user's step once per
process, none of them again for the others.
"""

from __future__ import annotations

from typing import Any

from numba import types
from numba.core import config as numba_config

_V = types.float64[::1]
STEP_SIGNATURE = types.void(types.float64, _V, types.float64[:, ::1], _V, _V, _V, _V, _V)
"""numba signature of a user's step: ``void(t, state, reference, params, gains, cstate,
wrench, aux)`` with C-contiguous float64 arrays."""
LOOP_SIGNATURE = types.void(types.float64, _V, types.float64[:, ::1], _V, _V, _V, _V, _V, _V)
"""numba signature of a step as the loop calls it: :data:`STEP_SIGNATURE` and ``trig`` (6,)."""
LOOP_FUNCTION_TYPE = types.FunctionType(LOOP_SIGNATURE)
STEP_FUNCTION_TYPE = types.FunctionType(STEP_SIGNATURE)


class StepFunction:
    """A compiled step of :data:`LOOP_SIGNATURE` as numba's first-class function type: the loop
    takes it as a function pointer. ``what`` names it in the line that announces its compile;
    ``cached``: whether its machine code is kept in the disk cache (a user's adapter is not)."""

    def __init__(
        self, dispatcher: Any, what: str, cached: bool = True, family: int | None = None, variant: str = "",
        rebuild: tuple | None = None,
    ) -> None:
        self.dispatcher = dispatcher
        self.what = what
        self.cached = cached
        self.family = family  # the built-in family's code, None for a user's step
        self.variant = variant  # which of the family's entries ("": its main one)
        self.rebuild = rebuild  # (function, arguments) that make it again in another process, or None
        self._numba_type_ = LOOP_FUNCTION_TYPE
        self._address: int | None = None

    def __reduce__(self) -> tuple:
        """A family's step pickles as its ``rebuild`` (its family code and variant, to a worker
        process that compiles); a user's step has none."""
        if self.rebuild is None:
            raise TypeError(f"{self.what} cannot be sent to another process")
        return self.rebuild

    def missing(self) -> bool:
        """Whether the step would compile (neither in memory nor in the disk cache)."""
        from .._compile import known

        try:
            return self._address is None and not known(self.dispatcher, LOOP_SIGNATURE.args)
        except Exception:  # noqa: BLE001 - cannot tell (numba disabled, another layout)
            return False

    def prepare(self) -> None:
        """Compile (or load from the disk cache) the step now, announced if it compiles."""
        if self._address is None and hasattr(self.dispatcher, "compile"):
            from .._compile import FUNCTION_LOCK, ensure_signature

            with FUNCTION_LOCK:  # threads unboxing the step at once: one compile, one notice
                if self._address is None:
                    ensure_signature(self.dispatcher, LOOP_SIGNATURE.args, self.what, cached=self.cached)

    def __wrapper_address__(self) -> int:  # numba's wrapper-address protocol
        if self._address is None:
            from .._compile import FUNCTION_LOCK

            with FUNCTION_LOCK:
                if self._address is None:
                    # as prepare() does: by the argument types, the disk cache's key for what a
                    # worker process compiled (a signature with its return type is another key,
                    # which the cache would not find)
                    self.prepare()
                    self.dispatcher.compile(LOOP_SIGNATURE.args)  # a no-op, or the error prepare() swallows
                    cres = self.dispatcher.get_compile_result(LOOP_SIGNATURE)
                    self._address = cres.library.get_pointer_to_function(cres.fndesc.llvm_cfunc_wrapper_name)
        return self._address

    def __call__(self, *args: Any) -> None:  # the loop run as Python (NUMBA_DISABLE_JIT=1)
        self.dispatcher(*args)


def adapt(user_step: Any, what: str) -> StepFunction:
    """A user's step of :data:`STEP_SIGNATURE` in the loop's form (``trig`` dropped), compiled
    once per process with the user's code inlined into it."""
    def loop_step(t, s, r, pn, gains, cstate, wrench, aux, trig):
        user_step(t, s, r, pn, gains, cstate, wrench, aux)

    if not numba_config.DISABLE_JIT:
        import numba

        loop_step = numba.njit(nogil=True, error_model="numpy")(loop_step)
    return StepFunction(loop_step, what, cached=False)
