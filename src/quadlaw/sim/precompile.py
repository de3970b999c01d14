"""The compile planner: compile, before they are flown, the simulation kernels and controller
steps a program's flights need, several at once.

It stands above the simulator: it asks a :class:`~quadlaw.sim.Simulation` for the arguments
of its first kernel call (:meth:`Simulation.kernel_call`, nothing flies), probes them against
the disk cache (:mod:`quadlaw._compile`, which knows numba and nothing of the loop), and splits
what is missing between this process and fresh compile workers
(:class:`quadlaw._compile.Worker`, which run :func:`_compile_jobs`). The loop does not know it.
"""

from __future__ import annotations

import contextlib
import importlib
import time
from collections.abc import Sequence

from .. import _compile as C
from .. import _jit
from ..control.families import FAMILIES
from ..control.families.se3 import CODE as FAMILY_SE3
from . import _kernel as K
from .stepping import KernelCall, Simulation
from .vector import kernel as VK
from .vector.pipeline import control_sample

__all__ = ["kernel_call", "missing_kernels", "missing_steps", "missing_vector_kernels", "precompile", "split_jobs",
           "vector_call"]


def kernel_call(flight: dict) -> KernelCall:
    """The arguments ``simulate(**flight)`` passes to the compiled loop (``_run_range``) first,
    and what that specialization is, without flying (:meth:`Simulation.kernel_call`)."""
    options = {k: v for k, v in flight.items() if k != "throw"}  # simulate's own, no part of the flight
    return Simulation(**options).kernel_call()


def vector_call(flight: dict) -> KernelCall | None:
    """The struct-of-arrays kernel's arguments for ``simulate(**flight)`` if that kernel flies
    it (:meth:`Simulation.vector_call`), else None; nothing flies."""
    options = {k: v for k, v in flight.items() if k != "throw"}
    return Simulation(**options).vector_call()


def _compile_jobs(jobs: Sequence[tuple], report: bool = False) -> float:
    """In a worker process (or this one): compile each job into the shared disk cache, a
    kernel (``("kernel", flight, what)``) or the struct-of-arrays kernel (``("vector", flight,
    what)``) without flying, or a family's steps (``("step",
    (code, variants), what)``, one after the other in one process: a family's variants share
    most of their callees), or the struct-of-arrays kernel's control sample (``("sample",
    its key, what)``), or compiled functions for given argument types (``("signatures",
    ((module, name, argument types), ...), what)``: the vector kernel's blocks,
    :func:`quadlaw.sim.vector.kernel.block_calls`), or a call (``("call", "module:function",
    what)``: a function of no arguments that compiles or loads what it calls). Kernels and
    steps are independent: a kernel takes its step (and the vector kernel its sample) as a
    pointer. ``report``: write :data:`quadlaw._compile.JOB_DONE` on standard output after each
    job (what :meth:`quadlaw._compile.Worker.wait_for` reads)."""
    t0 = time.perf_counter()
    _jit.load_registries()  # numba's registries and the compile's stand-ins (a "sample" job compiles directly)
    for job in jobs:
        _compile_job(job)
        if report:
            print(C.JOB_DONE, flush=True)
    return time.perf_counter() - t0


def _compile_job(job: tuple) -> None:
    """One job of :func:`_compile_jobs`."""
    if job[0] == "signatures":
        for module, name, sig in job[1]:
            getattr(importlib.import_module(module), name).compile(sig)
    elif job[0] == "call":
        module, name = job[1].split(":")
        getattr(importlib.import_module(module), name)()
    elif job[0] == "step":
        code, variants = job[1]
        for variant in variants:
            FAMILIES.by_code(code).step_function(variant=variant).prepare()
    elif job[0] == "vector":
        call = vector_call(job[1])
        if call is not None:
            VK.ensure_kernel(call.args, call.what, parallel=False)
    elif job[0] == "sample":  # the vector kernel's control sample (VK.ensure_kernel)
        control_sample(*job[1]).prepare()
    else:
        args, what = kernel_call(job[1])
        C.ensure_compiled(K._run_range, args, what)
        if args.rotors is not None:  # a kernel that serves the rotor plant: its Python-side
            K.rotor_group(K.MODE_ROTORS, args.model.plant[:1])  # mixer and inverse compile too


