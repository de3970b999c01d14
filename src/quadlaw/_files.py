"""Files a reader never sees half-written, and output directories exchanged whole.

One writer for every output of quadlaw (:func:`atomic_path`, :func:`atomic_write`,
:func:`write_bytes_atomic`, :func:`write_text_atomic`): the data go to a temporary file in the
destination's directory, are flushed to disk (``fsync``), and the temporary is renamed over
the destination with :func:`os.replace` (atomic on POSIX and Windows within one directory).
The file gets the mode ``open()`` would give it (0666 less the umask). On any failure, Ctrl-C
included, the old file stays as it was and the temporary is removed.

:class:`OutputDir` builds a whole output directory ``DIR`` in ``DIR.partial-<id>`` beside it
and, once complete, exchanges the two by renames: ``DIR -> DIR.old-<id>``, the partial ->
``DIR``, then the old one is removed. Each complete ``DIR`` holds a manifest,
``.quadlaw-manifest.json``, of the files quadlaw wrote there (size and SHA-256). Only those
files are ever deleted. A ``DIR`` that holds anything else (files of the user's, or an
output of an earlier version, which has no manifest) is not refused and not exchanged: the new
files are moved into it one by one (each rename atomic), over the old files of the same name,
and everything else in it is kept (no manifest is written there).
What a killed run leaves (``DIR.partial-*``, ``DIR.old-*``, temporary files of dead
processes) is recovered at the next start: the old complete ``DIR`` is put back if it had
been moved away, and the rest is removed.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import re
import secrets
import shutil
import signal
import stat
import threading
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from .errors import QuadlawError

__all__ = [
    "MANIFEST",
    "OutputDir",
    "OutputError",
    "atomic_path",
    "atomic_write",
    "check_out_dir",
    "check_out_file",
    "read_manifest",
    "remove_stale_temporaries",
    "write_bytes_atomic",
    "write_text_atomic",
]

MANIFEST = ".quadlaw-manifest.json"
MANIFEST_FORMAT = "quadlaw.manifest/1"
TMP_MARK = ".quadlaw-tmp-"
# .<stem>.quadlaw-tmp-<pid>-<hex><suffix>: the suffix is kept, as some writers go by it
_TMP_RE = re.compile(r"^\..*\.quadlaw-tmp-(\d+)-[0-9a-f]+(\.[^.]*)?$")
_ACTIVE: set[str] = set()  # ids of this process's output directories under construction


class OutputError(QuadlawError):
    """An output path that cannot be used (names the path, the rule and what was found)."""


# -- one file ------------------------------------------------------------------------------------
def _token() -> str:
    return f"{os.getpid()}-{secrets.token_hex(4)}"


def temporary_name(path: Path) -> Path:
    """A fresh temporary name next to ``path``, with its suffix (``.fig.quadlaw-tmp-<id>.png``)."""
    return path.parent / f".{path.stem}{TMP_MARK}{_token()}{path.suffix}"


def _fsync_dir(directory: Path) -> None:
    """Make a rename in ``directory`` durable (POSIX; Windows cannot open a directory)."""
    if os.name != "posix":
        return
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _fsync_file(path: Path, mode: int) -> None:
    fd = os.open(path, os.O_RDONLY if os.name == "posix" else os.O_RDWR)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
    if stat.S_IMODE(os.stat(path).st_mode) != mode:  # a writer that made its own file (0600)
        os.chmod(path, mode)


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; when the block ends without error, the
    temporary is flushed to disk and replaces ``path``. The parent directory is created if
    needed. Example::

        with atomic_path("out/fig.png") as tmp:
            fig.savefig(tmp, format="png")
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = temporary_name(path)
    # mode 0666 less the umask, as open() gives (mkstemp's 0600 would hide a report from others)
    os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
    try:
        mode = stat.S_IMODE(os.stat(tmp).st_mode)
        yield tmp
        _fsync_file(tmp, mode)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.remove(tmp)
        raise
    _fsync_dir(path.parent)


def atomic_write(path: str | os.PathLike, write: Callable[[str], Any]) -> Path:
    """Write ``path`` by calling ``write(tmp)`` on a temporary file (see :func:`atomic_path`);
    returns the path."""
    with atomic_path(path) as tmp:
        write(str(tmp))
    return Path(path)


def write_bytes_atomic(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically; returns the path."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
    return Path(path)


def write_text_atomic(path: str | os.PathLike, text: str, encoding: str = "utf-8") -> Path:
    """Write ``text`` to ``path`` atomically (UTF-8, ``\\n`` line ends); returns the path."""
    return write_bytes_atomic(path, text.encode(encoding))


# -- processes -----------------------------------------------------------------------------------
def _pid_alive(pid: int) -> bool:
    """Whether process ``pid`` may still be running (and writing)."""
    if pid == os.getpid():
        return False  # this process's own leftovers: _ACTIVE says which are still in use
    if os.name != "posix":  # os.kill(pid, 0) would terminate it on Windows
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    except OSError:
        return False
    return True


def _owner_alive(ident: str) -> bool:
    if ident in _ACTIVE:
        return True
    pid = ident.split("-", 1)[0]
    return pid.isdigit() and _pid_alive(int(pid))


def remove_stale_temporaries(directory: str | os.PathLike, recursive: bool = True) -> list[Path]:
    """Remove the temporary files of :func:`atomic_path` left in ``directory`` (and below it,
    if ``recursive``) by processes that no longer run; returns what was removed."""
    removed: list[Path] = []
    directory = Path(directory)
    if not directory.is_dir():
        return removed
    for root, dirs, files in os.walk(directory):
        if not recursive:
            dirs.clear()
        for name in files:
            m = _TMP_RE.match(name)
            if m and not _pid_alive(int(m.group(1))):
                p = Path(root) / name
                with contextlib.suppress(FileNotFoundError):
                    p.unlink()
                    removed.append(p)
    return removed


# -- checks before any work ----------------------------------------------------------------------
def _nearest_existing(path: Path) -> Path:
    p = path
    while not os.path.lexists(p) and p != p.parent:
        p = p.parent
    return p


def _check_creatable(option: str, shown: str, path: Path) -> None:
    """``path`` (absent) can be made: its nearest existing ancestor is a writable directory."""
    base = _nearest_existing(path.parent)
    if not base.is_dir():
        raise OutputError(f"{option} {shown}: cannot be created, {base} is not a directory")
    if not os.access(base, os.W_OK | os.X_OK):
        raise OutputError(f"{option} {shown}: cannot be created, {base} is not writable")


def check_out_file(path: str | os.PathLike, option: str = "--out") -> Path:
    """Check that an output file can be written, before any work: it is not a directory, and
    it or its nearest existing ancestor is writable."""
    shown, path = os.fspath(path), Path(path)
    if path.is_dir():
        raise OutputError(f"{option} {shown}: is a directory, expected a file")
    if path.exists():
        if not os.access(path.parent, os.W_OK | os.X_OK):
            raise OutputError(f"{option} {shown}: its directory {path.parent} is not writable")
        return path
    _check_creatable(option, shown, path)
    return path


def check_out_dir(path: str | os.PathLike, option: str = "--out", sibling: bool = False) -> Path:
    """Check that an output directory can be used, before any work: it is not an existing
    file, and it is a writable directory or can be created. ``sibling``: the directory is
    exchanged whole (:class:`OutputDir`), so its parent must be writable too."""
    shown, path = os.fspath(path), Path(path)
    if os.path.lexists(path) and not path.is_dir():
        raise OutputError(f"{option} {shown}: exists and is not a directory")
    if path.is_dir():
        if not os.access(path, os.W_OK | os.X_OK):
            raise OutputError(f"{option} {shown}: is not writable")
        parent = path.resolve().parent
        if sibling and not os.access(parent, os.W_OK | os.X_OK):
            raise OutputError(f"{option} {shown}: its parent {parent} is not writable (the new output is "
                              f"built beside it and renamed into place)")
        return path
    _check_creatable(option, shown, path)
    return path


# -- manifests -----------------------------------------------------------------------------------
def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _files_under(directory: Path) -> list[str]:
    """Every file under ``directory`` (POSIX relative paths, sorted), the manifest aside."""
    out = []
    for root, _dirs, files in os.walk(directory):
        for name in files:
            rel = (Path(root) / name).relative_to(directory).as_posix()
            if rel != MANIFEST:
                out.append(rel)
    return sorted(out)


def read_manifest(directory: str | os.PathLike) -> dict[str, Any] | None:
    """The manifest of a complete output directory, or None (none, or not one of ours)."""
    path = Path(directory) / MANIFEST
    try:
        meta = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(meta, dict) or meta.get("format") != MANIFEST_FORMAT or not isinstance(meta.get("files"), dict):
        return None
    return meta


def _foreign_files(directory: Path) -> list[str]:
    """Files in ``directory`` that its manifest does not list; without a manifest, every entry
    at its top (not walked: it may be any directory). Temporary files of :func:`atomic_path`
    are not counted."""
    meta = read_manifest(directory)
    if meta is None:
        return sorted(p.name for p in directory.iterdir() if not _TMP_RE.match(p.name))
    return [f for f in _files_under(directory) if f not in meta["files"] and not _TMP_RE.match(Path(f).name)]


def _remove_written(directory: Path) -> bool:
    """Delete the files the manifest of ``directory`` lists, then the manifest, then the
    directories left empty; True if ``directory`` itself is gone (nothing foreign was in it)."""
    meta = read_manifest(directory)
    for rel in (meta or {}).get("files", {}):
        with contextlib.suppress(FileNotFoundError, IsADirectoryError, NotADirectoryError):
            (directory / rel).unlink()
    remove_stale_temporaries(directory)
    if meta is not None:
        with contextlib.suppress(FileNotFoundError):
            (directory / MANIFEST).unlink()  # last: until here a restart can still read the list
    for root, _dirs, _files in sorted(os.walk(directory), key=lambda t: -len(t[0])):
        with contextlib.suppress(OSError):
            os.rmdir(root)
    return not os.path.lexists(directory)


# -- whole directories ---------------------------------------------------------------------------
@contextlib.contextmanager
def _sigint_deferred() -> Iterator[list[Any]]:
    """Hold Ctrl-C back for the renames of an exchange and the removal of the old directory
    (main thread only); yields the list of signals caught meanwhile, for the caller to raise."""
    caught: list[Any] = []
    if threading.current_thread() is not threading.main_thread():
        yield caught
        return
    old = signal.signal(signal.SIGINT, lambda *a: caught.append(a))
    try:
        yield caught
    finally:
        signal.signal(signal.SIGINT, old)


class OutputDir:
    """An output directory built beside itself and exchanged whole (see the module docstring).

    ``command`` is recorded in the manifest. Use :meth:`building` (a context manager), or
    :meth:`start`, :meth:`commit` and :meth:`abort`. ``notes`` collects lines worth telling
    the user (what was recovered, an old directory kept because of foreign files).
    """

    def __init__(self, path: str | os.PathLike, command: str, option: str = "--out") -> None:
        shown = os.fspath(path)
        path = Path(path)
        if path.is_symlink():
            path = path.resolve()  # exchange the directory, not the link
        self.path, self.command, self.option, self.shown = Path(os.path.abspath(path)), command, option, shown
        self.ident = _token()
        self.partial = self.path.parent / f"{self.path.name}.partial-{self.ident}"
        self.old = self.path.parent / f"{self.path.name}.old-{self.ident}"
        self.notes: list[str] = []
        self.in_place = False  # DIR holds foreign files: move the outputs in one by one

    # leftovers of killed runs
    def _leftovers(self, kind: str) -> list[tuple[Path, str]]:
        prefix = f"{self.path.name}.{kind}-"
        if not self.path.parent.is_dir():
            return []
        out = []
        for p in self.path.parent.iterdir():
            ident = p.name[len(prefix):]
            if p.name.startswith(prefix) and re.fullmatch(r"\d+-[0-9a-f]+", ident) and p.is_dir():
                out.append((p, ident))
        return sorted(out)

    def recover(self) -> None:
        """Put back or remove what killed runs left: an old complete directory moved aside is
        restored when ``DIR`` is missing, removed otherwise; partial ones are removed."""
        for old, ident in self._leftovers("old"):
            if _owner_alive(ident):
                continue
            if not os.path.lexists(self.path):
                os.rename(old, self.path)
                self.notes.append(f"restored {self.shown} from {old.name} (left by an interrupted run)")
            elif not _remove_written(old):
                self.notes.append(f"kept {old}: it holds files quadlaw did not write")
        for partial, ident in self._leftovers("partial"):
            if not _owner_alive(ident):
                shutil.rmtree(partial, ignore_errors=True)  # our own scratch, never a user's directory
                self.notes.append(f"removed {partial.name} (left by an interrupted run)")
        if read_manifest(self.path) is not None:  # an output of ours: its stale temporaries go
            remove_stale_temporaries(self.path)

    def check(self) -> None:
        """Refuse, before any work, a ``DIR`` that cannot be written; a ``DIR`` that holds
        foreign files (anything its manifest does not list; with no manifest, anything at all)
        will be written into file by file instead of exchanged (:attr:`in_place`)."""
        check_out_dir(self.shown, self.option, sibling=True)
        if self.path.is_dir():
            foreign = _foreign_files(self.path)
            if foreign:
                self.in_place = True
                listed = ", ".join(foreign[:3]) + (f" and {len(foreign) - 3} more" if len(foreign) > 3 else "")
                self.notes.append(
                    f"{self.shown} holds {len(foreign)} file(s) that no quadlaw manifest lists ({listed}): "
                    f"the new outputs are written over their namesakes one by one, every other file is kept")
        else:
            self.path.parent.mkdir(parents=True, exist_ok=True)

    def start(self) -> Path:
        """Recover, check, and make the empty partial directory; returns it."""
        _ACTIVE.add(self.ident)
        try:
            self.recover()
            self.check()
            if not self.in_place:  # only now: DIR is known to be ours (or empty)
                remove_stale_temporaries(self.path)
            os.mkdir(self.partial)
        except BaseException:
            _ACTIVE.discard(self.ident)
            raise
        return self.partial

    def commit(self) -> Path:
        """Write the manifest and exchange the partial directory with ``DIR``; returns ``DIR``.
        Into a ``DIR`` with foreign files the outputs are moved one by one, with no manifest."""
        if self.in_place:
            return self._commit_in_place()
        try:
            remove_stale_temporaries(self.partial)
            files = {rel: {"size": (self.partial / rel).stat().st_size, "sha256": _sha256(self.partial / rel)}
                     for rel in _files_under(self.partial)}
            meta = {"format": MANIFEST_FORMAT, "command": self.command, "files": files}
            write_text_atomic(self.partial / MANIFEST, json.dumps(meta, indent=1, sort_keys=True) + "\n")
            _fsync_dir(self.partial)
        except BaseException:
            self.abort()
            raise
        with _sigint_deferred() as caught:
            try:
                if os.path.lexists(self.path):
                    os.rename(self.path, self.old)
                os.rename(self.partial, self.path)
                _fsync_dir(self.path.parent)
            except BaseException:
                self.abort()
                raise
            _ACTIVE.discard(self.ident)
            try:  # the new output is in place: what is left of the old one is only tidying
                if os.path.lexists(self.old) and not _remove_written(self.old):
                    self.notes.append(f"kept {self.old}: it holds files quadlaw did not write")
            except OSError as exc:
                self.notes.append(f"could not remove {self.old} ({exc.strerror}); the next run retries")
        if caught:  # Ctrl-C during the exchange: it is complete, and now the command stops
            raise KeyboardInterrupt
        return self.path

    def _commit_in_place(self) -> Path:
        """Move each file of the partial directory over its namesake in ``DIR`` (an atomic
        rename each; the set is not atomic), keep every other file of ``DIR``. No manifest is
        written: with files of others in it, ``DIR`` is never exchanged or walked, and the next
        run writes into it the same way."""
        with _sigint_deferred() as caught:
            try:
                remove_stale_temporaries(self.partial)
                for rel in _files_under(self.partial):
                    target = self.path / rel
                    target.parent.mkdir(parents=True, exist_ok=True)
                    os.replace(self.partial / rel, target)
                _fsync_dir(self.path)
            finally:
                _ACTIVE.discard(self.ident)
                shutil.rmtree(self.partial, ignore_errors=True)
        if caught:
            raise KeyboardInterrupt
        return self.path

    def abort(self) -> None:
        """Undo: put an old ``DIR`` moved aside back, remove the partial directory."""
        _ACTIVE.discard(self.ident)
        if os.path.lexists(self.old) and not os.path.lexists(self.path):
            os.rename(self.old, self.path)
        shutil.rmtree(self.partial, ignore_errors=True)

    @contextlib.contextmanager
    def building(self) -> Iterator[Path]:
        """``with OutputDir(d, "run").building() as tmp:`` write into tmp; on success it becomes d."""
        partial = self.start()
        try:
            yield partial
        except BaseException:
            self.abort()
            raise
        self.commit()
