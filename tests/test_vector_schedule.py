"""The vector kernel's wrap-around schedule (sim/vector/schedule.py): equal shares of
block-steps, every block-step flown once and in time order, and a flight split that way gets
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
from quadlaw.sim.vector.schedule import Handoff, Piece, wrap_around


@pytest.mark.parametrize("n_blocks, workers, a, b, every", [
    (13, 2, 0, 10_000, 1), (3, 2, 0, 101, 1), (5, 4, 7, 1007, 1), (13, 3, 0, 999, 7), (2, 2, 3, 50, 5),
    (1, 3, 0, 30, 1), (7, 2, 11, 23, 4),
])
def test_each_block_step_is_flown_once_in_time_order_in_equal_shares(n_blocks, workers, a, b, every):
    lists = wrap_around(n_blocks, a, b, workers, every)
    flat = [p for pieces in lists for p in pieces]
    flown = np.zeros((n_blocks, b - a), dtype=int)
    for p in flat:
        assert p.b0 < p.b1 and a <= p.a < p.b <= b
        flown[p.b0:p.b1, p.a - a:p.b - a] += 1
        if p.a > a:  # continues a block: after the piece that ends where it starts
            before = flat[p.after]
            assert (before.b0, before.b1, before.b) == (p.b0, p.b1, p.a)
        if p.b1 > p.b0 + 1 or p.a == a:
            assert p.after == -1 or p.a > a
    assert np.all(flown == 1)
    shares = [sum((p.b1 - p.b0) * (p.b - p.a) for p in pieces) for pieces in lists]
    assert max(shares) - min(shares) <= 2 * every  # equal but for the cuts on sample boundaries
    for p in flat:  # cuts on the control samples of the vehicles' clock
        assert p.a == a or p.a % every == 0
    if n_blocks >= workers:  # a worker reaches a piece that continues a block only after its start
        for t, pieces in enumerate(lists):
            clock = 0
            for p in pieces:
                if p.after >= 0:
                    owner = next(u for u, q in enumerate(lists) if flat[p.after] in q)
                    done = sum((q.b1 - q.b0) * (q.b - q.a) for q in lists[owner][:lists[owner].index(flat[p.after]) + 1])
                    assert done <= clock, (t, p)
                clock += (p.b1 - p.b0) * (p.b - p.a)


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
    monkeypatch.setattr(VK, "ENABLED", True)
    params = quadlaw.preset("crazyflie")
    fleet = [params.scaled(mass=f) for f in np.linspace(0.8, 1.2, 20)]  # 3 blocks: 2 threads share one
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
    real = VK._run_wrapped
    monkeypatch.setattr(VK, "_run_wrapped", lambda *args: (wrapped.append(args[1:3]), real(*args))[1])
    try:
        split = fly()
    finally:
        if K._POOL is not None:
            K._POOL[1].shutdown(wait=True)
    assert wrapped == [(3, 2)]  # the path really taken
    assert np.ptp(one["final_state"][:, 2]) > 0  # the vehicles differ
    for name, ref in one.items():
        assert split[name].tobytes() == ref.tobytes(), name
