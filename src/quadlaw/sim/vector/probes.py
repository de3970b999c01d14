"""Each vector stage alone in a loop over one block's lanes, compiled afresh (no disk cache)
so that its machine code can be read: ``benchmarks/vector_asm.py`` counts the vector
instructions, ``tests/test_vector_kernel.py`` fails when the RK4 stage's width drops.
Vectorization fails silently (an alias check, a branch, a call that is not inlined), and
each failure costs the whole factor: this is how it is seen."""

from __future__ import annotations

import re
from collections.abc import Callable

import numba
import numpy as np

from ...control.families.cascade import DERIV_BOUNDED
from ...control.laws import LAW_PD
from . import kernel, pipeline, so3_plant, stages
from .block import F_TRIG_T, F_YA, F_YT, F_ZA, F_ZT, LANES, lanes, new_block
from .routing import vector_width  # noqa: F401  (the probes' readers ask it here)

L = LANES


def _rk4_stage(w, wgt, nxt):
    for l in range(L):
        stages.rk4_stage(w, l, wgt, nxt, stages.thrust_accel(w, l), F_YT, F_TRIG_T, F_YA)


def _control_finish(w, first, dtc):
    s = 0
    for l in range(L):
        s += stages.control_finish(w, l, first, dtc, True)
    return s


def _store_trig(w):
    for l in range(L):
        stages.store_trig(w, l, F_YT, F_TRIG_T)


def _store_trig_small(w):
    for l in range(L):
        stages.store_trig_small(w, l, F_YT, F_TRIG_T)


def _small_angles(w):
    small = 0
    for l in range(lanes(w)):
        small += stages.small_angles(w, l, F_YT)
    return small


def _disturbance(w, t):
    for l in range(L):
        stages.disturbance(w, l, t, 4, 3)


def _divergence(w, tilt, cos_phi, speed2, distance2):
    for l in range(L):
        stages.divergence(w, l, tilt, cos_phi, speed2, distance2)


def _sample_metrics(w, first, dtc):
    for l in range(L):
        stages.sample_metrics(w, l, first, 0.0, 0.0, dtc)


def _so3_stage(w, wgt, nxt):
    for l in range(L):
        so3_plant.stage(w, l, wgt, nxt, F_ZT, F_ZA, 0.0, 0.0, 0.0)


def _so3_end(w):
    first = 0
    for l in range(L):
        first += so3_plant.end_arguments(w, l)
    for l in range(L):
        so3_plant.end(w, l)
    return first


def _so3_end_first(w):
    first = 0
    for l in range(L):
        first += so3_plant.end_arguments(w, l)
    for l in range(L):
        so3_plant.end_first_ranges(w, l)
    return first


def _so3_stage_view(w):
    for l in range(L):
        so3_plant.stage_view(w, l)


def _control_check(w):
    s = 0
    for l in range(lanes(w)):
        s += stages.control_check(w, l)
    return s


