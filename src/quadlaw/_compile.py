"""Say so before compiling: one line on stderr when a kernel specialization is not in the
on-disk cache and is about to be compiled, one more when it is done.

    quadlaw: compiling the simulation kernel for controller steps (once per machine; cached in ~/.cache/quadlaw/numba-0.68.1-...)
    quadlaw: compiled in 4.8 s

:func:`ensure_compiled` is called with the dispatcher and the arguments of the call that is
about to be made. It computes the argument types as the dispatcher would (``numba.typeof``
for an argument), and

* returns at once if this process has already seen arguments of those types for that
  dispatcher: a warm call is numba's own C fingerprint of the argument tuple
  (``numba._dispatcher.compute_fingerprint``, the key of its type cache) and a set look-up,
  far cheaper than ``numba.typeof`` of the 16 nested arguments (docs/architecture.md);
* returns if the dispatcher already holds that signature;
* otherwise probes the disk cache's index for the signature's key (the very key numba's
  ``FunctionCache.load_overload`` looks up, without loading the code): if it is there, the
  call loads it, nothing is said;
* otherwise says so, compiles that signature (``dispatcher.compile(sig)``, which also writes
  the disk cache) and says how long it took.

Any exception inside the probe, and a failed compile, is swallowed: the call that follows
then does what it would have done anyway (and raises the compile error itself). Under
``NUMBA_DISABLE_JIT=1`` the "dispatcher" is the plain function and nothing happens.

The lines go to the progress display when one is open (:mod:`quadlaw.progress`), else to
the ``logging`` logger ``quadlaw`` at level INFO when the program has configured logging (a
handler on it or on the root logger), else straight to stderr, prefixed ``quadlaw:``.
``QUADLAW_QUIET=1`` silences them.
"""

from __future__ import annotations

import contextlib
import logging
import os
import sys
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

from . import _jit

LOG = logging.getLogger("quadlaw")
_HUSH: list[bool] = []  # non-empty while precompile speaks for the kernels it compiles
_READY: set[tuple[int, bytes]] = set()  # (id of a dispatcher, fingerprint of its arguments) known compiled
# while a progress display is open (quadlaw.progress.Display), the last one shows the lines
LISTENERS: list[Callable[[str], None]] = []
FUNCTION_LOCK = threading.RLock()
"""Held while a user's or a family's function pointer is compiled or looked up: the loop's
threads unbox one function at once, and it compiles, and is announced, once."""


def say(msg: str) -> None:
    """One line through the open progress display, else the ``quadlaw`` logger, or plain
    stderr if logging is not configured."""
    if os.environ.get("QUADLAW_QUIET") or _HUSH:
        return
    if LISTENERS:
        LISTENERS[-1](msg)
    elif LOG.hasHandlers():
        LOG.info(msg)
    else:
        sys.stderr.write(f"quadlaw: {msg}\n")  # one write: lines of two threads never run together
        sys.stderr.flush()


def _home(path: str | None) -> str:
    from ._disk_cache import saving

    if path is None or not saving():  # no private cache directory (quadlaw._jit), or a full disk
        return "nowhere: the disk cache is off"
    home = os.path.expanduser("~")
    return "~" + path[len(home):] if home != "~" and path.startswith(home + os.sep) else path


def _signature(dispatcher: Any, args: Sequence[Any]) -> tuple | None:
    """The argument types the dispatcher would compile for args (None: it is no dispatcher)."""
    if getattr(dispatcher, "overloads", None) is None:  # NUMBA_DISABLE_JIT: a plain function
        return None
    from numba.core.typing.typeof import Purpose, typeof

    return tuple(typeof(a, Purpose.argument) for a in args)


def in_disk_cache(dispatcher: Any, sig: tuple) -> bool:
    """Whether the disk cache's index holds sig (the key ``load_overload`` would look up)."""
    cache = dispatcher._cache
    if not getattr(cache, "_enabled", False):
        return False
    key = cache._index_key(sig, dispatcher.targetctx.codegen())
    return key in cache._cache_file._load_index()


