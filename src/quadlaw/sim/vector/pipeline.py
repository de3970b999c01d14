"""The vector kernel's control sample as a pipeline of block stages, each compiled on its own
and called through a function pointer (:class:`BlockStage`), chosen once per flight in Python
(:func:`control_pipeline`).

Each stage is a loop over a block's lanes (:mod:`.block`) around one lane function of
:mod:`.cascade`, :mod:`.laws` or :mod:`.se3`, inlined into the loop so that LLVM vectorizes it;
the stages pass their results through the block's fields (``le``, ``lu``, ``je``, ``ju``,
``cas``). A flight compiles only the stages of its family, its outer laws and its derivative
mode, and every flight shares them: the kernel (``kernel._run_chunk``) is one compiled
function for every family, and a stage once per machine for all the flights that use it. A
call through a pointer costs a few nanoseconds per block and control sample, against the
thousands of operations of a stage.

    fl:          position_inputs -> values (x y z) -> thrust_attitude
                 -> rates (closed_loop_inputs -> jets -> closed_loop_rates [-> bound_rates]
                    | flat_rates | zero_rates)
                 -> attitude_inputs -> values (phi theta psi) -> torque
    small-angle: position_inputs -> values (x y z) -> small_thrust_attitude -> zero_rates
                 -> small_integrate -> attitude_inputs -> values (phi theta psi) -> small_torque
    se3:         se3_sample
"""

from __future__ import annotations

import collections
import functools
from collections.abc import Sequence
from typing import Any

from numba import types

from ..._compile import known
from ..._jit import njit_pointer
from ...control.families import cascade as C
from ...control.laws import LAW_BACKSTEPPING, LAW_PD, LAW_SMC, LAW_SMC_EQ
from . import cascade, laws, se3
from .block import LANES, lanes

L = LANES
STAGE_SIGNATURE = types.void(types.float64[::1])
"""numba signature of a block stage: ``void(w)``, w one block's storage (:func:`.block.new_block`)."""
STAGE_TYPE = types.FunctionType(STAGE_SIGNATURE)
MAX_STAGES = 11
"""Stages of the longest pipeline (small-angle, closed-loop bounded); shorter ones are padded with
:func:`nothing`, so that every pipeline has one numba type and the kernel one specialization."""


class BlockStage:
    """A compiled block stage as numba's first-class function type (the kernel takes it as a
    function pointer, as ``control.step.StepFunction`` a controller's step)."""

    def __init__(self, dispatcher: Any, name: str) -> None:
        self.dispatcher = dispatcher
        self.name = name
        self._numba_type_ = STAGE_TYPE
        self._address: int | None = None

    def missing(self) -> bool:
        """Whether the stage would compile (neither in memory nor in the disk cache)."""
        try:
            return self._address is None and not known(self.dispatcher, STAGE_SIGNATURE.args)
        except Exception:  # noqa: BLE001 - cannot tell (numba disabled, another layout)
            return False

    def prepare(self) -> None:
        """Compile (or load from the disk cache) the stage now, silently (the kernel's line
        announces its stages with it)."""
        if self._address is None and hasattr(self.dispatcher, "compile"):
            self.dispatcher.compile(STAGE_SIGNATURE.args)

    def __wrapper_address__(self) -> int:  # numba's wrapper-address protocol
        if self._address is None:
            self.prepare()
            cres = self.dispatcher.get_compile_result(STAGE_SIGNATURE)
            self._address = cres.library.get_pointer_to_function(cres.fndesc.llvm_cfunc_wrapper_name)
        return self._address

    def __call__(self, w: Any) -> None:  # the kernel run as Python (NUMBA_DISABLE_JIT=1)
        self.dispatcher(w)

    def __repr__(self) -> str:
        return f"BlockStage({self.name})"


class Pipeline(collections.namedtuple("Stages", [f"stage{i}" for i in range(MAX_STAGES)])):
    """The MAX_STAGES block stages of a control sample, in order, padded with :func:`nothing`
    (a named tuple: numba types it as one homogeneous tuple of function pointers, which the
    kernel iterates); ``names`` what it is in words; ``integrals`` whether the family keeps the
    position error's integrals and the filter's state in the block (the cascade families: the
    kernel writes them back)."""

    names: str
    integrals: bool

    def missing(self) -> list[BlockStage]:
        """The distinct stages that would compile."""
        return [s for s in dict.fromkeys(self) if s.missing()]

    def prepare(self) -> None:
        """Compile (or load) every stage now."""
        for s in dict.fromkeys(self):
            s.prepare()


