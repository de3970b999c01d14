"""The vector kernel's control sample: one compiled function per flight's family, outer laws,
derivative mode and ablated terms (:func:`control_sample`), called by the kernel through a
function pointer (:class:`BlockStage`), chosen once per flight in Python.

The sample is a pipeline of stages, each a lane function of :mod:`.cascade`, :mod:`.laws` or
:mod:`.se3`, called in order in one loop over a block's lanes (:mod:`.block`) that LLVM
vectorizes; the stages pass their results through the block's fields (``le``, ``lu``, ``je``,
``ju``, ``cas``), which within one loop body are forwarded in registers (one loop per stage
stored and reloaded them: 8 % of fl-pd's sample, 14 % of pid's, measured). The sample's codes
are constants of its function, so numba prunes every other law's and mode's stages before it
inlines anything: a flight compiles only its own, and the kernel (``kernel._run_chunk``) is one
compiled function for every family. The stages are inlined into one function rather than
called one by one through pointers: the calls and the stores between stages then cost about a
fifth of fl-pd's throughput at N = 10 000 (docs/simulator.md). Each stage also has its own
lane loop here (``position_inputs`` ...), which :mod:`.probes` compiles alone to read its
machine code.

    fl:          position_inputs -> values (x y z) -> thrust_attitude
                 -> rates (closed_loop_inputs -> jets -> closed_loop_rates [-> bound_rates]
                    | flat_rates | zero_rates);
                 then the angles (fl_angles, a branch per block); then a second lane loop:
                 [filter_rates ->] attitude_inputs -> values (phi theta psi) -> torque | torque_ablated
    small-angle: position_inputs -> values (x y z) -> small_thrust_attitude -> rates (its own
                 closed-loop and flat, with its clamps' hold) -> small_integrate -> attitude_inputs
                 -> values (phi theta psi) -> small_torque
    se3:         se3_sample (se3.control on every lane, then se3_attitude, a branch per block)
"""

from __future__ import annotations

import functools
from typing import Any

from numba import types

from ..._compile import known
from ..._jit import njit_inline, njit_pointer
from ...control.families import cascade as C
from ...control.laws import LAW_BACKSTEPPING, LAW_PD, LAW_SMC, LAW_SMC_EQ
from . import cascade, laws, se3
from .block import LANES, lanes

L = LANES
# the modes as module globals: constants numba's branch pruning resolves
DERIV_ZERO, DERIV_FLAT, DERIV_CLOSED_LOOP = C.DERIV_ZERO, C.DERIV_FLAT, C.DERIV_CLOSED_LOOP
DERIV_FILTER, DERIV_BOUNDED = C.DERIV_FILTER, C.DERIV_BOUNDED
STAGE_SIGNATURE = types.void(types.float64[::1])
"""numba signature of a control sample: ``void(w)``, w one block's storage (:func:`.block.new_block`)."""
STAGE_TYPE = types.FunctionType(STAGE_SIGNATURE)
class BlockStage:
    """A compiled control sample of a block as numba's first-class function type (the kernel
    takes it as a function pointer, as ``control.step.StepFunction`` a controller's step);
    ``names`` its stages in words, ``integrals`` whether its family keeps the position error's
    integrals and the filter's state in the block (the cascade families: the kernel writes them
    back)."""

    def __init__(self, dispatcher: Any, names: str, integrals: bool, key: tuple) -> None:
        self.dispatcher = dispatcher
        self.names = names
        self.integrals = integrals
        self.key = key  # control_sample's arguments: how a worker process makes it again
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
        return f"BlockStage({self.names})"


# -- the stages ---------------------------------------------------------------------------------
# Lane loops over L vectorize when their body is large; a small body LLVM unrolls eight times
# instead, and the unrolled code stays scalar: such loops run over block.lanes(w), a count LLVM
# cannot know (benchmarks/vector_asm.py shows which is which).


@njit_inline
def position_inputs(w):
    """The position channels' law inputs (errors, reference accelerations) on every lane."""
    for l in range(L):
        cascade.position_inputs(w, l)


