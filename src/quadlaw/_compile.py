"""Say so before compiling: one line on stderr when a kernel specialization is not in the
on-disk cache and is about to be compiled, one more when it is done.

    quadlaw: compiling the simulation kernel for the cascade controllers (once per machine; cached in ~/.cache/quadlaw/numba-0.68.1-...)
    quadlaw: compiled in 7.9 s

:func:`ensure_compiled` is called with the dispatcher and the arguments of the call that is
about to be made. It computes the argument types as the dispatcher would (``numba.typeof``
for an argument), and

* returns at once if this process has already seen arguments of those types for that
  dispatcher: a warm call costs about 2 microseconds, numba's own C fingerprint of the
  argument tuple (``numba._dispatcher.compute_fingerprint``, the key of its type cache) and a
  set look-up (``numba.typeof`` of the 16 nested arguments alone would cost about 0.3 ms);
* returns if the dispatcher already holds that signature;
* otherwise probes the disk cache's index for the signature's key (the very key numba's
  ``FunctionCache.load_overload`` looks up, without loading the code): if it is there, the
  call loads it, nothing is said;
* otherwise says so, compiles that signature (``dispatcher.compile(sig)``, which also writes
  the disk cache) and says how long it took.

Any exception inside the probe, and a failed compile, is swallowed: the call that follows
then does what it would have done anyway (and raises the compile error itself). Under
``NUMBA_DISABLE_JIT=1`` the "dispatcher" is the plain function and nothing happens.

The lines go to the ``logging`` logger ``quadlaw`` at level INFO when the program has
configured logging (a handler on it or on the root logger), else straight to stderr,
prefixed ``quadlaw:``. ``QUADLAW_QUIET=1`` silences them.
"""

from __future__ import annotations

import contextlib
import logging
import os
import sys
import time
from collections.abc import Iterator, Sequence
from typing import Any

from . import _jit

LOG = logging.getLogger("quadlaw")
_READY: set[tuple[int, bytes]] = set()  # (id of a dispatcher, fingerprint of its arguments) known compiled


def say(msg: str) -> None:
    """One line through the ``quadlaw`` logger, or plain stderr if logging is not configured."""
    if os.environ.get("QUADLAW_QUIET"):
        return
    if LOG.hasHandlers():
        LOG.info(msg)
    else:
        print(f"quadlaw: {msg}", file=sys.stderr, flush=True)


def _home(path: str) -> str:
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


def will_compile(dispatcher: Any, args: Sequence[Any]) -> tuple | None:
    """The signature a call with args would compile (neither in memory nor on disk), or None."""
    sig = _signature(dispatcher, args)
    if sig is None or sig in dispatcher.overloads:
        return None
    if in_disk_cache(dispatcher, sig):
        return None
    return sig


def _fingerprint(dispatcher: Any, args: Sequence[Any]) -> tuple[int, bytes] | None:
    try:
        from numba._dispatcher import compute_fingerprint

        return id(dispatcher), compute_fingerprint(tuple(args))
    except Exception:  # a value numba cannot fingerprint: probe by types every time
        return None


def ensure_compiled(dispatcher: Any, args: Sequence[Any], what: str) -> None:
    """Compile dispatcher for args now, announced, if that needs a compile; never raises."""
    key = _fingerprint(dispatcher, args)
    if key is not None and key in _READY:
        return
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


@contextlib.contextmanager
def compiling(dispatcher: Any, args: Sequence[Any], what: str) -> Iterator[bool]:
    """Context manager form: announce around the block if the call inside will compile.

    Yields whether it will. The "compiled in" time includes whatever else the block does,
    so prefer :func:`ensure_compiled` right before the call."""
    try:
        sig = will_compile(dispatcher, args)
    except Exception:
        sig = None
    if sig is None:
        yield False
        return
    say(f"compiling {what} (once per machine; cached in {_home(_jit.CACHE_DIR)})")
    t0 = time.perf_counter()
    yield True
    say(f"compiled in {time.perf_counter() - t0:.1f} s")


def kernel_variant(dist: Any, rotors: Any, se3: Any) -> str:
    """What a specialization of the simulation kernel is, from run_batch's optional groups."""
    parts = ["the SE(3) controllers" if se3 is not None else "the cascade controllers"]
    if dist is not None:
        parts.append("with disturbances")
    if rotors is not None:
        parts.append("with the rotor plant")
    return "the simulation kernel for " + ", ".join(parts[:1]) + (" " + " and ".join(parts[1:]) if parts[1:] else "")
