"""How each kernel scales from one thread to two on this machine, in one process: the lean
scalar kernel (``lean_kernel.py``, numba's ``prange``), quadlaw fl-pd and se3 on the vector
kernel (crazyflie, 1 m circle at 0.2 Hz, 1 kHz, ``save_every=0``, as ``bench.lean_ratios``),
N = 10 000 for 1 s, each on 1 and on 2 threads, the cases alternating round by round.

Printed per case: vehicle-steps/s (wall) and ns of CPU a vehicle-step (the process's CPU
time: every thread's), medians over the rounds; the 2-thread / 1-thread ratio of each; the
share of a CPU the process got (CPU / wall: about 2 on two free cores at 2 threads); each
quadlaw flight's ratio to the lean kernel on 1 and on 2 threads; the load average beside it.

``--pinned`` asks instead whether the two vCPUs share a core (SMT siblings share the vector
units, the divider, the caches): each kernel on one thread pinned to vCPU 0, while a
neighbour process pinned to vCPU 1 (the same kernel, an AVX-512 FMA loop, a division and
square-root loop, a scalar FMA chain) is paused and running in alternate samples; the ratio
of each pair's CPU time says what a busy sibling costs (1.0 on two cores). The neighbour is
of this session, so where the scheduler shares the CPUs by session (autogroups) it gets only
what this process leaves of the session's share: its share of vCPU 1 is printed beside.

    python benchmarks/thread_scaling.py [--rounds 3] [--n 10000] [--duration 1.0]
    python benchmarks/thread_scaling.py --pinned [--pairs 10] [--duration 0.2]
    python benchmarks/thread_scaling.py --topology

``--topology`` bounces a cache line between a thread on each vCPU (a C ping-pong, built with
gcc): the two hardware threads of one core share their L1, so the round trip between them
takes a few ns to a little over ten; between two cores it takes tens of ns, across the dies of
an EPYC around a hundred or more.

Threads: the lean kernel by ``numba.set_num_threads``; quadlaw's pool reads
``numba.config.NUMBA_NUM_THREADS`` (not ``numba.set_num_threads``), so this script sets it
and drops the pool between thread counts. The machine is shared: read the ratios of one run.
"""

from __future__ import annotations

import argparse
import math
import os
import signal
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import NamedTuple

import numba
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import lean_kernel

import quadlaw
from quadlaw.sim import _kernel as K


class Sample(NamedTuple):
    """One timed call: wall seconds, CPU seconds of the process, vehicle-steps (or work units)."""

    wall: float
    cpu: float
    work: float


def set_threads(t: int) -> None:
    """t threads for numba's prange and for quadlaw's pool (a pool with more workers is dropped:
    ``K.pool`` keeps one that is large enough, which would run 2 threads for a 1-thread call)."""
    numba.set_num_threads(t)
    numba.config.NUMBA_NUM_THREADS = t
    if K._POOL is not None and K._POOL[1]._max_workers != t:
        K._POOL[1].shutdown(wait=True)
        K._POOL = None


def timed(fn: Callable[[], float]) -> Sample:
    t0, c0 = time.perf_counter(), time.process_time()
    work = fn()
    return Sample(time.perf_counter() - t0, time.process_time() - c0, work)


def lean_case(params, n: int, duration: float) -> Callable[[], float]:
    prm = lean_kernel.lean_params(params)
    steps = round(duration / 1e-3)
    omega = 2 * math.pi * 0.2

    def run() -> float:
        x = lean_kernel.start_states(n, 1.0)
        lean_kernel.fly(x, steps, 1e-3, prm, 1.0, omega)
        return n * steps

    return run


def quadlaw_case(params, controller: str, n: int, duration: float) -> Callable[[], float]:
    circle = quadlaw.references.Circle(radius=1.0, frequency=0.2)

    def run() -> float:
        quadlaw.simulate(params, controller, circle, duration=duration, n_vehicles=n, save_every=0)
        return n * round(duration / 1e-3)

    return run


PROBE_LANES = 64  # 8 zmm registers of independent chains


@numba.njit(fastmath={"contract"}, cache=True)
def vector_loop(iters: int) -> float:
    """iters FMAs on each of 64 doubles (8 independent 512-bit chains): the vector units busy."""
    a = np.empty(PROBE_LANES)
    for l in range(PROBE_LANES):
        a[l] = 1.0 + l * 1e-3
    for _ in range(iters):
        for l in range(PROBE_LANES):
            a[l] = a[l] * 0.999999 + 1e-7
    return a.sum()