@njit_inline
def fl_angles(w, in_range: int) -> None:
    """The fl family's commanded roll and pitch (eq. (10)'s atan2) on every lane, as 2 * LANES
    slots (one loop, one copy of each form's code): atan's first range alone when every slot is
    in it (in_range == 2 * LANES), else the blended form (a branch per block, not per lane)."""
    if in_range == 2 * L:
        for i in range(2 * L):
            cascade.attitude_angles_small(w, i)
    else:
        for i in range(2 * L):
            cascade.attitude_angles(w, i)


@njit_inline
def thrust_attitude(w):
    """The fl family's limits and eq. (10) on every lane."""
    in_range = 0
    for l in range(L):
        in_range += cascade.thrust_attitude(w, l)
    fl_angles(w, in_range)


@njit_inline
def small_thrust_attitude(w):
    """The small-angle family's limits, linearized attitude map and clamp on every lane."""
    for l in range(L):
        cascade.small_thrust_attitude(w, l)


@njit_inline
def small_integrate(w):
    """The small-angle family's integrals' update on every lane."""
    for l in range(L):
        cascade.small_integrate(w, l)


@njit_inline
def closed_loop_inputs(w):
    """The outer law's jet inputs for the closed-loop derivatives on every lane."""
    for l in range(L):
        cascade.closed_loop_inputs(w, l)


@njit_inline
def closed_loop_rates(w):
    """The commanded attitude's closed-loop derivatives from the law's jets on every lane."""
    for l in range(L):
        cascade.closed_loop_rates(w, l)


@njit_inline
def bound_rates(w):
    """The closed-loop derivatives clipped (the bounded mode) on every lane."""
    for l in range(lanes(w)):
        cascade.bound_rates(w, l)


@njit_inline
def small_closed_loop_rates(w):
    """The small-angle family's closed-loop derivatives (its map and clamp) on every lane."""
    for l in range(L):
        cascade.small_closed_loop_rates(w, l)


@njit_inline
def small_flat_rates(w):
    """The small-angle family's flat derivatives (its map and clamp) on every lane."""
    for l in range(L):
        cascade.small_flat_rates(w, l)


@njit_inline
def filter_rates(w):
    """The filter mode's derivatives of the commanded attitude on every lane."""
    for l in range(L):
        cascade.filter_rates(w, l)


@njit_inline
def torque_ablated(w):
    """Eq. (11) with Remark 1's ablated terms removed on every lane."""
    for l in range(L):
        cascade.torque_ablated(w, l)


@njit_inline
def flat_rates(w):
    """The commanded attitude's derivatives from the reference's flat outputs on every lane."""
    for l in range(L):
        cascade.flat_rates(w, l)


@njit_inline
def zero_rates(w):
    """The commanded attitude's derivatives zero on every lane."""
    for l in range(lanes(w)):
        cascade.zero_rates(w, l)


@njit_inline
def attitude_inputs(w):
    """The attitude channels' law inputs on every lane."""
    for l in range(lanes(w)):
        cascade.attitude_inputs(w, l)


@njit_inline
def torque(w):
    """Eq. (11): the torque from the attitude law's values on every lane."""
    for l in range(L):
        cascade.torque(w, l)


@njit_inline
def small_torque(w):
    """tau = J u_eta (the small-angle family) on every lane."""
    for l in range(lanes(w)):
        cascade.small_torque(w, l)


@njit_inline
def se3_attitude(w, in_range: int) -> None:
    """The se3 sample's commanded roll and pitch on every lane: one loop of the first ranges
    when every lane is in them (in_range == LANES), else the blended forms (a branch per block)."""
    if in_range == L:
        for l in range(L):
            se3.attitude_small(w, l)
    else:
        for l in range(L):
            se3.attitude_blended(w, l)


@njit_inline
def se3_sample(w):
    """The se3 family's control sample on every lane."""
    in_range = 0
    for l in range(L):
        in_range += se3.control(w, l)
    se3_attitude(w, in_range)


@njit_inline
def pd_position(w):
    """The PD law's values on x y z of every lane (le -> lu)."""
    for l in range(lanes(w)):
        laws.pd_values(w, l, 0)


