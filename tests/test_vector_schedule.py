"""The vector kernel's slices in time (sim/vector/schedule.py): every block-step flown once and
in time order, equal shares for threads taking them in turn, and a flight sliced that way gets
the bits of one call."""

from __future__ import annotations

import dataclasses
import threading

import numba
import numpy as np
import pytest

import quadlaw
from quadlaw.references import Circle
from quadlaw.sim import _kernel as K
from quadlaw.sim.vector import kernel as VK
from quadlaw.sim.vector import routing
from quadlaw.sim.vector.block import LANES
from quadlaw.sim.vector.schedule import Handoff, Piece, slice_count, time_slices


@pytest.mark.parametrize("n_blocks, workers, a, b, every", [
    (13, 2, 0, 10_000, 1), (3, 2, 0, 101, 1), (5, 4, 7, 1007, 1), (13, 3, 0, 999, 7), (2, 2, 3, 50, 5),
    (7, 2, 11, 23, 4), (9, 4, 0, 1000, 1),
])
def test_each_block_step_is_flown_once_in_time_order_in_equal_shares(n_blocks, workers, a, b, every):
    slices = slice_count(n_blocks, workers)
    assert (n_blocks * slices) % workers == 0 and slices >= 2
    pieces = time_slices(n_blocks, a, b, slices, every)
    flown = np.zeros((n_blocks, b - a), dtype=int)
    for i, p in enumerate(pieces):
        assert p.b1 == p.b0 + 1 and a <= p.a < p.b <= b
        flown[p.b0, p.a - a:p.b - a] += 1
        if p.a > a:  # continues a block: after the slice that ends where it starts, listed before it
            assert p.after < i and (pieces[p.after].b0, pieces[p.after].b) == (p.b0, p.a)
            assert p.a % every == 0  # a cut at a control sample of the vehicles' clock
        else:
            assert p.after == -1
    assert np.all(flown == 1)
    # threads of equal speed taking the pieces in turn: none waits, and the shares are equal
    # but for the cuts on sample boundaries
    free, end = [0] * workers, [0] * len(pieces)
    for i, p in enumerate(pieces):
        t = min(range(workers), key=lambda u: free[u])
        start = free[t]
        if p.after >= 0:
            assert end[p.after] <= start, (i, p)
        end[i] = free[t] = start + (p.b - p.a)
    if len(pieces) == n_blocks * slices:
        assert max(free) - min(free) <= 2 * every * slices


def test_a_thread_flies_a_piece_no_thread_started_itself():
    flat = [Piece(0, 1, 0, 5, -1), Piece(0, 1, 5, 10, 0)]
    order = []
    handoff = Handoff(flat, lambda p, tag: order.append((p.a, tag)))
    handoff.fly(1, "late")  # the piece before it not started: flown here first, not waited for
    handoff.fly(0, "early")  # already flown: not again
    assert order == [(0, "late"), (5, "late")]
    flown = []
    handoff = Handoff(flat, lambda p: flown.append(p.a))
    threads = [threading.Thread(target=handoff.fly, args=(i,)) for i in (1, 0)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert flown == [0, 5]


def _arrays(result) -> dict[str, np.ndarray]:
    out = {f.name: getattr(result, f.name) for f in dataclasses.fields(result)
           if isinstance(getattr(result, f.name), np.ndarray)}
    out.update({f"metric_{k}": v for k, v in result.metrics.items()})
    return out


@pytest.mark.parametrize("controller, plant", [("fl-pd", "euler"), ("se3", "so3")])
def test_a_flight_split_in_time_between_threads_has_the_bits_of_one_call(monkeypatch, controller, plant):
    monkeypatch.setattr(routing, "ENABLED", True)
    params = quadlaw.preset("crazyflie")
    fleet = [params.scaled(mass=f) for f in np.linspace(0.8, 1.2, 2 * LANES + 4)]  # 3 blocks: 2 threads share one
    circle = Circle(radius=1.0, frequency=0.5)

    def fly():
        return _arrays(quadlaw.simulate(fleet, controller, circle, nominal=params, duration=0.3, plant=plant,
                                        save_every=7))

    monkeypatch.setattr(K, "SERIAL_WORK", 10**12)
    monkeypatch.setattr(K, "SERIAL_WORK_ONE", 10**12)
    one = fly()
    monkeypatch.setattr(K, "SERIAL_WORK", 0)
    monkeypatch.setattr(K, "SERIAL_WORK_ONE", 0)
    monkeypatch.setattr(numba.config, "NUMBA_NUM_THREADS", 2)
    monkeypatch.setattr(K, "_POOL", None)
    wrapped = []
    real = VK._run_sliced
    monkeypatch.setattr(VK, "_run_sliced", lambda *args: (wrapped.append(args[1:3]), real(*args))[1])
    try:
        split = fly()
    finally:
        if K._POOL is not None:
            K._POOL[1].shutdown(wait=True)
    assert wrapped == [(3, 2)]  # the path really taken
    assert np.ptp(one["final_state"][:, 2]) > 0  # the vehicles differ
    for name, ref in one.items():
        assert split[name].tobytes() == ref.tobytes(), name