@numba.njit(fastmath={"contract"}, cache=True)
def divide_loop(iters: int) -> float:
    """Per iteration a 512-bit division and square root on each of 8 independent chains
    (the divider's throughput, which an SMT sibling would share)."""
    a = np.empty(PROBE_LANES)
    for l in range(PROBE_LANES):
        a[l] = 1.0 + l * 1e-3
    for _ in range(iters):
        for l in range(PROBE_LANES):
            a[l] = math.sqrt(2.0 / a[l] + 1.0)
    return a.sum()


@numba.njit(fastmath={"contract"}, cache=True)
def scalar_loop(iters: int) -> float:
    """One chain of iters dependent scalar FMAs (bound by one FMA's latency)."""
    x = 1.0
    for _ in range(iters):
        x = x * 0.999999 + 1e-7
    return x


NEIGHBOURS = ("same", "vector FMA", "vector div", "scalar chain")
"""What runs on the other vCPU in ``--pinned`` (or, paused, nothing of this script's): the
measured kernel itself (what a second thread of it would be), the FMA loop, the
division-and-square-root loop, the scalar chain."""


def neighbour_fn(kind: str, n: int, duration: float) -> Callable[[], float]:
    """The loop a neighbour process repeats: a kernel's case (one thread) or a probe."""
    if kind == "vector FMA":
        return lambda: vector_loop(2_000_000)
    if kind == "vector div":
        return lambda: divide_loop(200_000)
    if kind == "scalar chain":
        return lambda: scalar_loop(50_000_000)
    params = quadlaw.preset("crazyflie")
    return lean_case(params, n, duration) if kind == "lean" else quadlaw_case(params, kind, n, duration)


def neighbour(kind: str, cpu: int, n: int, duration: float) -> int:
    """A neighbour process's body: pinned to cpu, one thread, say "ready" once warm, then loop."""
    os.sched_setaffinity(0, {cpu})
    set_threads(1)
    fn = neighbour_fn(kind, n, duration)
    fn()
    print("ready", flush=True)
    while True:
        fn()


def _ticks(pid: int) -> int:
    """utime + stime of a process, in clock ticks (/proc/PID/stat)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return int(fields[11]) + int(fields[12])


class Neighbour:
    """A neighbour process pinned to another vCPU, started warm and then paused and resumed
    (SIGSTOP, SIGCONT) between samples; :meth:`busy` is the share of a CPU it used since
    :meth:`mark`."""

    def __init__(self, kind: str, cpu: int, n: int, duration: float) -> None:
        import subprocess

        self.proc = subprocess.Popen([sys.executable, __file__, "--neighbour", kind, "--cpu", str(cpu), "--n", str(n),
                                      "--duration", str(duration)], stdout=subprocess.PIPE, text=True)
        if self.proc.stdout.readline().strip() != "ready":
            raise SystemExit(f"thread_scaling.py: the {kind} neighbour did not start")
        self.running = True

    def run(self, on: bool) -> None:
        if on != self.running:
            os.kill(self.proc.pid, signal.SIGCONT if on else signal.SIGSTOP)
            self.running = on

    def mark(self) -> None:
        self._t0, self._k0 = time.perf_counter(), _ticks(self.proc.pid)

    def busy(self) -> float:
        return (_ticks(self.proc.pid) - self._k0) / os.sysconf("SC_CLK_TCK") / (time.perf_counter() - self._t0)

    def stop(self) -> None:
        self.proc.kill()
        self.proc.wait()


def pinned(kinds: dict[str, Callable[[], float]], pairs: int, n: int, duration: float) -> None:
    """Each kernel on one thread pinned to vCPU 0 beside each neighbour of :data:`NEIGHBOURS`
    pinned to vCPU 1, paused and running in alternate samples: CPU ns a vehicle-step of each
    pair's two samples, their ratio (running / paused) per pair, medians: what a busy sibling
    costs a thread. Samples of a pair are adjacent in time, so the machine's drift cancels."""
    os.sched_setaffinity(0, {0})
    set_threads(1)
    for fn in kinds.values():
        fn()
    loads = [os.getloadavg()[0]]
    rows = []
    for k, fn in kinds.items():
        for nb_kind in NEIGHBOURS:
            nb = Neighbour(k if nb_kind == "same" else nb_kind, 1, n, duration)
            paused, running, share = [], [], []
            try:
                for p in range(pairs):
                    for on in ((False, True) if p % 2 == 0 else (True, False)):
                        nb.run(on)
                        nb.mark()
                        c0 = time.process_time()
                        work = fn()
                        ns = (time.process_time() - c0) / work * 1e9
                        (running if on else paused).append(ns)
                        if on:
                            share.append(nb.busy())
            finally:
                nb.stop()
            ratio = [r / q for q, r in zip(paused, running)]
            rows.append((k, nb_kind, statistics.median(paused), statistics.median(running), statistics.median(ratio),
                         min(ratio), max(ratio), statistics.median(share)))
            loads.append(os.getloadavg()[0])
            print(f"{k} beside {nb_kind} done (load {loads[-1]:.1f})", file=sys.stderr, flush=True)
    print(f"one thread pinned to vCPU 0, a neighbour pinned to vCPU 1 paused / running in alternate samples; "
          f"N = {n}, {duration} s a sample, {pairs} pairs; shared machine, load average {min(loads):.1f}-{max(loads):.1f}")
    print(f"{'kernel':8s} {'neighbour':14s} {'paused':>8s} {'running':>8s} {'running/paused per pair':>30s} "
          f"{'its share of vCPU 1':>20s}")
    for k, nb_kind, q, r, med, lo, hi, sh in rows:
        print(f"{k:8s} {nb_kind:14s} {q:8.2f} {r:8.2f} {med:14.3f} ({lo:.3f}-{hi:.3f}) {sh:20.2f}")
    same = {k: med for k, nb_kind, _, _, med, _, _, _ in rows if nb_kind == "same"}
    print("two threads of one kernel on two otherwise idle vCPUs would fly 2 / (running/paused beside itself) = "
          + ", ".join(f"{k} {2 / e:.2f}x" for k, e in same.items()) + " one thread's rate (if the neighbour's "
          "share were 1)")


