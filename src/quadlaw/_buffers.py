"""Large float64 buffers reused from flight to flight once nothing refers to them.

A 10 s flight with the full log writes some 4 MB of log and reference arrays. Fresh from the
allocator, their pages are mapped and faulted in anew each flight (a minor page fault per
4 KiB page; whether glibc hands back memory it already mapped depends on what ran before
in the process), a large share of a short flight's time (measured in docs/simulator.md,
Speed). The pool keeps such buffers after their flight and hands one out again only when no
array that views it is alive: a result owns its arrays, and two live results never share
memory.

Whether a buffer is free is read from its reference count: every numpy view of a buffer
(and every memoryview or array built on such a view) holds a reference to it, so a count of
the pool's own references alone means no array can reach its memory. A choice not in the
paper: the pool keeps at most :data:`MAX_POOLED_BYTES` (buffers of :data:`MIN_POOLED_BYTES`
and more; smaller ones come from the allocator's heap, which reuses them by itself).
"""

from __future__ import annotations

import math
import sys
import threading
from collections.abc import Sequence

import numpy as np

__all__ = ["MAX_POOLED_BYTES", "MIN_POOLED_BYTES", "POOL", "BufferPool", "empty", "nan_arrays", "zeros"]

MIN_POOLED_BYTES = 1 << 17
"""Buffers smaller than this (128 KiB, glibc's default threshold for mapping an allocation
on its own) are not pooled."""
MAX_POOLED_BYTES = 32 << 20
"""Bytes the pool holds at most (32 MiB), its buffers in use included; a request beyond it
is served by the allocator and not kept."""


def _refs(buffers: list[np.ndarray], i: int) -> int:
    """``sys.getrefcount`` of ``buffers[i]``."""
    return sys.getrefcount(buffers[i])


_FREE_REFS = _refs([np.empty(1)], 0)
""":func:`_refs` of a buffer only the pool's list refers to (measured, not assumed: the count
a call adds differs between Python versions)."""


class BufferPool:
    """Float64 buffers kept for reuse (:func:`take`); thread-safe."""

    def __init__(self, max_bytes: int = MAX_POOLED_BYTES, min_bytes: int = MIN_POOLED_BYTES) -> None:
        self.max_bytes = int(max_bytes)
        self.min_bytes = int(min_bytes)
        self._buffers: list[np.ndarray] = []  # least recently taken first
        self._held = 0  # bytes of self._buffers
        self._lock = threading.Lock()

    def take(self, size: int) -> np.ndarray:
        """A 1-D float64 array of ``size`` elements that nothing else refers to, its contents
        undefined: a pooled buffer of that size no array views any more, else a new one (kept
        in the pool if it fits in ``max_bytes``)."""
        size = int(size)
        nbytes = 8 * size
        if nbytes < self.min_bytes:
            return np.empty(size)
        with self._lock:
            for i in range(len(self._buffers)):
                if self._buffers[i].size == size and _refs(self._buffers, i) == _FREE_REFS:
                    buf = self._buffers.pop(i)
                    self._buffers.append(buf)
                    return buf[:]  # a view: the pooled array itself stays the pool's
            buf = np.empty(size)
            if nbytes > self.max_bytes:
                return buf
            self._evict(self.max_bytes - nbytes)
            if self._held + nbytes <= self.max_bytes:
                self._buffers.append(buf)
                self._held += nbytes
                return buf[:]
            return buf

    def _evict(self, budget: int) -> None:
        """Drop free buffers, least recently taken first, until the pool holds ``budget`` bytes
        or only buffers in use."""
        i = 0
        while self._held > budget and i < len(self._buffers):
            if _refs(self._buffers, i) == _FREE_REFS:
                self._held -= self._buffers[i].nbytes
                del self._buffers[i]
            else:
                i += 1

    def _counts(self, a: np.ndarray) -> tuple[int, int] | None:
        """The reference counts of ``a`` and of its base if that is one of the pool's buffers."""
        base = a.base
        with self._lock:
            if not isinstance(base, np.ndarray) or not any(b is base for b in self._buffers):
                return None
            return sys.getrefcount(a), sys.getrefcount(base)

    def sole(self, a: np.ndarray) -> bool:
        """Whether ``a`` views a buffer of the pool, no other array views that buffer, and only
        the caller's one name refers to ``a``: then nothing else can reach its memory."""
        return self._counts(a) == _SOLE_COUNTS

    def held_bytes(self) -> int:
        """Bytes of the buffers the pool holds (free or in use)."""
        return self._held

    def free_count(self) -> int:
        """How many of the pool's buffers no array views."""
        with self._lock:
            return sum(1 for i in range(len(self._buffers)) if _refs(self._buffers, i) == _FREE_REFS)

    def clear(self) -> None:
        """Forget every buffer (arrays that view one keep it alive)."""
        with self._lock:
            self._buffers.clear()
            self._held = 0


def _through_sole(pool: BufferPool, a: np.ndarray) -> tuple[int, int] | None:
    return pool._counts(a)  # called as BufferPool.sole calls it: the same references on the way


def _sole_counts() -> tuple[int, int] | None:
    probe = BufferPool(min_bytes=0)
    a = probe.take(1)
    return _through_sole(probe, a)


_SOLE_COUNTS = _sole_counts()
""":meth:`BufferPool._counts` of an array held by one name, the one view of its buffer (measured)."""

POOL = BufferPool()
"""The pool of the simulator's logs (``Simulation.reset``) and of the references' tables."""


def nan_arrays(shapes: Sequence[tuple[int, ...]], pool: BufferPool = POOL) -> list[np.ndarray]:
    """C-contiguous float64 arrays of ``shapes``, filled with NaN, carved one after the other
    from one buffer of ``pool``: they never overlap, and the buffer returns to the pool when
    none of them (nor any view of one) is alive."""
    sizes = [math.prod(s) for s in shapes]
    buf = pool.take(sum(sizes))
    buf.fill(np.nan)
    out, at = [], 0
    for shape, size in zip(shapes, sizes):
        out.append(buf[at:at + size].reshape(shape))
        at += size
    return out


def zeros(shape: tuple[int, ...], pool: BufferPool = POOL) -> np.ndarray:
    """A C-contiguous float64 array of zeros of ``shape`` from a buffer of ``pool``."""
    out = empty(shape, pool)
    out.fill(0.0)
    return out


def empty(shape: tuple[int, ...], pool: BufferPool = POOL) -> np.ndarray:
    """A C-contiguous float64 array of ``shape`` from a buffer of ``pool``, its contents undefined."""
    return pool.take(math.prod(shape)).reshape(shape)