def known(dispatcher: Any, sig: tuple) -> bool:
    """Whether dispatcher holds sig in memory or its disk cache's index holds it."""
    return sig in dispatcher.overloads or in_disk_cache(dispatcher, sig)


def will_compile(dispatcher: Any, args: Sequence[Any]) -> tuple | None:
    """The signature a call with args would compile (neither in memory nor on disk), or None."""
    sig = _signature(dispatcher, args)
    if sig is None or known(dispatcher, sig):
        return None
    return sig


def fingerprint(dispatcher: Any, args: Sequence[Any]) -> tuple | None:
    """A key of the argument types for dispatcher: numba's C fingerprint of the arguments
    (the key of its own type cache), with each argument that declares its numba type (a
    controller step's function pointer, which numba cannot fingerprint) in by that type."""
    try:
        from numba._dispatcher import compute_fingerprint

        args = tuple(args)
        typed = tuple(k for k, a in enumerate(args) if hasattr(a, "_numba_type_"))
        if typed:
            kinds = tuple(id(args[k]._numba_type_) for k in typed)  # numba types are interned
            args = tuple(None if hasattr(a, "_numba_type_") else a for a in args)
            return id(dispatcher), compute_fingerprint(args), typed, kinds
        return id(dispatcher), compute_fingerprint(args)
    except Exception:  # a value numba cannot fingerprint: probe by types every time
        return None


def ensure_compiled(dispatcher: Any, args: Sequence[Any], what: str) -> None:
    """Compile dispatcher for args now, announced, if that needs a compile; never raises."""
    key = fingerprint(dispatcher, args)
    if key is not None and key in _READY:
        return
    _jit.load_registries()  # the first call of a process: numba's registries, minus a scipy import
    try:
        sig = will_compile(dispatcher, args)
    except Exception:  # a probe must never break a run
        return
    if sig is None:
        if key is not None:
            _READY.add(key)
        return
    say(f"compiling {what} (once per machine; cached in {_home(_jit.CACHE_DIR)})")
    t0 = time.perf_counter()
    try:
        dispatcher.compile(sig)
    except Exception:  # the call itself reports it
        say("compile failed")
        return
    say(f"compiled in {time.perf_counter() - t0:.1f} s")
    if key is not None:
        _READY.add(key)


def ensure_signature(dispatcher: Any, sig: tuple, what: str, cached: bool = True) -> None:
    """Compile dispatcher for the argument types sig now, announced, unless it is in memory
    or in the disk cache (then the compile below loads it); never raises. ``cached``: whether
    the dispatcher keeps its code in the disk cache (else the line says "once per process")."""
    _jit.load_registries()
    try:
        sig = tuple(sig)
        there = known(dispatcher, sig)
    except Exception:
        there = True  # cannot tell: compile silently
    if not there:
        where = f"once per machine; cached in {_home(_jit.CACHE_DIR)}" if cached else "once per process"
        say(f"compiling {what} ({where})")
    t0 = time.perf_counter()
    try:
        dispatcher.compile(sig)
    except Exception:  # the call itself reports it
        if not there:
            say("compile failed")
        return
    if not there:
        say(f"compiled in {time.perf_counter() - t0:.1f} s")


def kernel_variant(
    dist: Any, rotors: Any, step_fn: Any = None, floor: Any = None, plant: Any = None, measurement: Any = None,
    dist_fn: Any = None, events: Any = None,
) -> str:
    """What a specialization of the simulation kernel is, from run_batch's optional groups
    (disturbances and rotors come together: one kernel serves a flight with either)."""
    head = "controller steps" if step_fn is not None else "external commands"
    parts = [name for name, group in (
        ("disturbances or the rotor plant", dist if dist is not None else rotors),
        ("the floor", floor), ("the SO(3) plant", plant), ("measurement noise or delay", measurement),
        ("a user disturbance", dist_fn), ("events", events),
    ) if group is not None]
    return "the simulation kernel for " + head + (" with " + " and ".join(parts) if parts else "")


