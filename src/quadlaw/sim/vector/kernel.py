"""The struct-of-arrays batch kernel: blocks of LANES vehicles flown side by side, the lane
loop innermost, every stage vectorized by LLVM (``benchmarks/vector_asm.py`` shows the
instructions; ``tests/test_vector_kernel.py`` fails when the RK4 stage's width drops).

It covers the plain flight of a built-in family it implements (:data:`FAMILY_STAGES`: se3, and
the fl family's whole law with the derivative modes zero, flat, closed-loop and bounded, every
vehicle with the same outer laws and mode): the Euler plant or the SO(3) plant
(:mod:`.so3_plant`), ideal actuators, no disturbance
but the paper's (:data:`VECTOR_KINDS`), no floor, exact state measurement, the controller's
compiled step as the only source, every vehicle on the same clock, and at least
:data:`.routing.MIN_VEHICLES` vehicles (a few vehicles are faster on the scalar kernel: a
block computes its LANES lanes whether they fly or not; how few depends on the CPU's vector
width). Every other
flight goes to the scalar kernel (``sim/_kernel.py``), which stays the reference: the two
agree to 1e-9 m (the tests), and the vector kernel reads and writes the same arrays, so the
result object is the same. A vehicle's trajectory does not depend on its block, its lane, the
chunking or the thread count: lanes never mix (no reduction across lanes), a padding lane
copies a real vehicle's rows and is never written back.
"""

from __future__ import annotations

import sys
import threading
import time
from typing import Any, NamedTuple

import numba
import numpy as np

from ... import _compile, _jit
from ..._jit import decorator, njit_borrow, njit_inline
from ...control.families import cascade as C
from ...control.families.fl import CODE as FL_CODE
from ...control.families.se3 import CODE as SE3_CODE
from ...control.families.small_angle import CODE as SMALL_CODE
from ...control.layout import AUX_SIZE
from ...disturbances.base import DisturbanceTerms
from ...disturbances.kinds import sinusoid, state_sine
from ...plant.params import PACKED_SIZE
from .. import _kernel as K
from ..groups import KernelArgs, Logs, ModelRows, Outcome, RunArrays
from . import pipeline, routing, schedule, so3_plant, stages
from .block import (
    F_ALIVE,
    F_AUX,
    F_CI,
    F_D,
    F_DP,
    F_FILT,
    F_FLOWN,
    F_FREADY,
    F_GAINS,
    F_MT,
    F_OM,
    F_P,
    F_PN,
    F_REF,
    F_SAT,
    F_TM,
    F_TRIG,
    F_TRIG_T,
    F_U,
    F_WHY,
    F_Y,
    F_YA,
    F_YT,
    LANES,
    MAX_TERMS,
    TERM_SIZE,
    lanes,
    new_block,
)

L = LANES
SLICE_FEW_BLOCKS = True
"""Whether a call with fewer blocks than ``CHUNKS_PER_THREAD`` a thread, in a count the threads
do not divide, cuts its blocks into slices in time (:func:`_run_sliced`; False: one chunk a
block). Not a choice of the paper: on two free cores it shares 13 blocks (N = 100) as 6.5 and
6.5 instead of 7 and 6; on the loaded machine where it was written the gain did not show
(docs/simulator.md)."""
FAMILY_STAGES = {SE3_CODE: "se3", FL_CODE: "fl", SMALL_CODE: "small-angle"}
"""Built-in families (code: name) whose control sample the vector kernel has as a stage."""
VECTOR_KINDS = (sinusoid.CODE, state_sine.CODE)
"""Disturbance kinds the vector kernel evaluates (the paper's: sin t, sin x on a channel)."""
CASCADE_MODES = {code: (C.DERIV_ZERO, C.DERIV_FLAT, C.DERIV_CLOSED_LOOP, C.DERIV_FILTER, C.DERIV_BOUNDED)
                 for code in (FL_CODE, SMALL_CODE)}
"""Attitude-derivative modes of the cascade families the vector kernel has: all of them."""
_STRUCTURE = (C.G_FAMILY, C.G_POS_LAW, C.G_ATT_LAW, C.G_DERIV, C.G_ABLATE)
"""Gains fields every vehicle of a vector cascade flight shares (the kernel chooses laws and
mode once per call)."""

njit_vector = decorator(_nrt=False, no_cfunc_wrapper=True)


