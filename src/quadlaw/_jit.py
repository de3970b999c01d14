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
The root is ``$QUADLAW_CACHE_DIR`` or ``~/.cache/quadlaw``. If that is not writable (a
read-only home on a cluster node), the fallback is ``quadlaw-<user>`` in the temporary
directory, created with mode 0700. numba unpickles what it finds in its cache, so any of
these is used only if it is a directory of this user's that nobody else may write to
(followed through a symbolic link); otherwise compiled code is not cached on disk (one
warning line on stderr). A damaged cache entry, or a disk that fills up, is survived
(:mod:`quadlaw._disk_cache`).
"""

from __future__ import annotations

import errno
import hashlib
import os
import re
import stat
import sys
import tempfile
import types
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numba
from numba.core.registry import CPUDispatcher


def _source_hash() -> str:
    """Hash of every source file that holds compiled code (or the constants it inlines)."""
    h = hashlib.sha1()
    root = Path(__file__).parent
    for path in sorted(root.rglob("*.py")):
        text = path.read_bytes()
        # compiled code, or the declarations whose generated offsets and codes it inlines
        # (plant/conventions.py: the state indices the kinematics accessors read; _blend.py: an
        # intrinsic the compiled code inlines)
        if b"njit" in text or b"Layout(" in text or path.name in ("layout.py", "params.py", "conventions.py",
                                                                  "_blend.py"):
            h.update(str(path.relative_to(root)).encode())
            h.update(text)
    return h.hexdigest()[:16]


def _cache_dir() -> str:
    base = os.environ.get("QUADLAW_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache"), "quadlaw"
    )
    return os.path.join(base, f"numba-{numba.__version__}-{_source_hash()}")


def user_id() -> str:
    """This user's numeric id where the platform has one (POSIX), else the login name."""
    getuid = getattr(os, "getuid", None)
    if getuid is not None:
        return str(getuid())
    import getpass

    try:
        name = getpass.getuser()
    except Exception:  # noqa: BLE001 - no login name in the environment (Windows services)
        name = "user"
    return re.sub(r"[^A-Za-z0-9_.-]", "_", name) or "user"


def private_dir_problem(path: str) -> str | None:
    """Why ``path`` is not a private directory of this user's (None: it is one). Checks the
    owner (where the platform has user ids) and that neither group nor others may write."""
    try:
        st = os.lstat(path)
    except OSError as exc:
        return f"cannot stat it ({exc.strerror})"
    if not stat.S_ISDIR(st.st_mode):
        return "it is not a directory"
    getuid = getattr(os, "getuid", None)
    if getuid is not None and st.st_uid != getuid():
        return f"it belongs to user id {st.st_uid}, not to {getuid()}"
    if os.name == "posix" and st.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
        return f"group or others may write to it (mode {stat.S_IMODE(st.st_mode):04o})"
    return None


def fallback_cache_dir(name: str, tmp: str | None = None) -> str | None:
    """``<tmp>/quadlaw-<user>/<name>``, the parent created with mode 0700; None (with one
    warning line on stderr) if the parent exists and is not this user's private directory."""
    root = os.path.join(tmp or tempfile.gettempdir(), f"quadlaw-{user_id()}")
    try:
        os.mkdir(root, 0o700)
    except FileExistsError:
        pass
    except OSError as exc:
        print(f"quadlaw: warning: cannot create the compile cache {root} ({exc.strerror}); "
              "compiled code is not cached on disk", file=sys.stderr, flush=True)
        return None
    problem = private_dir_problem(root)
    if problem is not None:
        print(f"quadlaw: warning: not using the compile cache {root}: {problem}; "
              "compiled code is not cached on disk", file=sys.stderr, flush=True)
        return None
    path = os.path.join(root, name)
    try:
        os.makedirs(path, mode=0o700, exist_ok=True)
    except OSError as exc:
        print(f"quadlaw: warning: cannot create the compile cache {path} ({exc.strerror}); "
              "compiled code is not cached on disk", file=sys.stderr, flush=True)
        return None
    return path