# What a compile worker runs: ``python -c WORKER``, the jobs, this process's sys.path and whether
# to report each finished job pickled on its standard input (as multiprocessing's spawn passes
# sys.path).
WORKER = (
    "import pickle, sys; path, jobs, report = pickle.load(sys.stdin.buffer); sys.path[:] = path; "
    "from quadlaw.sim.precompile import _compile_jobs; _compile_jobs(jobs, report)"
)
JOB_DONE = "quadlaw: compile job done"
"""The line a reporting worker writes on its standard output after each job."""


class Worker:
    """A fresh interpreter that compiles jobs (:func:`quadlaw.sim.precompile._compile_jobs`) into the shared disk
    cache, silently. Not multiprocessing: its spawn start re-runs the program's main script
    in the worker, so a user's script without an ``if __name__ == "__main__":`` guard would
    run twice on its first flight (its output printed twice, its flights flown twice, and
    this process waiting for the copy to end)."""

    def __init__(self, jobs: Sequence[tuple], report: bool = False) -> None:
        import pickle
        import subprocess

        if getattr(sys, "frozen", False) or not sys.executable:  # no interpreter to start
            raise OSError("no Python interpreter to start a compile worker with")
        payload = pickle.dumps((list(sys.path), list(jobs), report))
        self.done = 0  # jobs it has reported finished (report=True: :meth:`wait_for`)
        self.proc = subprocess.Popen(
            [sys.executable, "-c", WORKER], stdin=subprocess.PIPE,
            stdout=subprocess.PIPE if report else subprocess.DEVNULL,
            stderr=subprocess.DEVNULL, env=dict(os.environ, QUADLAW_QUIET="1"),
        )
        try:
            self.proc.stdin.write(payload)
            self.proc.stdin.close()
        except BaseException:
            self.stop()
            raise

    def wait_for(self, count: int) -> bool:
        """Wait until a reporting worker (``report=True``) has finished its first ``count`` jobs;
        whether it did (False: it ended before, or it does not report)."""
        out = self.proc.stdout
        while self.done < count:
            line = out.readline() if out is not None else b""
            if not line:
                return False
            if line.decode(errors="replace").strip() == JOB_DONE:
                self.done += 1
        return True

    def wait(self) -> bool:
        """Wait for the worker to end (stopping it if the wait is interrupted); whether it
        compiled everything."""
        try:
            if self.proc.stdout is not None:
                self.proc.stdout.read()  # to its end: a reporting worker never blocks on a full pipe
            return self.proc.wait() == 0
        finally:
            self.stop()

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()
        if self.proc.stdout is not None:
            self.proc.stdout.close()


def compile_first(step: Any, dispatcher: Any, args: Sequence[Any], what: str) -> bool:
    """The first flight on an empty cache, when both its kernel and its family's step are
    missing and a core is idle: the kernel compiles here while a worker process compiles the
    step (into the shared disk cache, from which this process then loads it), about the time
    of the longer of the two instead of their sum. The kernel, the longer, compiles here: the
    worker's start (about a second: an interpreter, numba, quadlaw) overlaps it. Returns False
    (nothing done) when that does not apply; the caller then compiles both here, one after
    the other."""
    try:
        if (not _jit.CACHE or getattr(step, "family", None) is None or not step.missing()
                or will_compile(dispatcher, args) is None or compile_workers() < 2):
            return False
    except Exception:
        return False
    say(f"compiling {what} and {step.what}, 2 at a time (once per machine; cached in {_home(_jit.CACHE_DIR)})")
    t0 = time.perf_counter()
    _HUSH.append(True)
    try:
        try:
            worker = Worker([("step", (step.family, (step.variant,)), step.what)])
        except Exception:  # no processes here: both compile here
            worker = None
        interrupted = True
        try:
            ensure_compiled(dispatcher, args, what)
            interrupted = False
        finally:
            if worker is not None:
                worker.stop() if interrupted else worker.wait()  # Ctrl-C stops the worker too
        step.prepare()  # loads what the worker cached (compiles it, if the worker failed)
    finally:
        _HUSH.pop()
    say(f"compiled in {time.perf_counter() - t0:.1f} s")
    return True


