"""The one place that configures numba.

Every compiled function of quadlaw is decorated with :func:`njit` (cached on disk, as with
``cache=True``, so a second process loads machine code from disk instead of compiling).
With the environment variable
``NUMBA_DISABLE_JIT=1`` the same source runs as plain Python, which the test-suite uses to
check that the compiled path computes what the source says.

numba invalidates a cached function only when its own file changes, not when a function it
calls (in another file) does. So the cache lives in a directory named after a hash of every
source file that holds compiled code: any edit there, or another installed version, gets a
fresh cache.
The root is ``$QUADLAW_CACHE_DIR`` or ``~/.cache/quadlaw`` (a temporary directory if that is
not writable).
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numba


def _source_hash() -> str:
    """Hash of every source file that holds compiled code (or the constants it inlines)."""
    h = hashlib.sha1()
    root = Path(__file__).parent
    for path in sorted(root.rglob("*.py")):
        text = path.read_bytes()
        # compiled code, or the declarations whose generated offsets and codes it inlines
        if b"njit" in text or b"Layout(" in text or path.name in ("layout.py", "params.py"):
            h.update(str(path.relative_to(root)).encode())
            h.update(text)
    return h.hexdigest()[:16]


def _cache_dir() -> str:
    base = os.environ.get("QUADLAW_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache"), "quadlaw"
    )
    return os.path.join(base, f"numba-{numba.__version__}-{_source_hash()}")


def _writable(path: str) -> bool:
    try:
        os.makedirs(path, exist_ok=True)
    except OSError:
        return False
    return os.access(path, os.W_OK)


CACHE_DIR = _cache_dir()
if not _writable(CACHE_DIR):  # e.g. a read-only home on a cluster node
    import tempfile

    CACHE_DIR = os.path.join(tempfile.gettempdir(), f"quadlaw-{os.getuid()}", os.path.basename(CACHE_DIR))
numba.config.CACHE_DIR = CACHE_DIR

class _DiskCacheOnFirstUse:
    """Stands in for a dispatcher's disk cache until the dispatcher first compiles or loads.

    ``numba.njit(cache=True)`` builds each function's cache when the module is imported (it
    locates and creates the cache directory, test-writes a file there, stats the source):
    about 0.25 ms per function, for some 200 functions on ``import quadlaw``, while a warm
    flight loads one. The first attribute asked for builds numba's own ``FunctionCache`` and
    puts it in the dispatcher's place, so the dispatcher behaves as with ``cache=True``.
    """

    def __init__(self, dispatcher: Any) -> None:
        self._dispatcher = dispatcher

    def __getattr__(self, name: str) -> Any:
        from numba.core.caching import FunctionCache

        real = FunctionCache(self._dispatcher.py_func)
        self._dispatcher._cache = real
        return getattr(real, name)


def _cached(**options: Any) -> Callable[[Callable], Any]:
    """numba.njit(**options) with the on-disk cache built on first use (as ``cache=True``)."""
    plain = numba.njit(**options)

    def decorate(fn: Callable) -> Any:
        dispatcher = plain(fn)
        if hasattr(dispatcher, "enable_caching"):  # not under NUMBA_DISABLE_JIT
            dispatcher._cache = _DiskCacheOnFirstUse(dispatcher)
        return dispatcher

    return decorate


njit = _cached(nogil=True, error_model="numpy")
"""Decorator: compile one function in nopython mode, cached on disk."""

njit_inline = _cached(nogil=True, error_model="numpy", inline="always")
"""Decorator: like :func:`njit`, inlined into its callers at numba IR level (hot, small code)."""

njit_borrow = _cached(nogil=True, error_model="numpy", _nrt=False)
"""Decorator: like :func:`njit`, for a function that allocates no array. It is compiled without
reference counting (numba's ``_nrt=False``): its array arguments are borrowed from the caller
instead of being counted in on entry and out on exit, two atomic operations per array
argument per call. The hot path (model, controller, actuators, disturbances, checks) is built
from such functions; only the loop that allocates its scratch arrays counts references.
Allocating inside one is a compile-time typing error, not a silent leak."""

njit_internal = _cached(
    nogil=True, error_model="numpy", _nrt=False, no_cpython_wrapper=True, no_cfunc_wrapper=True
)
"""Decorator: like :func:`njit_borrow`, for a function that only compiled code calls. numba
builds no CPython wrapper (the code that unboxes Python arguments and boxes the result) and
no C wrapper for it: about 16 % less CPU time for a first compile of a flight, no change to
the machine code its callers run. Calling such a function from Python crashes the
interpreter, so ``tests/test_jit.py`` checks that no Python code calls one."""

njit_callee = _cached(nogil=True, error_model="numpy", no_cpython_wrapper=True, no_cfunc_wrapper=True)
"""Decorator: like :func:`njit` (reference counted, may allocate), for a function that only
compiled code calls: no CPython or C wrapper, as for :func:`njit_internal`."""