Pipeline._numba_type_ = types.NamedUniTuple(STAGE_TYPE, MAX_STAGES, Pipeline)  # the compile probe's key


def _pipeline(names: Sequence[str], integrals: bool = False) -> Pipeline:
    control = Pipeline(*(STAGES[n] for n in [*names] + ["nothing"] * (MAX_STAGES - len(names))))
    control.names = " -> ".join(names)
    control.integrals = integrals
    return control


def _stage(fn: Any) -> BlockStage:
    return BlockStage(njit_pointer(fn), fn.__name__)


# -- the stages ---------------------------------------------------------------------------------
# Lane loops over L vectorize when their body is large; a small body LLVM unrolls eight times
# instead, and the unrolled code stays scalar: such loops run over block.lanes(w), a count LLVM
# cannot know (benchmarks/vector_asm.py shows which is which).


def nothing(w):
    """No operation (a short pipeline's padding)."""


def position_inputs(w):
    """The position channels' law inputs (errors, reference accelerations) on every lane."""
    for l in range(L):
        cascade.position_inputs(w, l)


def thrust_attitude(w):
    """The fl family's limits and eq. (10) on every lane."""
    for l in range(L):
        cascade.thrust_attitude(w, l)


def small_thrust_attitude(w):
    """The small-angle family's limits, linearized attitude map and clamp on every lane."""
    for l in range(L):
        cascade.small_thrust_attitude(w, l)


def small_integrate(w):
    """The small-angle family's integrals' update on every lane."""
    for l in range(L):
        cascade.small_integrate(w, l)


def closed_loop_inputs(w):
    """The outer law's jet inputs for the closed-loop derivatives on every lane."""
    for l in range(L):
        cascade.closed_loop_inputs(w, l)


def closed_loop_rates(w):
    """The commanded attitude's closed-loop derivatives from the law's jets on every lane."""
    for l in range(L):
        cascade.closed_loop_rates(w, l)


def bound_rates(w):
    """The closed-loop derivatives clipped (the bounded mode) on every lane."""
    for l in range(lanes(w)):
        cascade.bound_rates(w, l)


def small_closed_loop_rates(w):
    """The small-angle family's closed-loop derivatives (its map and clamp) on every lane."""
    for l in range(L):
        cascade.small_closed_loop_rates(w, l)


def small_flat_rates(w):
    """The small-angle family's flat derivatives (its map and clamp) on every lane."""
    for l in range(L):
        cascade.small_flat_rates(w, l)


def filter_rates(w):
    """The filter mode's derivatives of the commanded attitude on every lane."""
    for l in range(L):
        cascade.filter_rates(w, l)


def torque_ablated(w):
    """Eq. (11) with Remark 1's ablated terms removed on every lane."""
    for l in range(L):
        cascade.torque_ablated(w, l)


def flat_rates(w):
    """The commanded attitude's derivatives from the reference's flat outputs on every lane."""
    for l in range(L):
        cascade.flat_rates(w, l)


def zero_rates(w):
    """The commanded attitude's derivatives zero on every lane."""
    for l in range(lanes(w)):
        cascade.zero_rates(w, l)


def attitude_inputs(w):
    """The attitude channels' law inputs on every lane."""
    for l in range(lanes(w)):
        cascade.attitude_inputs(w, l)


def torque(w):
    """Eq. (11): the torque from the attitude law's values on every lane."""
    for l in range(L):
        cascade.torque(w, l)


def small_torque(w):
    """tau = J u_eta (the small-angle family) on every lane."""
    for l in range(lanes(w)):
        cascade.small_torque(w, l)


def se3_sample(w):
    """The se3 family's control sample on every lane."""
    for l in range(L):
        se3.control(w, l)


def pd_position(w):
    """The PD law's values on x y z of every lane (le -> lu)."""
    for l in range(lanes(w)):
        laws.pd_values(w, l, 0)


def pd_attitude(w):
    """The PD law's values on phi theta psi of every lane."""
    for l in range(lanes(w)):
        laws.pd_values(w, l, 3)