def checked_cache_dir(path: str) -> str | None:
    """``path`` (created with mode 0700 where missing) if it and its parent are private
    directories of this user's, followed through symbolic links (the owner and permission
    checks of :func:`fallback_cache_dir`); None, with one warning line on stderr, if not.
    The default root (no ``QUADLAW_CACHE_DIR``), if this user's, loses group and others' write
    permission instead of being refused; an explicit directory is never changed.
    Raises OSError if it cannot be created or written (the caller falls back)."""
    explicit = bool(os.environ.get("QUADLAW_CACHE_DIR"))
    for p in (os.path.dirname(path), path):
        os.makedirs(p, mode=0o700, exist_ok=True)
        problem = private_dir_problem(os.path.realpath(p))
        if problem is not None and not explicit and _tightened(os.path.realpath(p)):
            problem = None  # the default root, ours (made under umask 002, say): made private, not refused
        if problem is not None:
            name = "QUADLAW_CACHE_DIR" if explicit else "the compile cache"
            fix = " (chmod go-w it to use it)" if "may write" in problem else ""
            print(f"quadlaw: warning: not using {name} {p}: {problem}{fix}; compiled code is not cached on disk",
                  file=sys.stderr, flush=True)
            return None
    if not os.access(path, os.W_OK):
        raise PermissionError(errno.EACCES, "not writable", path)
    return path


def _tightened(path: str) -> bool:
    """Take group and others' write permission off ``path`` if it is this user's directory;
    whether it is private now."""
    try:
        st = os.lstat(path)
        getuid = getattr(os, "getuid", None)
        if not stat.S_ISDIR(st.st_mode) or (getuid is not None and st.st_uid != getuid()):
            return False
        os.chmod(path, stat.S_IMODE(st.st_mode) & ~(stat.S_IWGRP | stat.S_IWOTH))
    except OSError:
        return False
    return private_dir_problem(path) is None


def _choose_cache_dir() -> str | None:
    path = _cache_dir()
    try:
        return checked_cache_dir(path)
    except OSError:  # e.g. a read-only home on a cluster node
        return fallback_cache_dir(os.path.basename(path))


CACHE_DIR: str | None = _choose_cache_dir()
if CACHE_DIR is not None:
    numba.config.CACHE_DIR = CACHE_DIR
CACHE = CACHE_DIR is not None
"""Whether compiled code is cached on disk (in :data:`CACHE_DIR`)."""

PRIVATE_OPTIONS = ("_nrt",)
"""numba options that are not part of its public interface: dropped if a numba release no
longer accepts them (the code is then reference counted, as plain ``njit`` is)."""


def accepts(options: dict[str, Any]) -> bool:
    """Whether this numba's CPU target accepts ``options`` (as it checks them on compiling)."""
    from numba.core.compiler import Flags
    from numba.core.cpu import CPUTargetOptions

    try:
        CPUTargetOptions.parse_as_flags(Flags(), dict(options))
    except Exception:  # noqa: BLE001 - KeyError today; any refusal means "not accepted"
        return False
    return True


class _DiskCacheOnFirstUse:
    """Stands in for a dispatcher's disk cache until the dispatcher first compiles or loads.

    ``numba.njit(cache=True)`` builds each function's cache when the module is imported (it
    locates and creates the cache directory, test-writes a file there, stats the source)
    for each of some 200 functions on ``import quadlaw``, while a warm flight loads one. The first attribute asked for builds numba's ``FunctionCache`` and
    puts it in the dispatcher's place, so the dispatcher behaves as with ``cache=True`` (with
    the damage checks of :mod:`quadlaw._disk_cache`).
    """

    def __init__(self, dispatcher: Any) -> None:
        self._dispatcher = dispatcher

    def __getattr__(self, name: str) -> Any:
        from ._disk_cache import function_cache

        real = function_cache(self._dispatcher.py_func, CACHE_DIR)
        self._dispatcher._cache = real
        return getattr(real, name)


_WRAPPERS = ("no_cpython_wrapper", "no_cfunc_wrapper")