def _captures(flights: Sequence[dict]) -> list[tuple[dict, tuple, str]]:
    """(flight, kernel arguments, what) of each flight that can be probed (:func:`kernel_call`);
    one that cannot is left out (it compiles when flown)."""
    out = []
    for flight in flights:
        try:
            out.append((flight, *kernel_call(flight)))
        except Exception:
            continue
    return out


def missing_kernels(flights: Sequence[dict], captures: Sequence[tuple] | None = None) -> list[tuple[dict, str, tuple]]:
    """The flights (one per specialization) whose simulation kernel is neither in memory nor
    in the disk cache, with what each is and the kernel's arguments (``captures``: those of
    :func:`_captures`, if already taken)."""
    seen: set = set()
    out = []
    for flight, args, what in _captures(flights) if captures is None else captures:
        try:
            key = C.fingerprint(K._run_range, args)
            if key is not None and (key in seen or key in C._READY):
                continue
            if key is not None:
                seen.add(key)
            if C.will_compile(K._run_range, args) is None:
                if key is not None:
                    C._READY.add(key)
                continue
        except Exception:
            continue
        out.append((flight, what, args))
    return out


def missing_vector_kernels(flights: Sequence[dict]) -> list[tuple[dict, str]]:
    """The flights (one per specialization) the struct-of-arrays kernel flies and whose kernel
    is neither in memory nor in the disk cache, with what each is."""
    seen: set = set()
    out = []
    for flight in flights:
        try:
            call = vector_call(flight)
            if call is None:
                continue
            key = (C.fingerprint(VK._run_chunk, call.args), call.what)  # what names the stages
            if key in seen:
                continue
            seen.add(key)
            if not VK.missing(call.args):
                continue
        except Exception:
            continue
        out.append((flight, call.what))
    return out


def missing_steps(flights: Sequence[dict], captures: Sequence[tuple] | None = None) -> list[tuple[tuple[int, str], str]]:
    """The built-in families' steps the flights fly and the disk cache lacks: ((family code,
    variant), what it is). A user's step is left out (it compiles when flown)."""
    out, seen = [], set()
    for _flight, args, _what in _captures(flights) if captures is None else captures:
        fn = args.step_fn
        code = getattr(fn, "family", None)
        key = (code, getattr(fn, "variant", ""))
        if code is None or key in seen:
            continue
        seen.add(key)
        try:
            if fn.missing():
                out.append((key, fn.what))
        except Exception:
            continue
    return out


# The cost model of split_jobs, in rough compile seconds: each kind of job alone in a fresh
# process, and what a job saves after one of its kind in the same process (kernels share the
# loop's callees, steps the model's). From benchmarks/compile_costs.py; the readings behind
# them are in docs/simulator.md ("Compile costs"). Only their ratios decide the split.
KERNEL_S = 3.8  # the plain simulation kernel
KERNEL_GROUP_S = {"disturbances or the rotor plant": 3.7}  # what a group of run_batch adds
OTHER_GROUP_S = 1.0  # any other group (floor, SO(3) plant, measurement)
# VECTOR_S is of one run in CPU time after the compiler's stand-ins (the plain kernel 3.65 s in
# it, near KERNEL_S; scaled by 3.8 / 3.65); the others are older readings (docs/simulator.md).
STEP_S = 2.9  # a cascade family's step
SE3_STEP_S = 1.3  # the SE(3) family's step
VECTOR_S = {"se3": 6.4, "fl": 7.9, "small-angle": 6.9}  # the struct-of-arrays kernel and a family's control
# sample, a first flight of 8 vehicles in one process (fl-pd, se3, pid; the kernel, shared by every
# family, most of it)
VARIANT_S = 0.6  # each further variant of a family's step
SHARED_S = {"kernel": 1.4, "step": 1.3, "vector": 5.6}
WORKER_START_S = 0.4  # a compile worker's start: an interpreter, numba, quadlaw
CALL_S = 0.6  # a call job (precompile's ``calls``)


def _cost(job: tuple) -> float:
    """Rough compile seconds of a job alone in a fresh process (see SHARED_S)."""
    if job[0] == "call":
        return CALL_S
    if job[0] == "vector":  # what: "the vector simulation kernel (family: its stages)..."
        return VECTOR_S.get(job[2].split("(", 1)[-1].split(":", 1)[0], max(VECTOR_S.values()))
    if job[0] == "step":
        code, variants = job[1]
        return (SE3_STEP_S if code == FAMILY_SE3 else STEP_S) + VARIANT_S * (len(variants) - 1)
    what = job[2]
    groups = what.split(" with ", 1)[1].split(" and ") if " with " in what else []
    return KERNEL_S + sum(KERNEL_GROUP_S.get(g, OTHER_GROUP_S) for g in groups)