def backstepping_position(w):
    """The backstepping law's values on x y z of every lane."""
    for l in range(L):
        laws.backstepping_values(w, l, 0)


def backstepping_attitude(w):
    """The backstepping law's values on phi theta psi of every lane."""
    for l in range(L):
        laws.backstepping_values(w, l, 3)


def smc_position(w):
    """The SMC law's values on x y z of every lane."""
    for l in range(L):
        laws.smc_values(w, l, 0)


def smc_attitude(w):
    """The SMC law's values on phi theta psi of every lane."""
    for l in range(L):
        laws.smc_values(w, l, 3)


def smc_eq_position(w):
    """The SMC-eq law's values on x y z of every lane."""
    for l in range(L):
        laws.smc_eq_values(w, l, 0)


def smc_eq_attitude(w):
    """The SMC-eq law's values on phi theta psi of every lane."""
    for l in range(L):
        laws.smc_eq_values(w, l, 3)


def pd_jets(w):
    """The PD law's jets on x y z of every lane (je -> ju)."""
    for l in range(L):
        laws.pd_jets(w, l)


def backstepping_jets(w):
    """The backstepping law's jets on x y z of every lane."""
    for l in range(L):
        laws.backstepping_jets(w, l)


def smc_jets(w):
    """The SMC law's jets on x y z of every lane."""
    for l in range(L):
        laws.smc_jets(w, l)


def smc_eq_jets(w):
    """The SMC-eq law's jets on x y z of every lane."""
    for l in range(L):
        laws.smc_eq_jets(w, l)


STAGES: dict[str, BlockStage] = {
    fn.__name__: _stage(fn) for fn in (
        nothing, position_inputs, thrust_attitude, small_thrust_attitude, small_integrate, closed_loop_inputs,
        closed_loop_rates, bound_rates, flat_rates, zero_rates, attitude_inputs, torque, small_torque, se3_sample,
        small_closed_loop_rates, small_flat_rates, filter_rates, torque_ablated,
        pd_position, pd_attitude, backstepping_position, backstepping_attitude, smc_position, smc_attitude,
        smc_eq_position, smc_eq_attitude, pd_jets, backstepping_jets, smc_jets, smc_eq_jets,
    )
}
"""Every block stage by name, compiled on first use."""
LAW_NAMES = {LAW_PD: "pd", LAW_BACKSTEPPING: "backstepping", LAW_SMC: "smc", LAW_SMC_EQ: "smc_eq"}
"""The outer laws (codes) by the names of their stages."""


def _rates(small: bool, pos: str, mode: int) -> list[str]:
    """The stages of the commanded attitude's derivatives (mode) of a cascade family."""
    if mode in (C.DERIV_CLOSED_LOOP, C.DERIV_BOUNDED):
        rates = ["closed_loop_inputs", f"{pos}_jets", "small_closed_loop_rates" if small else "closed_loop_rates"]
        return rates + (["bound_rates"] if mode == C.DERIV_BOUNDED else [])
    if mode == C.DERIV_FLAT:
        return ["small_flat_rates" if small else "flat_rates"]
    if mode == C.DERIV_FILTER:
        return ["filter_rates"]
    return ["zero_rates"]


@functools.cache
def control_pipeline(
    family: str, pos_law: int = LAW_PD, att_law: int = LAW_PD, mode: int = C.DERIV_ZERO, ablated: bool = False,
) -> Pipeline:
    """The stages of a control sample: family "se3", or a cascade family, "fl" or "small-angle"
    (position law, attitude law, derivative mode: codes; ablated: the fl family's eq. (11)
    with Remark 1's terms removed)."""
    if family == "se3":
        return _pipeline(["se3_sample"])
    pos, att = LAW_NAMES[pos_law], LAW_NAMES[att_law]
    if family == "small-angle":
        return _pipeline(["position_inputs", f"{pos}_position", "small_thrust_attitude", *_rates(True, pos, mode),
                          "small_integrate", "attitude_inputs", f"{att}_attitude", "small_torque"], integrals=True)
    return _pipeline(["position_inputs", f"{pos}_position", "thrust_attitude", *_rates(False, pos, mode),
                      "attitude_inputs", f"{att}_attitude", "torque_ablated" if ablated else "torque"], integrals=True)