PROBES: dict[str, tuple[Callable, tuple]] = {
    "rk4 stage (plant eq. (7))": (_rk4_stage, (0.1, 0.2)),
    "rk4 step (kernel: 4 stages + trig)": (kernel._step_block.py_func, (0.0, 5e-4, 1e-3 / 6.0, 1e-3, None, -1.0, 0.0,
                                                                        1e30, 1e30)),
    "trig of the stage state (sincos x3)": (_store_trig, ()),
    "trig of the stage state, reduction-free (x3)": (_store_trig_small, ()),
    "the block's test for the reduction-free trig": (_small_angles, ()),
    "the stage trig (test, then either loop)": (kernel._stage_trig_block.py_func, ()),
    "so3: rk4 stage": (_so3_stage, (0.1, 0.2)),
    "so3: end of step (normalise, Euler view)": (_so3_end, ()),
    "so3: end of step, first ranges": (_so3_end_first, ()),
    "so3: rk4 step (kernel: T/m, 4 stages, end, monitor)": (so3_plant.step_block.py_func, (
        0.0, 5e-4, 1e-3 / 6.0, 1e-3, None, -1.0, 0.0, 1e30, 1e30)),
    "so3: the stage's Euler view": (_so3_stage_view, ()),
    "se3 control sample": (pipeline.se3_sample.py_func, ()),
    "cascade: position inputs": (pipeline.position_inputs.py_func, ()),
    "fl: limits, eq. (10)": (pipeline.thrust_attitude.py_func, ()),
    "fl: closed-loop inputs": (pipeline.closed_loop_inputs.py_func, ()),
    "fl: closed-loop rates": (pipeline.closed_loop_rates.py_func, ()),
    "fl: bounded rates": (pipeline.bound_rates.py_func, ()),
    "fl: flat rates": (pipeline.flat_rates.py_func, ()),
    "cascade: attitude inputs": (pipeline.attitude_inputs.py_func, ()),
    "fl: torque, eq. (11)": (pipeline.torque.py_func, ()),
    "pd: position law": (pipeline.pd_position.py_func, ()),
    "pd: jets": (pipeline.pd_jets.py_func, ()),
    "backstepping: position law": (pipeline.backstepping_position.py_func, ()),
    "backstepping: jets": (pipeline.backstepping_jets.py_func, ()),
    "smc: position law": (pipeline.smc_position.py_func, ()),
    "smc: jets": (pipeline.smc_jets.py_func, ()),
    "smc-eq: attitude law": (pipeline.smc_eq_attitude.py_func, ()),
    "smc-eq: jets": (pipeline.smc_eq_jets.py_func, ()),
    "pid: limits, small-angle attitude map": (pipeline.small_thrust_attitude.py_func, ()),
    "pid: integrals": (pipeline.small_integrate.py_func, ()),
    "pid: torque": (pipeline.small_torque.py_func, ()),
    "fl-pd control sample (bounded mode)": (
        pipeline.control_sample("fl", LAW_PD, LAW_PD, DERIV_BOUNDED).dispatcher.py_func, ()),
    "pid control sample": (pipeline.control_sample("small-angle", LAW_PD, LAW_PD).dispatcher.py_func, ()),
    "control check (Reason.CONTROL)": (_control_check, ()),
    "disturbance (sin x + sin t)": (_disturbance, (0.5,)),
    "divergence monitor": (_divergence, (0.1, 1e-3, 1e4, 1e6)),
    "running metrics": (_sample_metrics, (False, 1e-3)),
    "after the sample (keep, check, metrics)": (_control_finish, (False, 1e-3)),
}
"""Each probe by name: (a function of the block and extra arguments, the extra arguments); a
control stage is :mod:`.pipeline`'s own (its Python function, compiled afresh)."""


def assembly(name: str) -> str:
    """The machine code of probe ``name``, compiled now with the kernel's options."""
    fn, extra = PROBES[name]
    compiled = numba.njit(error_model="numpy", _nrt=False, cache=False)(fn)
    compiled(new_block(), *extra)
    return next(iter(compiled.inspect_asm().values()))


def count_ops(asm: str) -> dict[str, int]:
    """Floating-point arithmetic instructions by register width: packed on zmm/ymm/xmm (vector)
    and scalar (``...sd``)."""
    arith = r"v(?:add|sub|mul|div|sqrt|fmadd\w*|fmsub\w*|fnmadd\w*|min|max|and|or|xor|blendm|cmp)"
    out = {"zmm": 0, "ymm": 0, "xmm_packed": 0, "scalar": 0}
    for line in asm.splitlines():
        line = line.strip()
        m = re.match(arith + r"(p[sd]|s[sd])\b(.*)", line)
        if not m:
            continue
        kind, rest = m.group(1), m.group(2)
        if kind.startswith("s"):
            out["scalar"] += 1
        elif "%zmm" in rest:
            out["zmm"] += 1
        elif "%ymm" in rest:
            out["ymm"] += 1
        else:
            out["xmm_packed"] += 1
    return out


_MASKED_STORE = re.compile(
    r"vmaskmovp[sd]\s+%[xy]mm\d+,\s*%[xy]mm\d+,\s*[^%\s]"  # AVX: vmaskmovpd %ymm, %ymm(mask), mem
    r"|vmov\w*\s+%[xyz]mm\d+,\s*[^%\s][^{]*\{%k\d\}"  # AVX-512: vmovupd %zmm, mem {%k}
)


def masked_stores(asm: str) -> int:
    """Masked stores to memory in ``asm`` (AT&T syntax): ``vmaskmovpd`` with a memory destination
    (AVX, AVX2) and a ``vmov...`` to memory under a ``{%k}`` mask (AVX-512). LLVM makes one of a
    store that keeps a field's old value by a select (``quadlaw._blend.keep`` prevents it); on
    AVX2 on AMD's Zen 1-3 each costs many times a blend and a plain store."""
    return sum(1 for line in asm.splitlines() if _MASKED_STORE.search(line))


def probe_block() -> np.ndarray:
    return new_block()
