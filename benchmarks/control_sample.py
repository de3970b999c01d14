"""The vector kernel's control sample alone, on one block of a real flight, and what its
per-block branch for the commanded roll and pitch buys: the sample as built (one loop of
atan's, se3: and asin's, first range when every lane of the block lies in it) against the same
sample compiled with that branch forced to the blended forms, alternating in one process.

    python benchmarks/control_sample.py [--controllers fl-pd se3] [--rounds 9] [--kernel]

The block: 16 vehicles (one full block, above every CPU's routing threshold) on the crazyflie preset's 1 m circle at 0.2 Hz after 1 s (one thread),
its storage as the kernel left it. ns per vehicle-step: the sample called through its function
pointer, as the kernel calls it, 20 000 times on that block, CPU time of the thread, medians of
``--rounds``. ``--kernel``: also whole flights (N = 800, 1 s, no log) with each sample (the
kernel takes either through its pointer), CPU time of the process (one numba thread), and
whether their results have the same bits. The machine is shared: read the ratios, printed with the load.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
import uuid

import numba
import numpy as np

import quadlaw
from quadlaw import _jit
from quadlaw._jit import njit_inline, njit_pointer
from quadlaw.references import Circle
from quadlaw.sim.vector import kernel, pipeline
from quadlaw.sim.vector.block import LANES

CIRCLE = Circle(radius=1.0, frequency=0.2)


@numba.njit
def _calls(control, w, n):
    for _ in range(n):
        control(w)


_FL_ANGLES, _SE3_ATTITUDE = pipeline.fl_angles, pipeline.se3_attitude


@njit_inline
def _fl_blended(w, in_range):
    _FL_ANGLES(w, 0)  # as a block with a slot beyond the first range


@njit_inline
def _se3_blended(w, in_range):
    _SE3_ATTITUDE(w, 0)


def _flight_stage(controller: str, n: int = 16, **kw):
    """(the kernel's block storage after the flight, the flight's compiled sample, result)."""
    got = {}
    real = kernel._chunk_args

    def spy(*a, **k):
        args, what = real(*a, **k)
        got["stage"] = args[10]
        return args, what

    kernel._chunk_args = spy
    try:
        r = quadlaw.simulate(quadlaw.preset("crazyflie"), controller, CIRCLE, duration=1.0, n_vehicles=n, save_every=0,
                             **kw)
    finally:
        kernel._chunk_args = real
    return kernel._LOCAL.blocks[0].copy(), got["stage"], r


def _blended_stage(stage: pipeline.BlockStage) -> pipeline.BlockStage:
    """The stage's sample compiled afresh with its per-block branch forced to the blended forms."""
    family, pos, att, mode, ablated = stage.key
    saved = pipeline.fl_angles, pipeline.se3_attitude
    pipeline.fl_angles, pipeline.se3_attitude = _fl_blended, _se3_blended
    try:
        _jit._UNTYPED_IR.clear()  # the inlined IR is cached per process: rebuild it from the patched globals
        fn = pipeline._lane_sample_function(family == "se3", family == "small-angle", pos, att, mode, ablated)
        fn.__name__ = fn.__qualname__ = "blended_" + uuid.uuid4().hex  # no disk-cache entry to reuse
        out = pipeline.BlockStage(njit_pointer(fn), stage.names, stage.integrals, stage.key)
        out.prepare()  # now, while the globals are patched
    finally:
        pipeline.fl_angles, pipeline.se3_attitude = saved
        _jit._UNTYPED_IR.clear()
    return out


def _sample_ns(stage, w: np.ndarray, calls: int = 20_000) -> float:
    w = w.copy()
    _calls(stage, w, 10)
    t = time.thread_time()
    _calls(stage, w, calls)
    return (time.thread_time() - t) / calls / LANES * 1e9


def _flight_ns(controller: str, stage, n: int = 800):
    real = kernel._chunk_args

    def swap(*a, **k):
        args, what = real(*a, **k)
        return (*args[:10], stage, *args[11:]), what

    x0 = np.zeros((n, 12))
    x0[:, 0], x0[:, 2] = 1.0, np.linspace(0.0, 0.05, n)
    kernel._chunk_args = swap
    try:
        t = time.process_time()  # the kernel may run on the pool's threads
        r = quadlaw.simulate(quadlaw.preset("crazyflie"), controller, CIRCLE, duration=1.0, initial_state=x0,
                             save_every=0)
        return (time.process_time() - t) / (n * 1000) * 1e9, r
    finally:
        kernel._chunk_args = real


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--controllers", nargs="+", default=["fl-pd", "se3"])
    ap.add_argument("--rounds", type=int, default=9)
    ap.add_argument("--kernel", action="store_true", help="also whole flights, N = 800")
    a = ap.parse_args()
    if a.rounds < 1:
        raise SystemExit("control_sample.py: error: --rounds must be >= 1")
    numba.set_num_threads(1)
    for controller in a.controllers:
        w, built, _ = _flight_stage(controller)
        stages = {"as built": built, "blended": _blended_stage(built)}
        ns = {k: [] for k in stages}
        for _ in range(a.rounds):
            for k, s in stages.items():
                ns[k].append(_sample_ns(s, w))
        med = {k: statistics.median(v) for k, v in ns.items()}
        print(f"{controller} ({built.names}): the sample alone {med['as built']:.2f} ns per vehicle-step, "
              f"blended {med['blended']:.2f}: {med['as built'] / med['blended']:.3f}x; load {os.getloadavg()}")
        if a.kernel:
            ns = {k: [] for k in stages}
            res = {}
            for _ in range(max(3, a.rounds // 2)):
                for k, s in stages.items():
                    t, res[k] = _flight_ns(controller, s)
                    ns[k].append(t)
            med = {k: statistics.median(v) for k, v in ns.items()}
            same = all(np.array_equal(getattr(res["as built"], f), getattr(res["blended"], f), equal_nan=True)
                       for f in ("final_state", "t_diverged"))
            print(f"  whole flights N = 800: {med['as built']:.2f} against {med['blended']:.2f} ns per vehicle-step, "
                  f"{med['as built'] / med['blended']:.3f}x; the same bits: {same}; load {os.getloadavg()}")


if __name__ == "__main__":
    main()
