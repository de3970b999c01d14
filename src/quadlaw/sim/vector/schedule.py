"""How a call's blocks are shared between the worker threads when there are few of them: with
fewer blocks than ``workers * CHUNKS_PER_THREAD`` each chunk is one block, and whole blocks
cannot be shared evenly unless the workers divide their count (13 blocks, N = 100, on 2 threads:
7 against 6, the call lasting 7 blocks' time instead of 6.5). :func:`time_slices` cuts each
block in time instead, into as few slices as make the count of tasks a multiple of the
workers, and lists them slice by slice (every block's first slice, then every block's second
...): the pool's threads take them in turn, so a thread that runs slower (a loaded machine)
takes fewer, and a slice that continues a block waits for (or flies itself) the slice before
it (:class:`Handoff`), which was listed a round earlier. A block flown in slices gets the bits
of one call: ``run_batch`` called step range by step range (the stepping API) is the same
flight, the state, the held wrench, the diagnostics, the metrics and the integrals written
back and read again.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import NamedTuple


class Piece(NamedTuple):
    """Blocks ``b0 .. b1 - 1`` flown from step ``a`` to ``b`` (the vehicles' clock); ``after``:
    the index (in the schedule's order) of the piece that flies the steps before ``a`` of the
    same blocks, or -1."""

    b0: int
    b1: int
    a: int
    b: int
    after: int


def slice_count(n_blocks: int, workers: int) -> int:
    """The fewest slices a block (at least 2) that make ``n_blocks * slices`` a multiple of
    ``workers``."""
    return next(p for p in range(2, workers + 2) if (n_blocks * p) % workers == 0)


def time_slices(n_blocks: int, a: int, b: int, slices: int, ctrl_every: int) -> list[Piece]:
    """Blocks ``0 .. n_blocks - 1`` from step ``a`` to ``b`` cut into ``slices`` nearly equal
    step ranges (cuts on multiples of ``ctrl_every`` of the vehicles' clock: a control sample's
    boundary; a range that would be empty is dropped), listed range by range, each slice's
    ``after`` the index of the same block's slice before it."""
    if n_blocks < 1 or slices < 1 or b <= a:
        raise ValueError(f"time_slices needs n_blocks, slices >= 1 and b > a, got {n_blocks}, {slices}, {a}..{b}")
    cuts = [a]
    for r in range(1, slices):
        k = a + (b - a) * r // slices
        k -= k % ctrl_every
        if k > cuts[-1]:
            cuts.append(k)
    cuts.append(b)
    out: list[Piece] = []
    for r in range(len(cuts) - 1):
        for blk in range(n_blocks):
            out.append(Piece(blk, blk + 1, cuts[r], cuts[r + 1], len(out) - n_blocks if r else -1))
    return out


class Handoff:
    """The pieces' order between threads: :meth:`fly` flies a piece once, after the piece it
    continues; a thread whose piece waits for one no thread has started flies that one itself
    (no deadlock, whatever the pool's threads and the order they take the pieces in)."""

    def __init__(self, pieces: list[Piece], fly: Callable[..., None]) -> None:
        self._pieces = pieces
        self._fly = fly
        self._lock = threading.Lock()
        self._started = [False] * len(pieces)
        self._done = [threading.Event() for _ in pieces]

    def fly(self, index: int, *extra) -> None:
        """Fly piece ``index`` (``fly(piece, *extra)``: extra, this thread's block storage) after
        the piece it continues, unless another thread has started it (then wait for it)."""
        p = self._pieces[index]
        if p.after >= 0:
            self.fly(p.after, *extra)
        with self._lock:
            mine = not self._started[index]
            self._started[index] = True
        if not mine:
            self._done[index].wait()
            return
        try:
            self._fly(p, *extra)
        finally:
            self._done[index].set()
