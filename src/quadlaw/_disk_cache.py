"""numba's disk cache, made to survive its faults.

numba unpickles a function's index file (``<name>.nbi``) and data files (``<name>.N.nbc``)
as it finds them: a truncated, garbage or emptied file raises ``UnpicklingError`` or
``EOFError`` from the call that loads it, and the next process meets the same file. Here
a file that cannot be read back is removed with every file of that function, one warning
line says so, and the function compiles again (writing a fresh entry): the machine code is
the same, so the results are bit-identical.

A save that fails for want of space or permission (``OSError``) turns the disk cache off
for the rest of the process, with one warning line: compiled code then lives in memory only.

Processes that share a cache directory (a study's workers, a compile worker, parallel test
runners) may compile specializations of one function at the same time. numba numbers a
function's data files by its index's length, so two processes that read the same index
could write two signatures' code to one file, and an index could then name another
signature's code: a call would run machine code compiled for other argument types. Here a
data file's name follows from its key alone (a hash), a save holds an exclusive lock on the
function's lock file while it reads and rewrites the index (POSIX ``flock``; without it only
an entry can be lost, and compiles again), the data is written before the index names it,
and a load whose code is not of the signature asked for counts as damage.
"""

from __future__ import annotations

import contextlib
import glob
import hashlib
import os
import pickle
import sys
from collections.abc import Iterator
from typing import Any

try:
    import fcntl
except ImportError:  # not POSIX: saves are not locked (a lost index entry compiles again)
    fcntl = None

from numba.core.caching import FunctionCache, IndexDataCacheFile, NullCache

_SAVING = [True]  # False once a save failed: no more disk writes in this process
# errors a damaged file raises while numba reads it back (pickle, or rebuilding the code)
DAMAGE = (pickle.UnpicklingError, EOFError, ValueError, TypeError, KeyError, AttributeError,
          IndexError, ImportError, MemoryError, OverflowError, UnicodeDecodeError, OSError)


def saving() -> bool:
    """Whether compiled code is still written to the disk cache in this process."""
    return _SAVING[0]


def _warn(msg: str) -> None:
    print(f"quadlaw: warning: {msg}", file=sys.stderr, flush=True)


class CheckedCacheFile(IndexDataCacheFile):
    """numba's index and data files, a damaged one removed instead of raised."""

    def remove_all(self) -> None:
        """Remove the index and every data file of this function."""
        base = self._index_path[: -len(".nbi")]
        for path in [self._index_path, *glob.glob(glob.escape(base) + ".*.nbc")]:
            try:
                os.unlink(path)
            except FileNotFoundError:
                pass
            except OSError as exc:
                _warn(f"cannot remove the damaged compile cache file {path} ({exc.strerror})")

    def heal(self, path: str, exc: BaseException) -> None:
        """Remove this function's files, saying once which file was damaged and how."""
        self.remove_all()
        _warn(f"damaged compile cache file {path} ({type(exc).__name__}: {exc or 'empty'}); "
              "removed, compiling again")

    def _load_index(self) -> dict:
        try:
            return super()._load_index()
        except DAMAGE as exc:
            self.heal(self._index_path, exc)
            return {}

    def _load_data(self, name: str) -> Any:
        try:
            return super()._load_data(name)
        except FileNotFoundError:
            raise  # removed while the index still names it: numba treats it as absent
        except DAMAGE as exc:
            self.heal(self._data_path(name), exc)
            return None

    def save(self, key: Any, data: Any) -> None:
        """Write data under key: the data file first (named by the key's hash), then the
        index naming it, the index read and rewritten under the function's lock."""
        if not _SAVING[0]:
            return
        with self._locked():
            overloads = self._load_index()
            data_name = overloads.get(key) or self._data_name_of(key, overloads)
            self._save_data(data_name, data)
            if overloads.get(key) != data_name:
                overloads[key] = data_name
                self._save_index(overloads)

    def _data_name_of(self, key: Any, overloads: dict) -> str:
        """A data file name that follows from key alone (so two processes saving different
        keys never share one), unless another key of this index already holds it."""
        number = int.from_bytes(hashlib.sha256(repr(key).encode()).digest()[:6], "big")
        taken = set(overloads.values())
        while self._data_name(number) in taken:
            number += 1
        return self._data_name(number)

    @contextlib.contextmanager
    def _locked(self) -> Iterator[None]:
        """An exclusive lock on ``<function>.nbi.lock`` (POSIX), for one save."""
        if fcntl is None:
            yield
            return
        fd = os.open(self._index_path + ".lock", os.O_RDWR | os.O_CREAT, 0o600)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX)
            yield
        finally:
            os.close(fd)  # closing releases the lock

    def _save_index(self, overloads: dict) -> None:
        if _SAVING[0]:
            super()._save_index(overloads)

    def _save_data(self, name: str, data: Any) -> None:
        if _SAVING[0]:
            super()._save_data(name, data)


class CheckedFunctionCache(FunctionCache):
    """numba's ``FunctionCache`` on :class:`CheckedCacheFile`; a failed save turns the disk
    cache off (one warning line per process) instead of raising."""

    def __init__(self, py_func: Any) -> None:
        super().__init__(py_func)
        cf = self._cache_file
        self._cache_file = CheckedCacheFile(cf._cache_path, cf._index_name[: -len(".nbi")], cf._source_stamp)

    def load_overload(self, sig: Any, target_context: Any) -> Any:
        try:
            cres = super().load_overload(sig, target_context)
        except DAMAGE as exc:  # data that unpickles but does not rebuild into code
            self._cache_file.heal(self._cache_file._index_path, exc)
            return None
        if cres is not None and not _same_arguments(cres, sig):
            self._cache_file.heal(self._cache_file._index_path,
                                  ValueError(f"code of {cres.signature} filed under {sig}"))
            return None
        return cres

    def save_overload(self, sig: Any, data: Any) -> None:
        if not _SAVING[0]:
            return
        try:
            super().save_overload(sig, data)
        except OSError as exc:
            _SAVING[0] = False
            _warn(f"cannot write the compile cache {self._cache_path} ({exc.strerror or exc}); "
                  "compiled code is not cached on disk for the rest of this process")


def _same_arguments(cres: Any, sig: Any) -> bool:
    """Whether a loaded compile result is of the argument types asked for."""
    from numba.core import sigutils

    args, _ = sigutils.normalize_signature(sig)
    return tuple(cres.signature.args) == tuple(args)


def function_cache(py_func: Any, cache_dir: str | None) -> Any:
    """A :class:`CheckedFunctionCache` for py_func in ``cache_dir`` (quadlaw's chosen root,
    :data:`quadlaw._jit.CACHE_DIR`), or numba's ``NullCache`` (one warning line) if the cache
    directory cannot be used now."""
    import numba

    if cache_dir is not None and numba.config.CACHE_DIR != cache_dir:
        numba.config.CACHE_DIR = cache_dir  # a reload of numba's config (NUMBA_NUM_THREADS set) reset it
    try:
        return CheckedFunctionCache(py_func)
    except (OSError, RuntimeError) as exc:  # numba's "no locator available" on an unwritable directory
        if _SAVING[0]:
            _SAVING[0] = False
            _warn(f"cannot use the compile cache ({exc}); compiled code is not cached on disk")
        return NullCache()