def _python_twin(dispatcher: Any) -> Any:
    """A dispatcher of the same source with numba's CPython wrapper, for calls from Python: a
    copy of the function under another qualified name, so that its disk-cache entries (which
    do not record the wrapper options) are its own."""
    fn = dispatcher.py_func
    copy = types.FunctionType(fn.__code__, fn.__globals__, fn.__name__, fn.__defaults__, fn.__closure__)
    copy.__qualname__ = f"{fn.__qualname__}__from_python"
    copy.__kwdefaults__, copy.__doc__ = fn.__kwdefaults__, fn.__doc__
    options = {k: v for k, v in dispatcher.targetoptions.items() if k not in _WRAPPERS}
    twin = numba.jit(**options)(copy)
    if CACHE:
        twin._cache = _DiskCacheOnFirstUse(twin)
    return twin


class CompiledCallersDispatcher(CPUDispatcher):
    """A dispatcher compiled without numba's CPython wrapper (the code that unboxes Python
    arguments and boxes the result), which compiled callers never run: about a sixth less
    CPU time for a first compile. A call from Python, which would crash the interpreter on
    such code, goes to a twin compiled with the wrapper on the first such call
    (:func:`_python_twin`; tests and checks call law values, jets and maps this way)."""

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        twin = self.__dict__.get("_twin")
        if twin is None:
            twin = self._twin = _python_twin(self)
        return twin(*args, **kwargs)


def decorator(**options: Any) -> Callable[[Callable], Any]:
    """``numba.njit(cache=CACHE, nogil=True, error_model="numpy", **options)``, without the
    private options of :data:`PRIVATE_OPTIONS` if this numba refuses them; the on-disk cache
    (when there is one) is built on the function's first compile or load, not at decoration.
    With ``no_cpython_wrapper=True``, a call from Python goes to a twin that has the wrapper
    (:class:`CompiledCallersDispatcher`). ``forceinline`` is always set (False unless given):
    numba lets a function that does not set it inherit the value of the caller it first
    compiles under, so a callee of an :data:`njit_hot` function would be inlined or not
    depending on which caller compiled first."""
    options = {"nogil": True, "error_model": "numpy", "forceinline": False, **options}
    if not accepts(options):
        options = {k: v for k, v in options.items() if k not in PRIVATE_OPTIONS}
    plain = numba.njit(**options)
    callers_only = options.get("no_cpython_wrapper", False)

    def decorate(fn: Callable) -> Any:
        if callers_only and not numba.config.DISABLE_JIT:
            dispatcher = CompiledCallersDispatcher(py_func=fn, locals={}, targetoptions=dict(options, nopython=True))
        else:
            dispatcher = plain(fn)
        if CACHE and hasattr(dispatcher, "enable_caching"):  # not under NUMBA_DISABLE_JIT
            dispatcher._cache = _DiskCacheOnFirstUse(dispatcher)
        return dispatcher

    return decorate


njit = decorator()
"""Decorator: compile one function in nopython mode, cached on disk (public functions that
Python calls)."""

njit_inline = decorator(inline="always")
"""Decorator: like :func:`njit`, inlined into its callers at numba IR level (hot, small code)."""

njit_borrow = decorator(_nrt=False, no_cpython_wrapper=True, no_cfunc_wrapper=True)
"""Decorator: compiled code's building block, for a function that allocates no array. It is
compiled without reference counting (numba's ``_nrt=False``): its array arguments are
borrowed from the caller instead of being counted in on entry and out on exit, two atomic
operations per array argument per call. The hot path (model, controller, actuators,
disturbances, checks) is built from such functions; only the loop that allocates its
scratch arrays counts references. Allocating inside one is a compile-time typing error, not
a silent leak. numba builds neither a CPython nor a C wrapper for it (compiled callers run
neither): a call from Python goes to a twin with the wrapper, compiled on the first such
call. No change to the machine code compiled callers run."""