@njit_inline
def pd_attitude(w):
    """The PD law's values on phi theta psi of every lane."""
    for l in range(lanes(w)):
        laws.pd_values(w, l, 3)


@njit_inline
def backstepping_position(w):
    """The backstepping law's values on x y z of every lane."""
    for l in range(L):
        laws.backstepping_values(w, l, 0)


@njit_inline
def backstepping_attitude(w):
    """The backstepping law's values on phi theta psi of every lane."""
    for l in range(L):
        laws.backstepping_values(w, l, 3)


@njit_inline
def smc_position(w):
    """The SMC law's values on x y z of every lane."""
    for l in range(L):
        laws.smc_values(w, l, 0)


@njit_inline
def smc_attitude(w):
    """The SMC law's values on phi theta psi of every lane."""
    for l in range(L):
        laws.smc_values(w, l, 3)


@njit_inline
def smc_eq_position(w):
    """The SMC-eq law's values on x y z of every lane."""
    for l in range(L):
        laws.smc_eq_values(w, l, 0)


@njit_inline
def smc_eq_attitude(w):
    """The SMC-eq law's values on phi theta psi of every lane."""
    for l in range(L):
        laws.smc_eq_values(w, l, 3)


@njit_inline
def pd_jets(w):
    """The PD law's jets on x y z of every lane (je -> ju)."""
    for l in range(L):
        laws.pd_jets(w, l)


@njit_inline
def backstepping_jets(w):
    """The backstepping law's jets on x y z of every lane."""
    for l in range(L):
        laws.backstepping_jets(w, l)


@njit_inline
def smc_jets(w):
    """The SMC law's jets on x y z of every lane."""
    for l in range(L):
        laws.smc_jets(w, l)


@njit_inline
def smc_eq_jets(w):
    """The SMC-eq law's jets on x y z of every lane."""
    for l in range(L):
        laws.smc_eq_jets(w, l)


LAW_NAMES = {LAW_PD: "pd", LAW_BACKSTEPPING: "backstepping", LAW_SMC: "smc", LAW_SMC_EQ: "smc_eq"}
"""The outer laws (codes) by the names of their stages."""


def _names(family: str, pos_law: int, att_law: int, mode: int, ablated: bool) -> list[str]:
    """The stages of a control sample, in order."""
    if family == "se3":
        return ["se3_sample"]
    small = family == "small-angle"
    pos, att = LAW_NAMES[pos_law], LAW_NAMES[att_law]
    if mode in (DERIV_CLOSED_LOOP, DERIV_BOUNDED):
        rates = ["closed_loop_inputs", f"{pos}_jets", "small_closed_loop_rates" if small else "closed_loop_rates"]
        rates += ["bound_rates"] if mode == DERIV_BOUNDED else []
    elif mode == DERIV_FLAT:
        rates = ["small_flat_rates" if small else "flat_rates"]
    elif mode == DERIV_FILTER:
        rates = ["filter_rates"]
    else:
        rates = ["zero_rates"]
    if small:
        return ["position_inputs", f"{pos}_position", "small_thrust_attitude", *rates, "small_integrate",
                "attitude_inputs", f"{att}_attitude", "small_torque"]
    return ["position_inputs", f"{pos}_position", "thrust_attitude", *rates, "attitude_inputs", f"{att}_attitude",
            "torque_ablated" if ablated else "torque"]


