"""Atomic file writing: a reader never sees a half-written report, table or figure.

The one implementation is :mod:`quadlaw._files` (temporary file in the destination's
directory, ``fsync``, :func:`os.replace`, the umask's mode); re-exported here for the report
writers and users of :mod:`quadlaw.report`.
"""

from __future__ import annotations

from .._files import atomic_path, atomic_write, write_bytes_atomic, write_text_atomic

__all__ = ["atomic_path", "atomic_write", "write_bytes_atomic", "write_text_atomic"]