njit_hot = decorator(_nrt=False, no_cpython_wrapper=True, no_cfunc_wrapper=True, forceinline=True)
"""Decorator: like :func:`njit_borrow`, and inlined by LLVM into every compiled caller (numba's
``forceinline``: LLVM's ``alwaysinline``), for the scalar step's functions whose calls cost
more than their bodies: numba's calling convention passes an array as seven scalars and a
status code, and LLVM leaves calls of large bodies as calls. Cheaper to compile than
numba's own inlining (:data:`njit_inline`, which types the body again at every call site);
the machine code of scalar code only: the vector kernel's lanes keep their own functions
(an inlined body there no longer vectorized, docs/simulator.md)."""

njit_callee = decorator(no_cpython_wrapper=True, no_cfunc_wrapper=True)
"""Decorator: like :func:`njit_borrow`, reference counted (it may allocate)."""

njit_shared = decorator(_nrt=False)
"""Decorator: like :func:`njit_borrow`, with both wrappers, for a function that compiled code
and Python both call (the actuators' mixer and allocation)."""

njit_entry = decorator(_nrt=False, no_cfunc_wrapper=True)
"""Decorator: like :func:`njit_borrow`, for a function only Python calls (the simulation
kernel): the CPython wrapper and no C wrapper."""

njit_pointer = decorator(_nrt=False, no_cpython_wrapper=True)
"""Decorator: like :func:`njit_borrow`, for a function compiled code calls through a function
pointer (a controller step's entry): the C wrapper, which is what the pointer points to."""


_REGISTRIES_READY = False
_OPTION_DEFAULTS: dict[type, dict[str, Any]] = {}


def _option_values(self: Any) -> dict[str, Any]:
    """numba's ``TargetConfig.values()`` (every option by name: its set value, else its
    default), read from the instance's dict and the class's defaults in one pass."""
    cls = type(self)
    defaults = _OPTION_DEFAULTS.get(cls)
    if defaults is None:
        defaults = _OPTION_DEFAULTS[cls] = {name: option.default for name, option in cls.options.items()}
    get = self._values.get
    return {name: get(name, default) for name, default in defaults.items()}


def faster_option_values() -> bool:
    """Put :func:`_option_values` in the place of numba's ``TargetConfig.values`` if it gives
    the same answer; returns whether it did.

    numba's overload-template cache keys every lookup by the compile flags, whose hash and
    equality call ``values()``, which reads some 25 options through properties: typing one
    ``a[i]`` tries about seven overload templates twice, so a first flight calls it about
    60 000 times."""
    try:
        from numba.core import targetconfig
        from numba.core.compiler import Flags
    except ImportError:
        return False
    cls = targetconfig.TargetConfig
    if cls.values is _option_values:
        return True
    probe = Flags()
    probe.nrt = True
    probe.error_model = "numpy"
    try:
        same = _option_values(probe) == cls.values(probe) and list(_option_values(probe)) == list(cls.values(probe))
    except Exception:  # noqa: BLE001 - another layout of numba's options: leave it as it is
        return False
    if same:
        cls.values = _option_values
    return same


STAND_INS_TESTED = ((0, 68),)
"""numba releases (major, minor) whose compiler the stand-ins below were checked against
(``tests/test_compile_stand_ins.py``, the same machine code by ``benchmarks/compiled_diff.py``);
on another release numba compiles as it ships."""


def stand_ins_wanted(version: str | None = None, environ: dict | None = None) -> bool:
    """Whether :func:`load_registries` installs the compiler's stand-ins: numba's release is one
    of :data:`STAND_INS_TESTED` and ``QUADLAW_NUMBA_STAND_INS`` is not ``0`` (the switch to
    compile as numba ships, e.g. to tell a numba fault from one of the stand-ins)."""
    environ = os.environ if environ is None else environ
    if environ.get("QUADLAW_NUMBA_STAND_INS", "1").strip() == "0":
        return False
    parts = (numba.__version__ if version is None else version).split(".")
    try:
        release = (int(parts[0]), int(parts[1]))
    except (IndexError, ValueError):
        return False
    return release in STAND_INS_TESTED