def _cpu_times() -> tuple[int, int, int]:
    """(idle, total) jiffies of all CPUs since boot, from /proc/stat, and this process's own
    CPU jiffies (all its threads, /proc/self/stat: user + system) (Linux)."""
    with open("/proc/stat", encoding="ascii") as f:
        fields = [int(v) for v in f.readline().split()[1:9]]
    with open("/proc/self/stat", encoding="ascii") as f:
        own = f.read().rsplit(")", 1)[1].split()  # after the command's name, which may hold spaces
    return fields[3] + fields[4], sum(fields), int(own[11]) + int(own[12])  # idle + iowait; user .. steal


# the last reading of the CPU times (time.monotonic() s, _cpu_times()): taken when this module
# is imported and by each measure, so that the next measure can use the time since then as
# its window instead of waiting (a first flight's import is part of that window)
_LAST_READING: list[tuple[float, tuple[int, int, int]]] = []
READING_MAX_AGE = 5.0  # s: an older reading is no longer "now"


def _take_reading() -> tuple[int, int, int]:
    times = _cpu_times()
    _LAST_READING[:] = [(time.monotonic(), times)]
    return times


def idle_cores(window: float = 0.1, reuse: bool = False) -> float:
    """How many cores are idle, or busy with this process only: measured over ``window`` s
    from /proc/stat where there is one (Linux), else the cores minus the 1-minute load
    average. /proc/stat comes first because the load average also counts tasks that wait
    without using a CPU (a VM's kernel threads), which reads an idle machine as busy. This
    process's own use counts as idle: it is about to compile, and its threads are no other
    work. An OpenBLAS worker thread spins for a while after a BLAS call before it sleeps and
    reads as a busy core (``OPENBLAS_NUM_THREADS=1`` avoids it; docs/simulator.md).

    ``reuse``: if this process's last reading (its import of quadlaw, or the last measure)
    is ``window`` to ``READING_MAX_AGE`` s old, the window runs from there, without waiting:
    a first flight does not sleep 0.1 s before it compiles."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    try:
        last = _LAST_READING[0] if reuse and _LAST_READING else None
        if last is not None and window <= time.monotonic() - last[0] <= READING_MAX_AGE:
            idle0, total0, own0 = last[1]
        else:
            idle0, total0, own0 = _cpu_times()
            time.sleep(window)
        idle1, total1, own1 = _take_reading()
        if total1 > total0:
            free = min(total1 - total0, idle1 - idle0 + own1 - own0)
            return min(cores, (os.cpu_count() or cores) * free / (total1 - total0))
    except (OSError, ValueError, IndexError):
        pass
    try:
        return cores - os.getloadavg()[0]
    except (OSError, AttributeError):  # no load average on this platform
        return 1.0


def compile_workers(limit: int = 2) -> int:
    """How many processes should compile at once: ``$QUADLAW_COMPILE_WORKERS`` if set, else
    the cores idle now (:func:`idle_cores`, since the last reading if that is recent;
    rounded), 1 to limit. A second compiling process is used only on an idle core: it should
    not take CPU from other work on the machine."""
    env = os.environ.get("QUADLAW_COMPILE_WORKERS")
    if env:
        with contextlib.suppress(ValueError):
            return max(1, int(env))
    return max(1, min(limit, int(idle_cores(reuse=True) + 0.5)))


with contextlib.suppress(OSError, ValueError, IndexError):  # the first reading: quadlaw's import
    _take_reading()