PING_PONG_C = r"""
#define _GNU_SOURCE
#include <pthread.h>
#include <sched.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
static _Atomic long flag __attribute__((aligned(64)));
static long rounds = 2000, batches = 400;
static void pin(int cpu){cpu_set_t s;CPU_ZERO(&s);CPU_SET(cpu,&s);pthread_setaffinity_np(pthread_self(),sizeof s,&s);}
static void *pong(void *a){pin(1);for(long i=0;i<rounds*batches;i++){while(atomic_load_explicit(&flag,memory_order_acquire)!=2*i+1);atomic_store_explicit(&flag,2*i+2,memory_order_release);}return 0;}
static double now(){struct timespec t;clock_gettime(CLOCK_MONOTONIC,&t);return t.tv_sec*1e9+t.tv_nsec;}
static int cmp(const void*a,const void*b){double x=*(double*)a,y=*(double*)b;return x<y?-1:x>y;}
int main(){pthread_t t;pin(0);pthread_create(&t,0,pong,0);double *ns=malloc(batches*sizeof(double));long k=0;
for(long b=0;b<batches;b++){double t0=now();for(long i=0;i<rounds;i++,k++){atomic_store_explicit(&flag,2*k+1,memory_order_release);while(atomic_load_explicit(&flag,memory_order_acquire)!=2*k+2);}ns[b]=(now()-t0)/rounds;}
pthread_join(t,0);qsort(ns,batches,sizeof(double),cmp);printf("round trip ns: min %.1f p10 %.1f median %.1f\n",ns[0],ns[batches/10],ns[batches/2]);return 0;}
"""
"""Two threads pinned to vCPU 0 and 1 bounce one cache line (an atomic counter) 800 000 times:
the round trip's time in batches of 2000 (min, 10th percentile, median)."""