def _stand_in(owner: Any, name: str, marker: str, make: Any) -> bool:
    """Put ``make(original)`` in the place of ``owner.name`` (a function of the class itself),
    marked with ``marker`` and its ``__wrapped__`` the original; returns whether a stand-in is
    in place (False: numba has no such function, and is left as it ships). Idempotent."""
    original = owner.__dict__.get(name) if owner is not None else None
    if original is None:
        return False
    if getattr(original, marker, False):
        return True
    replacement = make(original)
    setattr(replacement, marker, True)
    replacement.__wrapped__ = original
    setattr(owner, name, replacement)
    return True


_UNTYPED_IR: dict[tuple, Any] = {}


def _flag_values(flags: Any) -> tuple:
    return tuple(sorted((k, repr(v)) for k, v in flags.values().items()))


def cached_inline_ir() -> bool:
    """Put a cache in front of numba's ``InlineWorker.run_untyped_passes``; returns whether it
    is in place.

    numba inlines an ``inline="always"`` function (:data:`njit_inline`) by running the whole
    untyped pipeline on its bytecode at every call site, and again for every inlined function
    inside it: the same IR, rebuilt once per site and per level of nesting. The pipeline's
    input is the function, the contexts, the caller's locals and flags, and the call site
    never enters it (the arguments it types with are a placeholder). The cache keys on all
    of these and hands out the IR numba built for the first site; ``inline_ir`` copies the IR
    it is given before it changes anything, so each site still gets its own. As in numba's
    disk cache, the module globals an inlined function reads are taken once (here, once per
    process: a global rebound later is not seen by a later compile)."""
    try:
        from numba.core import inline_closurecall
    except ImportError:
        return False
    worker = getattr(inline_closurecall, "InlineWorker", None)
    return _stand_in(worker, "run_untyped_passes", "_quadlaw_cached", _cached_untyped_passes)


def _cached_untyped_passes(original: Any) -> Any:
    """``InlineWorker.run_untyped_passes`` behind the cache of :func:`cached_inline_ir`."""

    def run_untyped_passes(self: Any, func: Any, enable_ssa: bool = False) -> Any:
        self.flags.enable_ssa = enable_ssa  # as numba's pipeline sets it on the caller's flags
        try:
            # the target context is a per-compile copy of one context, its options from the flags
            key = (func, enable_ssa, id(self.typingctx), type(self.targetctx), id(self.targetctx.codegen()),
                   type(self.pipeline), tuple(sorted((k, repr(v)) for k, v in (self.locals or {}).items())),
                   _flag_values(self.flags))
            hash(key)
        except Exception:  # noqa: BLE001 - something numba cannot key: build it as numba does
            return original(self, func, enable_ssa)
        found = _UNTYPED_IR.get(key)
        if found is None:
            found = _UNTYPED_IR[key] = original(self, func, enable_ssa)
        return found

    return run_untyped_passes


def plain_error_markup() -> bool:
    """Put a plain string concatenation in the place of numba's ``HighlightColorScheme._markup``
    if it gives the same text; returns whether it did.

    numba formats the message of every overload it tries and rejects while typing (tens of
    thousands on a first flight), and with colorama installed each piece of a message is
    marked up inside colorama's ``init()``/``deinit()``, which wraps and unwraps the process's
    standard streams each time. The text is the style codes, the message and the reset code
    whatever the streams are, so the stand-in builds it without touching them."""
    try:
        from numba.core import errors
    except ImportError:
        return False
    scheme = getattr(errors, "HighlightColorScheme", None)
    style = getattr(errors, "Style", None)
    original = getattr(scheme, "_markup", None)
    if original is None or style is None:
        return False  # colorama absent: numba's messages are plain already
    if getattr(original, "_quadlaw_plain", False):
        return True
    reset = style.RESET_ALL

    def _markup(self: Any, msg: str, color: str | None = None, style: str | None = style.BRIGHT) -> str:
        return f"{color or ''}{style or ''}{msg}{reset}"

    _markup._quadlaw_plain = True  # type: ignore[attr-defined]
    _markup.__wrapped__ = original  # type: ignore[attr-defined]
    probe = scheme(errors.themes["dark_bg"])
    try:
        same = all(_markup(probe, "a [b] \u00e9", *c) == original(probe, "a [b] \u00e9", *c)
                   for c in ((), (probe._errmsg,), (None, None), (probe._code, "")))
    except Exception:  # noqa: BLE001 - another signature: leave it as it is
        return False
    if same:
        scheme._markup = _markup
    return same