@njit_borrow
def _load_block(w, i0: int, n: int, run: tuple, outcome: tuple, model: tuple, dist) -> None:
    """Lanes 0 .. LANES - 1 of w from vehicles i0 .. i0 + LANES - 1; a lane past n (padding)
    or a vehicle not flying copies a flying one's rows (or vehicle i0's) and has alive = 0."""
    x, rotor_speed, ucmd, cstate, aux, sat_flags, metrics = run[0], run[1], run[3], run[4], run[5], run[6], run[7]
    status = outcome[0]
    plant_p, ctrl_p, gains = model[0], model[1], model[2]
    for l in range(L):
        i = i0 + l if i0 + l < n else i0
        flying = i0 + l < n and status[i] == K.STATUS_OK
        for c in range(12):
            w[(F_Y + c) * L + l] = x[i, c]
        for c in range(4):
            w[(F_U + c) * L + l] = ucmd[i, c]
            w[(F_OM + c) * L + l] = rotor_speed[i, c]
        for c in range(AUX_SIZE):
            w[(F_AUX + c) * L + l] = aux[i, c]
        for c in range(K.M_SIZE):
            w[(F_MT + c) * L + l] = metrics[i, c]
        q = i if plant_p.shape[0] > 1 else 0
        for c in range(PACKED_SIZE):
            w[(F_P + c) * L + l] = plant_p[q, c]
        q = i if ctrl_p.shape[0] > 1 else 0
        for c in range(PACKED_SIZE):
            w[(F_PN + c) * L + l] = ctrl_p[q, c]
        q = i if gains.shape[0] > 1 else 0
        for c in range(gains.shape[1]):
            w[(F_GAINS + c) * L + l] = gains[q, c]
        if dist is not None:
            dofs, dprm = dist[1], dist[2]
            q = i if dprm.shape[0] > 1 else 0
            for j in range(dofs.shape[0]):
                for c in range(TERM_SIZE):
                    w[(F_DP + j * TERM_SIZE + c) * L + l] = dprm[q, dofs[j] + c]
        for c in range(6):
            w[(F_D + c) * L + l] = 0.0
        if cstate.shape[1] > C.C_INIT:  # a cascade's integrals and filter (se3's row is scratch: unread)
            for c in range(3):
                w[(F_CI + c) * L + l] = cstate[i, C.C_INT + c]
            for c in range(4):
                w[(F_FILT + c) * L + l] = cstate[i, C.C_FILT + c]
            w[F_FREADY * L + l] = cstate[i, C.C_INIT]
        w[F_ALIVE * L + l] = 1.0 if flying else 0.0
        w[F_WHY * L + l] = 0.0
        w[F_SAT * L + l] = float(sat_flags[i])
        w[F_FLOWN * L + l] = w[F_ALIVE * L + l]


@njit_borrow
def _store_block(w, i0: int, n: int, run: tuple, outcome: tuple, integrals: bool) -> None:
    """Write the flying vehicles' lanes back (state, wrench, aux, metrics; integrals: a
    cascade's integrals and filter state too); padding lanes and vehicles that were not flying
    at the call's start are left alone."""
    x, ucmd, cstate, aux, metrics = run[0], run[3], run[4], run[5], run[7]
    for l in range(L):
        i = i0 + l
        if i >= n:
            break
        if w[F_FLOWN * L + l] == 0.0:
            continue
        for c in range(12):
            x[i, c] = w[(F_Y + c) * L + l]
        for c in range(4):
            ucmd[i, c] = w[(F_U + c) * L + l]
        for c in range(AUX_SIZE):
            aux[i, c] = w[(F_AUX + c) * L + l]
        for c in range(K.M_SIZE):
            metrics[i, c] = w[(F_MT + c) * L + l]
        if integrals:
            for c in range(3):
                cstate[i, C.C_INT + c] = w[(F_CI + c) * L + l]
            for c in range(4):
                cstate[i, C.C_FILT + c] = w[(F_FILT + c) * L + l]
            cstate[i, C.C_INIT] = w[F_FREADY * L + l]


@njit_borrow
def _load_reference(w, i0: int, n: int, ref: np.ndarray, j: int) -> None:
    """The ref field of every lane: its vehicle's reference sample j (4, 5)."""
    if ref.shape[0] == 1:  # one reference for the batch: each entry broadcast to the lanes
        rr = ref[0, j]
        # one lane loop of lanes(w), not L, iterations (eight stores of a known count stay
        # scalar), the 20 entries inside it: one vector loop, not 20
        for l in range(lanes(w)):
            for a in range(4):
                for b in range(5):
                    w[(F_REF + 5 * a + b) * L + l] = rr[a, b]
        return
    for l in range(L):
        i = i0 + l if i0 + l < n else i0
        rr = ref[i if ref.shape[0] > 1 else 0]
        for a in range(4):
            for b in range(5):
                w[(F_REF + 5 * a + b) * L + l] = rr[j, a, b]


@njit_borrow
def _log_block(w, i0: int, n: int, j: int, logs: tuple) -> None:
    """Log row j of every flying lane (sim/_kernel.py ``_log`` under ideal actuators: the applied
    wrench is the commanded one)."""
    log_x, log_ucmd, log_uapp, log_w, log_aux = logs
    for l in range(L):
        if w[F_ALIVE * L + l] == 0.0:
            continue
        i = i0 + l
        for c in range(12):
            log_x[i, j, c] = w[(F_Y + c) * L + l]
        for c in range(4):
            log_ucmd[i, j, c] = w[(F_U + c) * L + l]
            log_uapp[i, j, c] = w[(F_U + c) * L + l]
            log_w[i, j, c] = w[(F_OM + c) * L + l]
        for c in range(AUX_SIZE):
            log_aux[i, j, c] = w[(F_AUX + c) * L + l]