def _lane_sample_function(is_se3: bool, small: bool, pos: int, att: int, mode: int, ablated: bool) -> Any:
    """The control sample's Python function: one loop over the block's lanes whose body calls
    the stages' lane functions in :func:`_names`' order (the stages' results pass from one to
    the next in registers, not through the block's fields); for fl and se3 the commanded roll
    and pitch after it, by a branch per block (:func:`fl_angles`, :func:`se3_attitude`), and
    fl's attitude stages (and the filter mode's rates, which filter those angles) in a second
    loop; its arguments constants of the
    closure (ints and bools, which the disk cache's key hashes), so numba prunes the branches
    of every other family, law and mode before it inlines the lane functions (module globals,
    not closure cells)."""
    def sample(w):
        in_range = 0  # se3: lanes, fl: slots (two a lane), whose arguments lie in the first ranges
        for l in range(L):
            if is_se3:
                in_range += se3.control(w, l)
                continue
            cascade.position_inputs(w, l)
            if pos == LAW_PD:
                laws.pd_values(w, l, 0)
            elif pos == LAW_BACKSTEPPING:
                laws.backstepping_values(w, l, 0)
            elif pos == LAW_SMC:
                laws.smc_values(w, l, 0)
            else:
                laws.smc_eq_values(w, l, 0)
            if small:
                cascade.small_thrust_attitude(w, l)
            else:
                in_range += cascade.thrust_attitude(w, l)
            if mode == DERIV_CLOSED_LOOP or mode == DERIV_BOUNDED:
                cascade.closed_loop_inputs(w, l)
                if pos == LAW_PD:
                    laws.pd_jets(w, l)
                elif pos == LAW_BACKSTEPPING:
                    laws.backstepping_jets(w, l)
                elif pos == LAW_SMC:
                    laws.smc_jets(w, l)
                else:
                    laws.smc_eq_jets(w, l)
                if small:
                    cascade.small_closed_loop_rates(w, l)
                else:
                    cascade.closed_loop_rates(w, l)
                if mode == DERIV_BOUNDED:
                    cascade.bound_rates(w, l)
            elif mode == DERIV_FLAT:
                if small:
                    cascade.small_flat_rates(w, l)
                else:
                    cascade.flat_rates(w, l)
            elif mode == DERIV_FILTER:
                if small:  # fl: in the second loop, after the angles it filters
                    cascade.filter_rates(w, l)
            else:
                cascade.zero_rates(w, l)
            if small:
                cascade.small_integrate(w, l)
                cascade.attitude_inputs(w, l)
                if att == LAW_PD:
                    laws.pd_values(w, l, 3)
                elif att == LAW_BACKSTEPPING:
                    laws.backstepping_values(w, l, 3)
                elif att == LAW_SMC:
                    laws.smc_values(w, l, 3)
                else:
                    laws.smc_eq_values(w, l, 3)
                cascade.small_torque(w, l)
        if is_se3:
            se3_attitude(w, in_range)
        elif not small:  # fl: the angles, then the attitude stages
            fl_angles(w, in_range)
            for l in range(L):
                if mode == DERIV_FILTER:
                    cascade.filter_rates(w, l)
                cascade.attitude_inputs(w, l)
                if att == LAW_PD:
                    laws.pd_values(w, l, 3)
                elif att == LAW_BACKSTEPPING:
                    laws.backstepping_values(w, l, 3)
                elif att == LAW_SMC:
                    laws.smc_values(w, l, 3)
                else:
                    laws.smc_eq_values(w, l, 3)
                if ablated:
                    cascade.torque_ablated(w, l)
                else:
                    cascade.torque(w, l)

    return sample


@functools.cache
def control_sample(
    family: str, pos_law: int = LAW_PD, att_law: int = LAW_PD, mode: int = DERIV_ZERO, ablated: bool = False,
) -> BlockStage:
    """The compiled control sample of family "se3", or of a cascade family, "fl" or
    "small-angle" (position law, attitude law, derivative mode: codes; ablated: the fl family's
    eq. (11) with Remark 1's terms removed)."""
    if family == "se3":
        pos_law, att_law, mode, ablated = LAW_PD, LAW_PD, DERIV_ZERO, False
    names = _names(family, pos_law, att_law, mode, ablated)
    fn = _lane_sample_function(family == "se3", family == "small-angle", pos_law, att_law, mode, ablated)
    # its own name: one disk-cache index per sample, and its name in compile profiles
    fn.__qualname__ = fn.__name__ = "control_sample__" + "_".join(
        [family.replace("-", "_")] + ([] if family == "se3" else names[1:2] + [names[-2], f"mode{mode}"])
        + (["ablated"] if ablated else []))
    return BlockStage(njit_pointer(fn), " -> ".join(names), family != "se3", (family, pos_law, att_law, mode, ablated))