def shared_source_locations() -> bool:
    """Let ``copy.deepcopy`` share numba's source locations (``numba.core.ir.Loc``) instead of
    copying them; returns whether it does.

    numba copies a function's IR block by block at each site it inlines it (twice), and every
    statement holds a location. A location is its file, line and column, which nothing
    changes after it is made, and a cache of its file's lines (filled when an error message
    quotes the source, as typing does for each overload it rejects), which the copy walks line
    by line. Sharing one leaves every copy's values as they were."""
    try:
        from numba.core import ir
    except ImportError:
        return False
    loc = getattr(ir, "Loc", None)
    if loc is None:
        return False
    current = loc.__dict__.get("__deepcopy__")
    if current is not None:
        return getattr(current, "_quadlaw_shared", False)

    def __deepcopy__(self: Any, memo: dict) -> Any:
        return self

    __deepcopy__._quadlaw_shared = True  # type: ignore[attr-defined]
    loc.__deepcopy__ = __deepcopy__
    return True


def scalar_operators_skip_ufuncs() -> bool:
    """Let numba's NumPy template for a binary operator refuse scalar operands before it
    resolves a ufunc loop for them; returns whether it does.

    numba types ``a + b`` on two floats by trying its NumPy operator template first, which
    matches the operands against the ufunc's loops and only then returns None because no
    operand is an array (``NumpyRulesArrayOperator.generic``): every scalar operation of a
    first flight pays a ufunc resolution. Its unary and in-place siblings refuse non-array
    operands first; this does the same for the binary one, so the answer (None, then the
    scalar templates) is the one numba reaches anyway."""
    try:
        from numba.core import types as nbtypes
        from numba.core.typing import npydecl
    except ImportError:
        return False
    array = nbtypes.ArrayCompatible

    def make(original: Any) -> Any:
        def generic(self: Any, args: tuple, kws: dict) -> Any:
            if not any(isinstance(a, array) for a in args):
                return None  # what the template returns for operands none of which is an array
            return original(self, args, kws)

        return generic

    return _stand_in(getattr(npydecl, "NumpyRulesArrayOperator", None), "generic", "_quadlaw_scalars", make)


_CALL_TYPES: dict[tuple, tuple[Any, Any]] = {}


def memoized_call_types() -> bool:
    """Remember what numba's function types resolve a call to; returns whether they do.

    numba types each ``a + b``, ``w[i]`` or ``math.sqrt(x)`` of a function by trying the
    operation's templates in turn (``BaseFunction.get_call_type``), formatting a message for
    each one that does not match, at every site: a first flight resolves the same few
    operations on the same argument types some ten thousand times. The first resolution of
    (function type, argument types, keyword types, target) is kept, signature and
    implementation key, and a later one returns it after recording the key as numba's own
    loop does; a resolution that fails is not kept (it raises, as before)."""
    try:
        from numba.core.target_extension import get_local_target
        from numba.core.types import functions
    except ImportError:
        return False
    return _stand_in(getattr(functions, "BaseFunction", None), "get_call_type", "_quadlaw_memo",
                     lambda original: _memoized_get_call_type(original, get_local_target))


def _memoized_get_call_type(original: Any, get_local_target: Any) -> Any:
    """``BaseFunction.get_call_type`` behind the memo of :func:`memoized_call_types`."""

    def get_call_type(self: Any, context: Any, args: tuple, kws: dict) -> Any:
        try:
            key = (self, context, get_local_target(context), tuple(args), tuple(sorted(kws.items())))
            found = _CALL_TYPES.get(key)
        except Exception:  # noqa: BLE001 - an argument numba cannot hash: resolve it as numba does
            return original(self, context, args, kws)
        if found is not None:
            sig, impl = found
            self._impl_keys[sig.args] = impl
            return sig
        sig = original(self, context, args, kws)
        if sig is not None:
            _CALL_TYPES[key] = (sig, self._impl_keys[sig.args])
        return sig

    return get_call_type