@njit_vector
def _run_chunk(
    i0: int, i1: int, k0: int, k1: int, n_total: int, dt: float, ctrl_every: int, save_every: int,
    run: tuple, outcome: tuple, model: tuple, logs: tuple, control, integrals: bool, dist, plant, euler,
    w: np.ndarray,
) -> None:
    """Advance vehicles i0 .. i1 - 1 (i0 a multiple of LANES) from step k0 to k1, block by block
    in the block storage w (:func:`.block.new_block`).
    Arguments as ``sim/_kernel.py``'s ``run_batch`` (the plain groups only); control: the compiled
    control sample (:func:`.pipeline.control_sample`), integrals: whether the family
    keeps integrals in the block (written back); dist: its disturbance group with at least one
    term, or None; plant: the SO(3) plant's group (``run_batch``'s), or None; euler: True on the
    Euler plant, None on SO(3) (numba prunes a branch before typing only on an argument that is
    None, so the SO(3) kernel compiles no Euler RK4)."""
    n = run[0].shape[0]
    status, reason, t_div, cancel = outcome
    bounds = model[4]
    ref = model[3]
    tilt, cos_phi, speed, distance = bounds[K.B_TILT], bounds[K.B_COS_PHI], bounds[K.B_SPEED], bounds[K.B_DISTANCE]
    speed2 = speed ** 2  # as _divergence_reason squares them
    distance2 = distance ** 2
    dtc = dt * ctrl_every
    h2, h6 = 0.5 * dt, dt / 6.0
    for b0 in range(i0, i1, L):
        if cancel[0] != 0:
            return
        _load_block(w, b0, min(i1, n), run, outcome, model, dist)
        if plant is not None:
            so3_plant.load_block(w, b0, min(i1, n), plant[0])
        n_alive = 0
        for l in range(L):
            n_alive += 1 if w[F_ALIVE * L + l] != 0.0 else 0
        if n_alive == 0:
            continue
        _trig_block(w)
        phase, j = k0 % ctrl_every, k0 // ctrl_every
        k_end = k1
        for k in range(k0, k1):
            if (k & K.CANCEL_EVERY) == 0 and cancel[0] != 0:
                k_end = k
                break
            if phase == 0:
                _load_reference(w, b0, min(i1, n), ref, j)
                if _control_block(w, control, k == 0, dtc, n_alive < L) > 0:
                    # a non-finite wrench: the controller's fault (sim/_kernel.py's Reason.CONTROL),
                    # the lane stops before this step's metrics, log and integration
                    for l in range(L):
                        if w[F_WHY * L + l] != 0.0:
                            i = b0 + l
                            status[i] = K.STATUS_DIVERGED
                            reason[i] = int(w[F_WHY * L + l])
                            t_div[i] = k * dt
                            w[F_WHY * L + l] = 0.0
                            n_alive -= 1
                    if n_alive == 0:
                        k_end = k
                        break
            if save_every > 0 and k % save_every == 0:
                _log_block(w, b0, n, k // save_every, logs)
                if plant is not None:
                    so3_plant.log_block(w, b0, k // save_every, plant)
            stopped = 0
            if plant is not None:  # its step ends with y, the Euler view, its trig and the monitor
                stopped = so3_plant.step_block(w, k * dt, h2, h6, dt, dist, tilt, cos_phi, speed2, distance2)
            if euler is not None:  # None on SO(3): numba prunes the Euler plant's code
                stopped = _step_block(w, k * dt, h2, h6, dt, dist, tilt, cos_phi, speed2, distance2)
            phase += 1
            if phase == ctrl_every:
                phase, j = 0, j + 1
            if stopped > 0:  # rare: record the stopped lanes, which fly no further
                for l in range(L):
                    if w[F_WHY * L + l] != 0.0:
                        i = b0 + l
                        status[i] = K.STATUS_DIVERGED
                        reason[i] = int(w[F_WHY * L + l])
                        t_div[i] = (k + 1) * dt
                        w[F_ALIVE * L + l] = 0.0
                        w[F_WHY * L + l] = 0.0
                        n_alive -= 1
                if n_alive == 0:
                    k_end = k + 1
                    break
        if k0 < k1 and k_end == n_total:
            last = (n_total - 1) // ctrl_every
            span = (n_total - last * ctrl_every) * dt
            _load_reference(w, b0, min(i1, n), ref, ref.shape[1] - 1)
            _final_block(w, span)
            if save_every > 0 and n_total % save_every == 0:
                _log_block(w, b0, n, n_total // save_every, logs)
                if plant is not None:
                    so3_plant.log_block(w, b0, n_total // save_every, plant)
        _store_block(w, b0, min(i1, n), run, outcome, integrals)
        if plant is not None:
            so3_plant.store_block(w, b0, min(i1, n), plant[0])


@njit_borrow
def _control_block(w, control, first: bool, dtc: float, keep: bool) -> int:
    """The control sample on every lane (:func:`.stages.control_prepare`, the family's sample,
    :func:`.stages.control_finish` as two lane loops): a stopped lane keeps its last wrench and
    diagnostics (``keep``: the block has a lane not flying; without, the lane loops skip the
    keeping, which would change nothing), a flying lane whose wrench is not finite stops (why =
    REASON_CONTROL, alive = 0), then the running metrics of the lanes still flying. Returns
    the number of lanes stopped."""
    if keep:
        for l in range(L):
            stages.control_prepare(w, l, True)
        control(w)
        for l in range(lanes(w)):  # a count LLVM cannot know: this small body vectorizes
            stages.keep_stopped(w, l)
    else:
        for l in range(L):
            stages.control_prepare(w, l, False)
        control(w)
    stopped = 0
    for l in range(L):  # one copy of the check and the metrics for both branches
        stopped += stages.finish_flying(w, l, first, dtc)
    return stopped


def covers(
    step_fn: object | None, sensing: tuple | None, dist: tuple | None, rotors: tuple | None, floor: object | None,
    plant: tuple | None, measurement: tuple | None, k_start: np.ndarray, gains: np.ndarray,
) -> bool:
    """Whether a ``run_batch`` call is a plain flight of a family this kernel implements (the
    module docstring), every vehicle on the same clock."""
    if not routing.may_fly(k_start.shape[0]):
        return False  # QUADLAW_VECTOR=0, or too few vehicles (routing.MIN_VEHICLES)
    if numba.config.DISABLE_JIT or step_fn is None or sensing is not None:
        return False
    if floor is not None or measurement is not None:
        return False
    if rotors is not None and rotors[0] != K.MODE_IDEAL:
        return False
    if dist is not None:
        kinds = dist[0]
        if kinds.shape[0] > MAX_TERMS or any(int(c) not in VECTOR_KINDS for c in kinds):
            return False
    if getattr(step_fn, "family", None) not in FAMILY_STAGES or getattr(step_fn, "variant", "") not in ("", "ablated"):
        return False
    if step_fn.family != SE3_CODE and cascade_codes(gains) is None:
        return False
    return k_start.shape[0] > 0 and bool(np.all(k_start == k_start[0]))


def cascade_codes(gains: np.ndarray) -> tuple[int, int, int, bool] | None:
    """(position law, attitude law, derivative mode, ablated) of a cascade flight's gains rows
    (N or 1, G), if every row has the same ones (and the same ablated terms) and a mode of
    :data:`CASCADE_MODES`; else None."""
    g = np.asarray(gains)
    if g.ndim != 2 or g.shape[1] < C.GAINS.size:
        return None
    first = g[0, list(_STRUCTURE)]
    if g.shape[0] > 1 and not np.array_equal(g[:, list(_STRUCTURE)], np.broadcast_to(first, (g.shape[0], len(first)))):
        return None
    family = int(first[0])
    if family not in CASCADE_MODES or int(first[3]) not in CASCADE_MODES[family]:
        return None
    if first[4] != 0.0 and family != FL_CODE:
        return None
    return int(first[1]), int(first[2]), int(first[3]), bool(first[4] != 0.0)


def run_batch_if_covered(args: KernelArgs, work: int | None = None) -> bool:
    """Fly a call of ``sim/_kernel.py``'s ``run_batch`` (its arguments, :class:`KernelArgs`)
    here if :func:`covers` accepts it; False (nothing done) if not. A group added to
    ``run_batch`` that this kernel does not implement must make :func:`accepts` refuse."""
    if not accepts(args):
        return False
    run(args.k0, args.k1, args.n_total, args.dt, args.ctrl_every, args.save_every, args.run, args.outcome,
        args.model, args.logs, args.step_fn.family, args.dist, work, args.plant)
    return True


def accepts(args: KernelArgs) -> bool:
    """Whether this kernel flies a call of ``run_batch`` (its arguments)."""
    if args.dist_fn is not None or args.udist is not None or args.events is not None:
        return False  # a user disturbance or events: the scalar kernel's
    return covers(args.step_fn, args.sensing, args.dist, args.rotors, args.floor, args.plant, args.measurement,
                  args.run.k_start, args.model.gains)


def chunk_call(args: KernelArgs) -> tuple[tuple, str] | None:
    """(arguments of :func:`_run_chunk` for all vehicles, what that specialization is) for a
    call of ``run_batch`` this kernel flies (its arguments), None for another: what
    the compile planner (``sim/precompile.py``) compiles, nothing flown."""
    if not accepts(args):
        return None
    call, what = _chunk_args(args.k0, args.k1, args.n_total, args.dt, args.ctrl_every, args.save_every, args.run,
                             args.outcome, args.model, args.logs, args.step_fn.family, args.dist, args.plant)
    return (0, args.run.x.shape[0], *call, *new_store()), what


def _chunk_args(
    a: int, b: int, n_total: int, dt: float, ctrl_every: int, save_every: int,
    run_group: tuple, outcome: tuple, model: tuple, logs: tuple, family: int, dist: tuple | None,
    plant: tuple | None = None,
) -> tuple[tuple, str]:
    """:func:`_run_chunk`'s arguments after the vehicle range and before the block storage, and
    the specialization in words (the compile notice)."""
    if dist is not None and dist[0].shape[0] == 0:
        dist = None  # no terms (a group passed for the rotor plant's kernel)
    control = pipeline.control_sample(FAMILY_STAGES[family], *(() if family == SE3_CODE else cascade_codes(model[2])))
    what = f"the vector simulation kernel ({FAMILY_STAGES[family]}: {control.names})" + (
        " with disturbances" if dist is not None else "") + (" on SO(3)" if plant is not None else "")
    return (a, b, n_total, dt, ctrl_every, save_every, run_group, outcome, model, logs, control, control.integrals,
            dist, plant, True if plant is None else None), what


def missing(call: tuple) -> bool:
    """Whether a call of :func:`_run_chunk` (its arguments: :func:`chunk_call`) would compile
    the kernel or a stage."""
    control = next(a for a in call if isinstance(a, pipeline.BlockStage))
    return control.missing() or _compile.will_compile(_run_chunk, call) is not None


class BlockCall(NamedTuple):
    """A compiled function of the kernel that :func:`_run_chunk` calls, or that one of those
    calls (its module and name), the argument types it is called with, and the blocks of the
    list it calls itself (``needs``: numba compiles, or loads from the disk cache, a callee
    when it types the call)."""

    module: str
    name: str
    signature: tuple
    needs: tuple[str, ...] = ()

    @property
    def dispatcher(self) -> Any:
        return getattr(sys.modules[self.module], self.name)


def block_calls(call: tuple) -> list[BlockCall]:
    """The block functions a call of :func:`_run_chunk` (its arguments) compiles, each with the
    argument types its caller's code passes it (the types of its own arguments, the
    integers of its loops, the floats of its clock): what a worker process compiles into the
    disk cache beside this one (:func:`ensure_kernel`). The SO(3) plant's blocks on SO(3), the
    Euler plant's step and its stage trig on the Euler plant (``euler``). A block is listed
    after the blocks it needs. ``tests/test_vector_compile_split.py`` checks these against the
    signatures numba compiles."""
    from numba.core import types as nbt

    sig = _compile._signature(_run_chunk, call)
    i, f, b = nbt.int64, nbt.float64, nbt.boolean
    w, run_t, outcome_t, model_t, logs_t, control_t, integrals_t, dist_t, plant_t, euler_t = (
        sig[-1], *sig[8:17])
    here, so3 = __name__, so3_plant.__name__
    out = [
        BlockCall(here, "_load_block", (w, i, i, run_t, outcome_t, model_t, dist_t)),
        BlockCall(here, "_trig_block", (w,)),
        BlockCall(here, "_load_reference", (w, i, i, model_t.types[3], i)),
        BlockCall(here, "_control_block", (w, control_t, b, f, b)),
        BlockCall(here, "_log_block", (w, i, i, i, logs_t)),
        BlockCall(here, "_final_block", (w, f)),
        BlockCall(here, "_store_block", (w, i, i, run_t, outcome_t, integrals_t)),
    ]
    stepped = (w, f, f, f, f, dist_t, f, f, f, f)
    if not isinstance(euler_t, nbt.NoneType):
        out += [BlockCall(here, "_stage_trig_block", (w,)),
                BlockCall(here, "_step_block", stepped, ("_trig_block", "_stage_trig_block"))]
    if not isinstance(plant_t, nbt.NoneType):
        zs = plant_t.types[0]
        out += [BlockCall(so3, "load_block", (w, i, i, zs)), BlockCall(so3, "log_block", (w, i, i, plant_t)),
                BlockCall(so3, "step_block", stepped), BlockCall(so3, "store_block", (w, i, i, zs))]
    return out


# Rough compile CPU seconds of the kernel's parts (the "own" column of ``python
# benchmarks/compile_phases.py fl-pd``: a first batch, every compile in one process; SO(3)'s
# blocks, which are so3_plant's, from ``compile_phases.py so3`` scaled to the fl-pd run by
# _load_block, the same function in both; docs/simulator.md, "The split re-measured"). Not the
# paper's: only their ratios decide the split of ensure_kernel, and a wrong guess costs time,
# never a result.
BLOCK_S = {"_step_block": 1.58, "_control_block": 0.86, "_trig_block": 0.94, "_stage_trig_block": 0.75,
           "_load_block": 0.48, "_load_reference": 0.21, "_store_block": 0.20, "_final_block": 0.19,
           "_log_block": 0.17,
           "step_block": 2.30, "load_block": 0.10, "store_block": 0.13, "log_block": 0.12}
CHUNK_S = 1.44
"""_run_chunk's own compile: its LLVM passes over every block linked into it, after the blocks
(1.33 on SO(3))."""
SAMPLE_S = {"fl": 2.6, "small-angle": 1.0, "se3": 1.2}
"""A family's control sample (fl: fl-pd's with its jets, the heaviest law; se3: from
``compile_phases.py se3`` scaled by _load_block; small-angle: pid's, scaled from fl's by their
ratio in precompile's older VECTOR_S, not measured again)."""
WORKER_START_S = 1.7
"""A compile worker's start (an interpreter, numba, quadlaw, numba's registries: its CPU
seconds before its first compile), in the units of BLOCK_S: fitted to a first fl-pd batch's
processes (``benchmarks/first_compile_ab.py``: the worker's CPU seconds against the costs of
its jobs, scaled by the flight's process's CPU seconds against the costs of its own; the
machine loaded, docs/simulator.md, "Compile")."""


class Split(NamedTuple):
    """Who compiles which blocks (:func:`split_blocks`): this process's in the order it compiles
    them, the worker's in the order it compiles them (each one a job it reports), and the
    critical path the costs predict (s)."""

    mine: list[BlockCall]
    theirs: list[BlockCall]
    end: float


def calls_of(blocks: list[BlockCall]) -> dict[str, set[str]]:
    """Each block's name: the blocks of the list it calls, directly or through another."""
    direct = {bc.name: set(bc.needs) for bc in blocks}
    out: dict[str, set[str]] = {}

    def walk(name: str) -> set[str]:
        if name not in out:
            out[name] = set()
            for n in direct.get(name, ()):
                out[name] |= {n} | walk(n)
        return out[name]

    for bc in blocks:
        walk(bc.name)
    return out


def plan_split(blocks: list[BlockCall], theirs_mask: int, sample_s: float) -> Split:
    """The timeline of one split (``theirs_mask``: bit k gives the worker blocks[k]) by the
    costs above: the worker starts WORKER_START_S late, compiles its blocks (those this
    process's blocks call first; a block of this process's that one of them calls, it compiles
    too, as numba does when it types the call) and then the sample; this process compiles its
    blocks (a block that calls a worker's block, directly or through another, after the
    worker has reported it: those last), waits for the worker's blocks, then compiles
    _run_chunk."""
    calls = calls_of(blocks)
    theirs = [bc for k, bc in enumerate(blocks) if theirs_mask >> k & 1]
    mine = [bc for k, bc in enumerate(blocks) if not theirs_mask >> k & 1]
    theirs_names = {bc.name for bc in theirs}
    needed = {n for bc in mine for n in calls[bc.name]} & theirs_names
    theirs.sort(key=lambda bc: bc.name not in needed)  # stable: the list's order otherwise
    mine.sort(key=lambda bc: bool(calls[bc.name] & theirs_names))
    ready: dict[str, float] = {}
    t, done = WORKER_START_S, set()
    for bc in theirs:
        for n in sorted(calls[bc.name] - done - theirs_names):  # this process's, compiled there too
            t += BLOCK_S.get(n, 0.5)
            done.add(n)
        t += BLOCK_S.get(bc.name, 0.5)
        done.add(bc.name)
        ready[bc.name] = t
    worker_blocks = t
    t = 0.0
    for bc in mine:
        t = max([t] + [ready[n] for n in calls[bc.name] if n in ready]) + BLOCK_S.get(bc.name, 0.5)
    end = max(max(t, worker_blocks if theirs else 0.0) + CHUNK_S, worker_blocks + sample_s)
    return Split(mine, theirs, end)


def split_blocks(blocks: list[BlockCall], sample_s: float) -> Split:
    """The split of the blocks between this process and a worker that ends soonest by the
    costs above (:func:`plan_split`). Every subset is tried (a dozen blocks at most)."""
    best = plan_split(blocks, 0, sample_s)
    for mask in range(1, 1 << len(blocks)):
        split = plan_split(blocks, mask, sample_s)
        if split.end < best.end - 1e-9:
            best = split
    return best


def ensure_kernel(call: tuple, what: str, parallel: bool = True) -> None:
    """Compile (or load) :func:`_run_chunk` for a call (its arguments) and its control sample
    now, announced in one line if either compiles. ``parallel``: when both are missing and a
    core is idle (``_compile.compile_workers``), a worker process compiles some of the
    kernel's blocks (:func:`split_blocks`), one job each, and then the sample into the disk
    cache while this process compiles the other blocks (one that calls a worker's block once
    the worker has reported it: numba then loads it from the disk cache instead of compiling
    it again); once the worker's blocks are there, this process compiles :func:`_run_chunk`,
    which loads them (numba links a cached function's code into its callers as it links one
    compiled in the process: the same machine code, ``benchmarks/compiled_diff.py``)."""
    control = next(a for a in call if isinstance(a, pipeline.BlockStage))
    if not control.missing():
        _compile.ensure_compiled(_run_chunk, call, what)
        return
    _compile.say(f"compiling {what} (once per machine; cached in {_compile._home(_jit.CACHE_DIR)})")
    t0 = time.perf_counter()
    _compile._HUSH.append(True)
    try:
        worker, split = None, Split([], [], 0.0)
        if (parallel and _jit.CACHE and _compile.will_compile(_run_chunk, call) is not None
                and _compile.compile_workers() >= 2):
            try:
                split = split_blocks(block_calls(call), SAMPLE_S.get(control.key[0], max(SAMPLE_S.values())))
                jobs = [("signatures", (bc[:3],), what) for bc in split.theirs]
                worker = _compile.Worker(jobs + [("sample", control.key, what)], report=True)
            except Exception:  # noqa: BLE001 - no processes here: everything compiles here
                worker, split = None, Split([], [], 0.0)
        interrupted = True
        try:
            if split.theirs:
                _jit.load_registries()
                index = {bc.name: k + 1 for k, bc in enumerate(split.theirs)}
                calls = calls_of(split.mine + split.theirs)
                for bc in split.mine:  # then the worker's, from the disk cache (or compiled here if it failed)
                    worker.wait_for(max([0] + [index[n] for n in calls[bc.name] if n in index]))
                    bc.dispatcher.compile(bc.signature)
                worker.wait_for(len(split.theirs))
            _compile.ensure_compiled(_run_chunk, call, what)
            interrupted = False
        finally:
            if worker is not None:
                worker.stop() if interrupted else worker.wait()  # Ctrl-C stops the worker too
        control.prepare()  # loads what the worker cached (compiles it, if the worker failed)
    finally:
        _compile._HUSH.pop()
    _compile.say(f"compiled in {time.perf_counter() - t0:.1f} s")


_LOCAL = threading.local()


def new_store() -> tuple[np.ndarray]:
    """One chunk's block storage (the arguments of :func:`_run_chunk` after its disturbance)."""
    return (new_block(),)


def _blocks(count: int) -> list[tuple[np.ndarray]]:
    """Block storage for count concurrent chunks (the calling thread's first
    one kept between calls)."""
    keep = getattr(_LOCAL, "blocks", None)
    if keep is None:
        keep = _LOCAL.blocks = new_store()
    return [keep] + [new_store() for _ in range(count - 1)]


def run(
    k0: int, k1: int, n_total: int, dt: float, ctrl_every: int, save_every: int,
    run_group: RunArrays, outcome: Outcome, model: ModelRows, logs: Logs, family: int,
    dist: DisturbanceTerms | None = None, work: int | None = None, plant: tuple | None = None,
) -> None:
    """``sim/_kernel.py``'s ``run_batch`` for a flight :func:`covers` accepts (same arguments
    and effects): the blocks split into contiguous chunks over the worker threads as the scalar
    kernel splits vehicles (``CHUNKS_PER_THREAD`` per thread, taken in turn), serial below its
    thresholds; fewer blocks than that, and not a multiple of the threads: every block cut
    into slices in time, which the threads take in turn (:func:`_run_sliced`)."""
    n = run_group.x.shape[0]
    ks = int(run_group.k_start[0])
    a, b = k0 - ks, min(k1 - ks, n_total)  # the vehicles' own clock
    if a >= b:  # nothing to fly (as the scalar kernel's empty loop)
        return
    workers = min(K._threads(), n)
    if work is None:
        work = n * max(b - a, 0)
    serial = K.runs_in_caller(work, n)
    n_blocks = (n + L - 1) // L
    chunks = 1 if serial else min(n_blocks, workers * K.CHUNKS_PER_THREAD)
    edges = [min(n, L * (n_blocks * c // chunks)) for c in range(chunks + 1)]
    store = _blocks(chunks)
    args, what = _chunk_args(a, b, n_total, dt, ctrl_every, save_every, run_group, outcome, model, logs, family, dist,
                             plant)
    # compiled (or loaded) here, announced, not by the first worker thread that calls it
    ensure_kernel((0, n, *args, *store[0]), what)
    if serial:
        _run_chunk(0, n, *args, *store[0])
        return
    if SLICE_FEW_BLOCKS and workers <= n_blocks < workers * K.CHUNKS_PER_THREAD and n_blocks % workers:
        _run_sliced(n, n_blocks, workers, args, store, outcome.cancel)
        return
    # the scalar kernel's pool (one set of worker threads) and its cancellation
    K.run_in_pool([(_run_chunk, edges[c], edges[c + 1], *args, *store[c]) for c in range(chunks)], workers, outcome.cancel)


def _run_sliced(n: int, n_blocks: int, workers: int, args: tuple, store: list, cancel: np.ndarray) -> None:
    """Fly the call's blocks on ``workers`` threads as slices in time
    (:func:`.schedule.time_slices`), taken by the pool's threads in turn; store: the calling
    thread's block storage (the first), the others made for each pool thread that flies."""
    k0, k1, ctrl_every = args[0], args[1], args[4]
    pieces = schedule.time_slices(n_blocks, k0, k1, schedule.slice_count(n_blocks, workers), ctrl_every)
    spare = list(store)
    mine: dict[int, np.ndarray] = {}

    def fly(p: schedule.Piece, w: np.ndarray) -> None:
        _run_chunk(L * p.b0, min(n, L * p.b1), p.a, p.b, *args[2:], w)

    handoff = schedule.Handoff(pieces, fly)

    def task(i: int) -> None:
        w = mine.get(threading.get_ident())
        if w is None:  # this thread's block storage for the call
            w = mine[threading.get_ident()] = spare.pop()[0] if spare else new_block()
        handoff.fly(i, w)

    K.run_in_pool([(task, i) for i in range(len(pieces))], workers, cancel)


@njit_inline
def _trig_field(w: np.ndarray, f: int, out: int) -> None:
    """Field ``out`` = the trig of the state at field ``f`` (:func:`.stages.store_trig`) on every
    lane: one test of the whole block, then one lane loop, reduction-free when every angle of
    the block allows it (:func:`.stages.small_angles`; the same bits), the full sincos else. A
    branch on the block, not on a lane: the lanes stay in step."""
    small = 0
    for l in range(lanes(w)):  # a count LLVM cannot know: this small body vectorizes
        small += stages.small_angles(w, l, f)
    if small == L:
        for l in range(L):
            stages.store_trig_small(w, l, f, out)
    else:
        for l in range(L):
            stages.store_trig(w, l, f, out)


@njit_borrow
def _trig_block(w: np.ndarray) -> None:
    """The trig field of every lane from its state y."""
    _trig_field(w, F_Y, F_TRIG)


@njit_borrow
def _stage_trig_block(w: np.ndarray) -> None:
    """The trig_t field of every lane from its RK4 stage state yt."""
    _trig_field(w, F_YT, F_TRIG_T)


@njit_borrow
def _step_block(w: np.ndarray, t: float, h2: float, h6: float, dt: float, dist, tilt: float, cos_phi: float,
                speed2: float, distance2: float) -> int:
    """One classical RK4 step from t to t + dt (s) on every lane, the trig of the new state and
    its divergence reason (bounds as sim/_kernel.py B_*, speed and distance squared), the wrench
    held (h2 = dt / 2, h6 = dt / 6), the disturbance group's terms (their parameters in the dp
    field) evaluated at each stage (dist None: no disturbance, compiled out); a stopped lane
    keeps its state. Returns the number of lanes that stop. A lane loop for each stage, each
    later stage's trig a compiled function of its own before it (:func:`_stage_trig_block`:
    the whole block reduction-free when its angles allow; numba copies each inlined stage's
    IR, so the trig is compiled once, not once a call site; docs/simulator.md).
    T / m is divided once a step (the tm field), not at each stage: the same quotient, three
    divisions fewer."""
    kind0, kind1 = -1, -1
    if dist is not None:
        kinds = dist[0]
        kind0, kind1 = kinds[0], kinds[1] if kinds.shape[0] > 1 else -1
    for l in range(L):  # the first stage at y, its trig the trig field's
        if dist is not None:
            stages.stage_at_y(w, l)
            stages.disturbance(w, l, t, kind0, kind1)
        t_over_m = stages.thrust_accel(w, l)
        w[F_TM * L + l] = t_over_m
        stages.rk4_stage(w, l, h6, h2, t_over_m, F_Y, F_TRIG, F_Y)
    for st in range(1, 4):
        ts = t + h2 if st < 3 else t + dt
        wgt = 2.0 * h6 if st < 3 else h6
        nxt = h2 if st == 1 else dt
        _stage_trig_block(w)
        for l in range(L):
            if dist is not None:
                stages.disturbance(w, l, ts, kind0, kind1)
            stages.rk4_stage(w, l, wgt, nxt, w[F_TM * L + l], F_YT, F_TRIG_T, F_YA)
    for l in range(L):
        stages.rk4_end(w, l)
    _trig_block(w)
    stopped = 0
    for l in range(L):
        stopped += stages.divergence(w, l, tilt, cos_phi, speed2, distance2)
    return stopped


@njit_borrow
def _final_block(w: np.ndarray, span: float) -> None:
    """Close every flying lane's error integral with the final state (span s)."""
    for l in range(L):
        stages.final_metrics(w, l, span)
