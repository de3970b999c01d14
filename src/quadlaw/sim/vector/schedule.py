"""How a call's blocks are shared between the worker threads when there are few of them: with
fewer blocks than ``workers * CHUNKS_PER_THREAD`` each chunk is one block, and whole blocks
cannot be shared evenly unless the workers divide their count (13 blocks, N = 100, on 2 threads:
7 against 6, the call lasting 7 blocks' time instead of 6.5). :func:`wrap_around` splits a block
in time instead (McNaughton's wrap-around rule for preemptive scheduling): each thread flies the
same number of block-steps, a block cut between two threads flies its first steps at the start
of one thread's list and its last steps at the end of the other's, and a piece that continues a
block waits for (or flies itself) the piece before it (:class:`Handoff`). A block flown in two
calls gets the bits of one call: ``run_batch`` called step range by step range (the stepping
API) is the same flight, the state, the held wrench, the diagnostics, the metrics and the
integrals written back and read again.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import NamedTuple


class Piece(NamedTuple):
    """Blocks ``b0 .. b1 - 1`` flown from step ``a`` to ``b`` (the vehicles' clock); ``after``:
    the index (in the schedule's flat order) of the piece that flies the steps before ``a`` of the
    same block, or -1."""

    b0: int
    b1: int
    a: int
    b: int
    after: int


def wrap_around(n_blocks: int, a: int, b: int, workers: int, ctrl_every: int) -> list[list[Piece]]:
    """Each worker's pieces, in the order it flies them: ``n_blocks`` blocks from step ``a`` to
    ``b``, the block-steps laid out block after block and cut into ``workers`` nearly equal
    shares (a cut on a multiple of ``ctrl_every`` steps: a control sample's boundary). A
    worker's list: the first steps of the block it shares with the next worker, its whole
    blocks, then the last steps of the block it shares with the previous worker. The piece
    that continues a block thus comes last in its list and the one it continues first in the
    other's: with shares of at least one block (``n_blocks >= workers``) it does not wait."""
    span = b - a
    if workers < 1 or n_blocks < 1 or span < 1:
        raise ValueError(f"wrap_around needs n_blocks, workers >= 1 and b > a, got {n_blocks}, {workers}, {a}..{b}")
    total = n_blocks * span
    cuts = [0] * (workers + 1)
    for t in range(1, workers):
        blk, off = divmod(total * t // workers, span)
        off = max(off - (a + off) % ctrl_every, 0)  # a cut at a control sample (the vehicles' clock)
        cuts[t] = max(cuts[t - 1], blk * span + off)
    cuts[workers] = total
    lists: list[list[Piece]] = []
    for t in range(workers):
        early, whole, late = [], [], []
        c = cuts[t]
        while c < cuts[t + 1]:  # the share, block by block
            blk, off = divmod(c, span)
            end = min(cuts[t + 1], (blk + 1) * span) - blk * span
            if off == 0 and end == span:
                if whole and whole[-1].b1 == blk:
                    whole[-1] = whole[-1]._replace(b1=blk + 1)
                else:
                    whole.append(Piece(blk, blk + 1, a, b, -1))
            else:
                (early if off == 0 else late).append(Piece(blk, blk + 1, a + off, a + end, -1))
            c = blk * span + end
        lists.append(early + whole + late)
    flat = [p for pieces in lists for p in pieces]
    ends = {(p.b0, p.b): i for i, p in enumerate(flat) if p.b1 == p.b0 + 1}
    return [[p._replace(after=ends[p.b0, p.a]) if p.a > a else p for p in pieces] for pieces in lists]


class Handoff:
    """The pieces' order between threads: :meth:`fly` flies a piece once, after the piece it
    continues; a thread whose piece waits for one no thread has started flies that one itself
    (no deadlock when the pool has fewer free threads than the schedule has lists)."""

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