_COLLECTOR_PAUSE: list[Any] = []  # the listener, once registered


def collector_paused_while_compiling() -> bool:
    """Pause Python's cyclic garbage collector while numba compiles (from the outermost
    compile's start to its end, numba's ``numba:compile`` event, which a load from the disk
    cache does not raise); returns whether it is arranged.

    A compile builds and drops millions of small objects (IR, types, copies of inlined
    functions), so the collector runs over and over, and its full collections walk every
    object of the process: about a fifth of a first flight's compile (docs/simulator.md). The
    cycles a compile leaves are collected as usual after it, so a compile's peak memory grows
    by its garbage (about 60 MB for a first vector batch). A collector the program has turned
    off stays off."""
    if _COLLECTOR_PAUSE:
        return True
    try:
        from numba.core import event
    except ImportError:
        return False
    import gc

    class Pause(event.Listener):
        depth = 0
        resume = False

        def on_start(self, ev: Any) -> None:
            if self.depth == 0:
                self.resume = gc.isenabled()
                gc.disable()
            self.depth += 1

        def on_end(self, ev: Any) -> None:
            self.depth -= 1
            if self.depth == 0 and self.resume:
                gc.enable()

    listener = Pause()
    event.register("numba:compile", listener)
    _COLLECTOR_PAUSE.append(listener)
    return True


def _blas_known() -> None:
    """Stands in for numba's BLAS probe while its registries load (see :func:`load_registries`):
    scipy is a dependency of quadlaw, so the answer is known without importing scipy.linalg."""
    import importlib.util

    if importlib.util.find_spec("scipy") is None:
        raise ImportError("scipy is not installed")


def load_registries() -> None:
    """Load numba's typing and lowering registries (what its first compile or cache load of a
    process does anyway), without importing ``scipy.linalg`` on the way.

    numba's array-math module imports ``scipy.linalg.cython_blas`` when it is first imported,
    only to learn whether ``np.dot`` may call BLAS (``numba.np.arraymath._HAVE_BLAS``): a
    large share of a warm start (``scipy.linalg`` pulls in ``numpy.f2py``; docs/architecture.md),
    for a flight that calls no BLAS. The probe is answered from the installed packages instead; numba's own check
    (``ensure_blas``, with its integer-width guard) still runs wherever it compiles a BLAS or
    LAPACK call. Idempotent; does nothing if numba has loaded them already or is disabled."""
    global _REGISTRIES_READY
    if _REGISTRIES_READY:
        return
    _REGISTRIES_READY = True
    if numba.config.DISABLE_JIT:
        return
    faster_option_values()
    if stand_ins_wanted():
        cached_inline_ir()
        plain_error_markup()
        shared_source_locations()
        scalar_operators_skip_ufuncs()
        memoized_call_types()
        collector_paused_while_compiling()
    if "numba.np.arraymath" in sys.modules:
        return
    try:
        from numba.np import linalg
    except ImportError:  # a numba without this layout: let it load as it does
        return
    probe = getattr(linalg, "ensure_blas", None)
    if probe is None:
        return
    linalg.ensure_blas = _blas_known
    try:
        import importlib

        arraymath = importlib.import_module("numba.np.arraymath")  # runs its probe with the stand-in
        if getattr(arraymath, "ensure_blas", None) is _blas_known:  # its own name for the probe
            arraymath.ensure_blas = probe
    except Exception:  # noqa: BLE001 - numba imports it again on its first compile, as usual
        pass
    finally:
        linalg.ensure_blas = probe


_ANSI = re.compile(r"\x1b\[[0-9;]*m")


def typing_line(error: BaseException) -> str:
    """The line of a numba compile error that says what is wrong (its first lines are the
    pipeline's name; ANSI colours stripped)."""
    lines = [ln.strip() for ln in _ANSI.sub("", str(error)).splitlines()]
    for ln in lines:
        if ln and not ln.startswith(("Failed in ", "During:", "File ", "^")) and "pipeline" not in ln:
            return ln
    return lines[0] if lines else type(error).__name__
