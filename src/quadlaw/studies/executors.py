"""Where chunks run: any ``concurrent.futures.Executor``, named by a short spec.

* ``serial``: in this process, one chunk after the other (all numba threads of the process);
* ``local[:N]`` (default, N = cores): N worker processes (``spawn``), each with
  ``cores // N`` numba threads, so workers x threads never exceed the cores unless asked
  (``threads=``);
* ``dask://HOST:PORT``: a running Dask distributed scheduler (one numba thread per task
  unless ``threads=``: start the workers with one Dask thread per core);
* ``dask-local[:N]``: a ``LocalCluster`` of N single-threaded worker processes on 127.0.0.1,
  started here and closed at the end.

Compiled code reaches workers through the on-disk compile cache: workers resolve
``QUADLAW_CACHE_DIR`` (inherited from this process, or set on the cluster's workers to a
shared directory) and load the kernels instead of compiling them.

``local`` is N single-process pools (:class:`ProcessWorkers`): a worker that dies breaks only
its own pool, so only its chunks run again while the other workers go on; :class:`Pool`
rebuilds the broken one. Every worker process watches the process that started it and exits
when that one is gone (killed with SIGKILL, say), so no worker outlives its study.
"""

from __future__ import annotations

import concurrent.futures as cf
import logging
import multiprocessing
import os
import re
import threading
import time
from collections.abc import Callable
from typing import Any

from ..errors import ParameterError

__all__ = ["Pool", "ProcessWorkers", "SerialExecutor", "parse_executor", "cores"]

_SPEC = re.compile(r"^(serial|local|dask-local)(?::(\d+))?$")


def cores() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


class SerialExecutor(cf.Executor):
    """Runs each task at submit, in the calling thread (a completed Future)."""

    def submit(self, fn: Callable, /, *args: Any, **kwargs: Any) -> cf.Future:
        f: cf.Future = cf.Future()
        try:
            f.set_result(fn(*args, **kwargs))
        except BaseException as exc:  # noqa: BLE001  (delivered through the future)
            if isinstance(exc, KeyboardInterrupt):
                raise
            f.set_exception(exc)
        return f


PARENT_POLL_S = 0.5  # how often a worker checks that its study's process is still there
CONNECT_TIMEOUT = "10s"  # how long a dask:// executor waits for its scheduler before giving up


def _watch_parent(parent: int) -> None:
    """Exit this worker once ``parent`` is no longer its parent (it died; the worker was
    adopted by init or a subreaper): a killed study leaves no process behind."""
    while True:
        time.sleep(PARENT_POLL_S)
        if os.getppid() != parent:
            os._exit(1)


def _init_worker(threads: int, parent: int | None = None) -> None:
    os.environ["NUMBA_NUM_THREADS"] = str(threads)
    if parent is not None:
        threading.Thread(target=_watch_parent, args=(parent,), name="quadlaw-parent-watch", daemon=True).start()


class ProcessWorkers(cf.Executor):
    """N worker processes (``spawn``), each its own one-process ``ProcessPoolExecutor``; a task
    goes to the worker with the fewest in flight. A worker that dies fails only the tasks it
    was given (``BrokenProcessPool``); :meth:`rebuild` replaces that worker alone."""

    def __init__(self, n: int, threads: int) -> None:
        self._threads = threads
        self._pools = [self._one() for _ in range(n)]
        self._busy: list[set[cf.Future]] = [set() for _ in range(n)]

    def _one(self) -> cf.ProcessPoolExecutor:
        return cf.ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn"),
                                      initializer=_init_worker, initargs=(self._threads, os.getpid()))

    def submit(self, fn: Callable, /, *args: Any, **kwargs: Any) -> cf.Future:
        i = min(range(len(self._pools)), key=lambda j: len(self._busy[j]))
        fut = self._pools[i].submit(fn, *args, **kwargs)  # BrokenProcessPool if that worker died
        self._busy[i].add(fut)
        fut.add_done_callback(self._busy[i].discard)
        return fut

    def rebuild(self) -> None:
        """Replace each worker that died (its pool refuses work); the others keep running."""
        for i, pool in enumerate(self._pools):
            if getattr(pool, "_broken", False):
                pool.shutdown(wait=False, cancel_futures=True)
                self._pools[i], self._busy[i] = self._one(), set()

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        for pool in self._pools:
            pool.shutdown(wait=False, cancel_futures=cancel_futures)
        if wait:
            for pool in self._pools:
                pool.shutdown(wait=True)


