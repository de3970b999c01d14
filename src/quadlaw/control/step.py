"""The one calling convention of a compiled controller step, and its function-pointer form.

A built-in family's step and a user's step both have :data:`STEP_SIGNATURE`::

    step(t, state, reference, params, gains, cstate, wrench, aux) -> None

(arguments and units: :mod:`quadlaw.control.user`). The simulator takes a step as numba's
first-class function type (:class:`StepFunction`), so that one compiled loop serves every
controller: the loop is compiled once per machine for a group of options (disturbances,
rotors, floor, plant), the step once per family, and neither is compiled again for the other.
"""

from __future__ import annotations

from typing import Any

from numba import types

_V = types.float64[::1]
STEP_SIGNATURE = types.void(types.float64, _V, types.float64[:, ::1], _V, _V, _V, _V, _V)
"""numba signature of a controller step: ``void(t, state, reference, params, gains, cstate,
wrench, aux)`` with C-contiguous float64 arrays."""
STEP_FUNCTION_TYPE = types.FunctionType(STEP_SIGNATURE)


class StepFunction:
    """A compiled step as numba's first-class function type: the loop takes it as a function
    pointer of :data:`STEP_SIGNATURE`. ``what`` names it in the line that announces its compile."""

    def __init__(self, dispatcher: Any, what: str = "a user's controller step") -> None:
        self.dispatcher = dispatcher
        self.what = what
        self._numba_type_ = STEP_FUNCTION_TYPE
        self._address: int | None = None

    def prepare(self) -> None:
        """Compile (or load from the disk cache) the step now, announced if it compiles."""
        if self._address is None and hasattr(self.dispatcher, "compile"):
            from .._compile import ensure_signature

            ensure_signature(self.dispatcher, STEP_SIGNATURE.args, self.what)

    def __wrapper_address__(self) -> int:  # numba's wrapper-address protocol
        if self._address is None:
            self.dispatcher.compile(STEP_SIGNATURE)
            cres = self.dispatcher.get_compile_result(STEP_SIGNATURE)
            self._address = cres.library.get_pointer_to_function(cres.fndesc.llvm_cfunc_wrapper_name)
        return self._address

    def __call__(self, *args: Any) -> None:  # the loop run as Python (NUMBA_DISABLE_JIT=1)
        self.dispatcher(*args)