def split_jobs(jobs: Sequence[tuple], n: int) -> list[list[tuple]]:
    """The jobs in n bins, bin 0 for this process and the others for workers (which start
    WORKER_START_S later): longest first, each to the bin it finishes soonest in, where a job
    costs SHARED_S[kind] less after one of its kind (kernels share the loop's callees, steps
    the model's)."""
    bins: list[list[tuple]] = [[] for _ in range(n)]
    load = [0.0] + [WORKER_START_S] * (n - 1)
    for job in sorted(jobs, key=_cost, reverse=True):
        shared = SHARED_S.get(job[0], 0.0)
        ends = [load[b] + max(0.3, _cost(job) - (shared if any(j[0] == job[0] for j in bins[b]) else 0.0))
                for b in range(n)]
        b = ends.index(min(ends))
        bins[b].append(job)
        load[b] = ends[b]
    return bins


def precompile(flights: Sequence[dict], workers: int | None = None, calls: Sequence[str] = ()) -> int:
    """Compile, before they are flown, the simulation kernels and the controller steps that
    ``simulate(**flight)`` for each flight needs and the disk cache lacks; returns how many
    were missing.

    flights : keyword arguments of :func:`quadlaw.simulate` (short ones: ``duration=0.01,
        save_every=0``; what matters is which optional parts they use: disturbances, the
        rotor plant, the floor, the SO(3) plant, which controller family, and whether the
        struct-of-arrays kernel flies it: give a batch's flight its ``n_vehicles``, since one
        vehicle alone flies on the scalar kernel). One per specialization is enough; the rest
        are dropped by a cheap probe each.
    workers : processes that compile at once, this one included (None:
        :func:`compile_workers`, at most 2). A kernel takes its controller step as a function
        pointer, so kernels and steps compile independently: the jobs are split between this
        process and ``workers - 1`` fresh worker processes by their rough cost
        (:func:`split_jobs`), and all write into the shared disk cache,
        from which this process loads what the workers compiled when it flies.
    calls : ``"module:function"`` names of functions of no arguments that compile (or load)
        more compiled code by calling it on small inputs (a program's batch functions, which
        would compile later, one after the other): jobs beside the others when anything else
        is missing (on a warm cache, none runs), not counted in the result.

    Never raises: a worker that fails leaves its jobs to be compiled when flown.
    """
    captures = _captures(flights)  # one probe per flight serves both lists
    by_family: dict[int, list[tuple[str, str]]] = {}
    for (code, variant), what in missing_steps(flights, captures):
        by_family.setdefault(code, []).append((variant, what))
    jobs: list[tuple] = [
        ("step", (code, tuple(v for v, _ in found)), " and ".join(w for _, w in found))
        for code, found in by_family.items()
    ]
    jobs += [("kernel", flight, what) for flight, what, _args in missing_kernels(flights, captures)]
    jobs += [("vector", flight, what) for flight, what in missing_vector_kernels(flights)]
    if not jobs:
        return 0
    parts = len(jobs)
    jobs += [("call", name, name) for name in calls]
    if workers is None:
        workers = C.compile_workers()
    if len(jobs) == 1 or workers <= 1 or not C._jit.CACHE:  # worker processes share code through the disk cache
        with contextlib.suppress(Exception):  # a failed part compiles (and reports) when flown
            _compile_jobs(jobs)
        return parts
    n = min(workers, len(jobs))
    bins = split_jobs(jobs, n)
    C.say(f"compiling {parts} parts of the simulator (kernels and controller steps), {n} at a time "
        f"(once per machine; cached in {C._home(C._jit.CACHE_DIR)})")
    t0 = time.perf_counter()
    C._HUSH.append(True)  # one line for all of them
    started: list[C.Worker] = []
    interrupted = True
    try:
        for grp in (g for g in bins[1:] if g):
            with contextlib.suppress(Exception):  # no processes here (a sandbox): compiled when flown
                started.append(C.Worker(grp))
        with contextlib.suppress(Exception):
            _compile_jobs(bins[0])
        interrupted = False
    finally:
        for w in started:
            w.stop() if interrupted else w.wait()  # Ctrl-C stops the workers too
        C._HUSH.pop()
    C.say(f"compiled in {time.perf_counter() - t0:.1f} s")
    return parts