def parse_executor(spec: str) -> tuple[str, int | None, str | None]:
    """(kind, N or None, address or None) of an executor spec; ParameterError if malformed."""
    if not isinstance(spec, str):
        raise ParameterError(f"executor must be a string or an Executor, got {type(spec).__name__}")
    if spec.startswith("dask://"):
        addr = spec[len("dask://"):]
        if not re.match(r"^[\w.\-\[\]:]+:\d+$", addr):
            raise ParameterError(f"executor must be dask://HOST:PORT, got {spec!r}")
        return "dask", None, "tcp://" + addr
    m = _SPEC.match(spec)
    if not m:
        raise ParameterError(f"executor must be serial, local[:N], dask-local[:N] or dask://HOST:PORT, got {spec!r}")
    n = None if m.group(2) is None else int(m.group(2))
    if n is not None and n < 1:
        raise ParameterError(f"executor worker count must be >= 1, got {spec!r}")
    return m.group(1), n, None


class Pool:
    """An executor made from a spec (or given), with ``threads`` numba threads per task;
    ``quiet``: a cluster started here logs errors only (``-q``).

    ``rebuild()`` replaces a broken process pool; ``close()`` shuts down what it started.
    """

    def __init__(self, spec: str | cf.Executor = "local", threads: int | None = None, quiet: bool = False) -> None:
        self.spec, self.quiet = spec, quiet
        self._client = self._cluster = None
        self._own = True
        if isinstance(spec, cf.Executor):
            self.kind, self.workers, self.address = "executor", None, None
            self.executor: cf.Executor = spec
            self._own = False
            self.threads = threads
            return
        self.kind, n, self.address = parse_executor(spec)
        c = cores()
        if self.kind == "serial":
            self.workers = 1
            self.threads = threads
        elif self.kind == "dask":
            self.workers = None
            self.threads = threads or 1
        else:
            self.workers = n or c
            self.threads = threads or max(1, c // self.workers)
        self.executor = self._make()

    def _make(self) -> cf.Executor:
        if self.kind == "serial":
            return SerialExecutor()
        if self.kind == "local":
            return ProcessWorkers(self.workers, self.threads)
        try:
            from distributed import Client, LocalCluster
        except ImportError:  # pragma: no cover - optional dependency
            raise ParameterError("executor dask needs the distributed package (pip install 'dask[distributed]')") from None
        if self.kind == "dask-local":
            # no dashboard, and the scheduler's HTTP server on a free port (its default, 8787,
            # may be taken: distributed then warns); quiet: distributed logs errors only
            self._cluster = LocalCluster(n_workers=self.workers, threads_per_worker=1, processes=True,
                                         host="127.0.0.1", dashboard_address=None,
                                         scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
                                         silence_logs=logging.ERROR if self.quiet else logging.WARNING,
                                         env={"NUMBA_NUM_THREADS": str(self.threads)})
            self._client = Client(self._cluster)
        else:
            try:
                self._client = Client(self.address, timeout=CONNECT_TIMEOUT)
            except OSError as exc:
                raise ParameterError(f"executor {self.spec}: cannot reach the Dask scheduler ({exc})") from None
        return self._client.get_executor()

    def describe(self) -> str:
        if self.kind == "executor":
            return type(self.executor).__name__
        if self.kind == "serial":
            return "serial (this process)"
        if self.kind == "dask":
            return f"Dask scheduler {self.address}, {self.threads} numba thread(s) per task"
        return f"{self.kind}: {self.workers} worker process(es) x {self.threads} numba thread(s)"

    @property
    def in_flight(self) -> int:
        """Chunks submitted at once: enough to keep every worker busy, few enough that the
        parts land in order (an interruption leaves a prefix) and memory stays bounded."""
        if self.kind == "serial":
            return 1
        if self.kind in ("local", "dask-local"):
            return 2 * (self.workers or 1)
        if self._client is not None:
            try:
                return max(2, 2 * sum(self._client.nthreads().values()))
            except Exception:  # noqa: BLE001
                return 8
        return 8

    def submit(self, fn: Callable, *args: Any) -> cf.Future:
        return self.executor.submit(fn, *args)

    def rebuild(self) -> None:
        """Replace the workers that died (other executors recover by themselves)."""
        if isinstance(self.executor, ProcessWorkers):
            self.executor.rebuild()

    def close(self) -> None:
        if not self._own:
            return
        try:
            self.executor.shutdown(wait=True, cancel_futures=True)
        except TypeError:  # pragma: no cover - executors without cancel_futures
            self.executor.shutdown(wait=True)
        if self._client is not None:
            self._client.close()
        if self._cluster is not None:
            self._cluster.close()

    def __enter__(self) -> Pool:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def retryable(exc: BaseException) -> bool:
    """A failure of the worker rather than of the chunk: the chunk runs again."""
    from concurrent.futures.process import BrokenProcessPool

    if isinstance(exc, BrokenProcessPool):
        return True
    name = type(exc).__name__
    return name in ("KilledWorker", "CommClosedError", "FutureCancelledError")