def topology() -> str:
    """The ping-pong's line (compiled with gcc in a temporary directory), or why not."""
    import shutil
    import subprocess
    import tempfile

    gcc = shutil.which("gcc") or shutil.which("cc")
    if gcc is None:
        return "no C compiler: the ping-pong needs gcc"
    with tempfile.TemporaryDirectory(prefix="quadlaw-pingpong-") as tmp:
        src, exe = Path(tmp) / "pp.c", Path(tmp) / "pp"
        src.write_text(PING_PONG_C)
        subprocess.run([gcc, "-O2", "-pthread", str(src), "-o", str(exe)], check=True)
        return subprocess.run([str(exe)], capture_output=True, text=True, check=True, timeout=300).stdout.strip()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--n", type=int, default=10_000)
    ap.add_argument("--duration", type=float, default=1.0)
    ap.add_argument("--controllers", default="fl-pd,se3")
    ap.add_argument("--pinned", action="store_true",
                    help="one thread pinned to vCPU 0 beside each neighbour on vCPU 1 instead")
    ap.add_argument("--pairs", type=int, default=10, help="--pinned: paused/running pairs per kernel and neighbour")
    ap.add_argument("--topology", action="store_true",
                    help="only the cache-line ping-pong between vCPU 0 and 1 (gcc): SMT siblings or two cores")
    ap.add_argument("--neighbour", help=argparse.SUPPRESS)
    ap.add_argument("--cpu", type=int, default=1, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.neighbour:
        return neighbour(args.neighbour, args.cpu, args.n, args.duration)
    if args.topology:
        print(f"vCPU 0 <-> vCPU 1 cache-line {topology()} (load average {os.getloadavg()[0]:.1f})")
        return 0
    if args.rounds < 1 or args.n < 1 or args.duration <= 0:
        raise SystemExit("thread_scaling.py: error: --rounds and --n must be >= 1, --duration > 0")
    if numba.config.NUMBA_NUM_THREADS < 2:
        raise SystemExit("thread_scaling.py: error: needs NUMBA_NUM_THREADS >= 2 (unset it)")
    params = quadlaw.preset("crazyflie")
    kinds: dict[str, Callable[[], float]] = {"lean": lean_case(params, args.n, args.duration)}
    for name in args.controllers.split(","):
        kinds[name] = quadlaw_case(params, name, args.n, args.duration)
    if args.pinned:
        pinned(kinds, args.pairs, args.n, args.duration)
        return 0
    cases = [(name, t, fn) for name, fn in kinds.items() for t in (1, 2)]
    for name, t, fn in cases:  # compile, warm the pool and the buffers
        set_threads(t)
        fn()
    got: dict[tuple[str, int], list[Sample]] = {(name, t): [] for name, t, _ in cases}
    loads = [os.getloadavg()[0]]
    for r in range(args.rounds):
        order = cases if r % 2 == 0 else cases[::-1]
        for name, t, fn in order:
            set_threads(t)
            got[name, t].append(timed(fn))
        loads.append(os.getloadavg()[0])
        print(f"round {r + 1}/{args.rounds} done (load {loads[-1]:.1f})", file=sys.stderr, flush=True)
    print(f"N = {args.n}, {args.duration} s at 1 kHz, {args.rounds} rounds alternating in one process; shared "
          f"machine, load average {min(loads):.1f}-{max(loads):.1f}; threading layer {numba.threading_layer()}")
    print(f"{'case':22s} {'thr':>3s} {'M steps/s':>10s} {'CPU ns/step':>12s} {'2t/1t rate':>11s} {'2t/1t CPU':>10s}"
          f" {'CPU/wall':>9s}")
    rate = {k: statistics.median(s.work / s.wall for s in v) for k, v in got.items()}
    cpu = {k: statistics.median(s.cpu / s.work * 1e9 for s in v) for k, v in got.items()}
    busy = {k: statistics.median(s.cpu / s.wall for s in v) for k, v in got.items()}
    for name, t, _ in cases:
        extra = ""
        if t == 2:
            extra = f" {rate[name, 2] / rate[name, 1]:10.2f}x {cpu[name, 2] / cpu[name, 1]:9.2f}x"
        else:
            extra = f" {'':11s} {'':10s}"
        print(f"{name:22s} {t:3d} {rate[name, t] / 1e6:10.2f} {cpu[name, t]:12.2f}{extra} {busy[name, t]:9.2f}")
    for name in kinds:
        if name == "lean":
            continue
        per_round = {t: [q.work / q.wall / (p.work / p.wall) for p, q in zip(got["lean", t], got[name, t])]
                     for t in (1, 2)}
        print(f"{name}/lean: 1 thread {rate[name, 1] / rate['lean', 1]:.2f}x (rounds "
              f"{', '.join(f'{x:.2f}' for x in per_round[1])}), 2 threads {rate[name, 2] / rate['lean', 2]:.2f}x "
              f"(rounds {', '.join(f'{x:.2f}' for x in per_round[2])}); CPU ns a vehicle-step "
              f"{cpu[name, 1] / cpu['lean', 1]:.2f}x / {cpu[name, 2] / cpu['lean', 2]:.2f}x the lean kernel's")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
