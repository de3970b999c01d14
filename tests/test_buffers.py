"""The buffer pool (``quadlaw._buffers``): a buffer is handed out again only when no array can
reach its memory, results never share memory, and flights give the same bits with or without
the pool."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import quadlaw
from quadlaw import _buffers
from quadlaw._buffers import BufferPool, nan_arrays
from quadlaw.references import Step

SIZE = 40_000  # 320 kB: above the pool's minimum


def address(a: np.ndarray) -> int:
    return a.__array_interface__["data"][0]


def test_a_buffer_returns_only_when_no_view_of_it_is_alive():
    pool = BufferPool()
    a = pool.take(SIZE)
    first = address(a)
    held = [a[10:20], a.reshape(200, 200)[3:], memoryview(a[5:])]
    del a
    for keep in held:  # each kind of view alone keeps the buffer
        b = pool.take(SIZE)
        assert not np.shares_memory(b, np.asarray(keep)) and address(b) != first
        del b
    del held, keep
    c = pool.take(SIZE)
    d = pool.take(SIZE)  # c is alive: d is another buffer
    assert first in (address(c), address(d)) and not np.shares_memory(c, d)


def test_sizes_and_budget():
    pool = BufferPool(max_bytes=3 * 8 * SIZE)
    small = pool.take(10)  # below the minimum: not pooled
    assert pool.held_bytes() == 0 and small.size == 10
    kept = [pool.take(SIZE) for _ in range(5)]
    assert pool.held_bytes() == 3 * 8 * SIZE  # two of the five are the allocator's, not kept
    del kept
    assert pool.free_count() == 3
    big = pool.take(2 * SIZE)  # evicts free buffers to make room
    assert pool.held_bytes() <= pool.max_bytes and big.size == 2 * SIZE
    huge = pool.take(4 * SIZE)  # beyond the budget: served, not kept
    assert huge.size == 4 * SIZE and pool.held_bytes() <= pool.max_bytes


def test_nan_arrays_are_contiguous_disjoint_and_nan():
    pool = BufferPool()
    shapes = [(2, 3000, 12), (2, 3000, 4), (2, 3000, 3)]
    arrays = nan_arrays(shapes, pool)
    assert [a.shape for a in arrays] == shapes
    assert all(a.flags.c_contiguous and a.flags.writeable and np.isnan(a).all() for a in arrays)
    assert not any(np.shares_memory(a, b) for a, b in itertools.combinations(arrays, 2))
    arrays[0][:] = 1.0
    del arrays
    again = nan_arrays(shapes, pool)  # the same buffer, filled anew
    assert all(np.isnan(a).all() for a in again)


def test_sole_is_false_when_anything_else_holds_the_array_or_its_buffer():
    t = np.arange(20_000) * 1e-3
    one = Step(end=(1.0, 0.0, 0.0)).evaluate(t)
    assert _buffers.POOL.sole(one)
    other = one
    assert not _buffers.POOL.sole(one)
    del other
    view = one[:3]
    assert not _buffers.POOL.sole(one)
    del view
    assert _buffers.POOL.sole(one)
    assert not _buffers.POOL.sole(np.zeros((20_000, 4, 5)))  # not the pool's


def _arrays(r: quadlaw.SimResult) -> list[np.ndarray]:
    return [a for a in (r.t, r.state, r.wrench_cmd, r.wrench_applied, r.attitude_cmd, r.limit_flags, r.reference,
                        r.final_state, r.quaternion, r.body_rate) if a is not None]


def _bits(r: quadlaw.SimResult) -> list[bytes]:
    return [a.tobytes() for a in _arrays(r)] + [np.asarray(list(r.metrics.values())).tobytes()]


@pytest.mark.parametrize("plant", ["euler", "so3"])
def test_flights_give_the_same_bits_with_and_without_the_pool_and_never_share_memory(monkeypatch, plant):
    p, c = quadlaw.preset("paper"), quadlaw.make_controller("fl-pd")
    steady = dict(reference=Step(end=(1.0, 0.0, 0.0)), duration=1.5, plant=plant)
    # a flight that diverges part-way: its log stays NaN after the divergence, on a reused buffer too
    wild = dict(reference=Step(end=(1.0, 0.0, 0.0)), duration=1.5, plant=plant,
                bounds=quadlaw.DivergenceBounds(distance=0.2))
    monkeypatch.setattr(_buffers.POOL, "max_bytes", 0)  # nothing pooled: every array fresh
    fresh = [quadlaw.simulate(p, c, **kw) for kw in (steady, wild)]
    assert fresh[1].status[0] == "diverged" and np.isnan(fresh[1].state[0, -1]).all()
    monkeypatch.setattr(_buffers.POOL, "max_bytes", _buffers.MAX_POOLED_BYTES)
    _buffers.POOL.clear()
    quadlaw.simulate(p, c, **steady)  # fills a pooled buffer, then drops it
    kept = []
    for kw, expected in zip((wild, steady, wild), (fresh[1], fresh[0], fresh[1])):
        r = quadlaw.simulate(p, c, **kw)
        assert _bits(r) == _bits(expected)
        kept.append(r)
    for r1, r2 in itertools.combinations(kept, 2):  # three live results: no memory in common
        assert not any(np.shares_memory(a, b) for a in _arrays(r1) for b in _arrays(r2))
    reused = address(kept[0].state)
    del kept, r, r1, r2
    r = quadlaw.simulate(p, c, **steady)  # the memory of a dropped result serves the next flight
    assert address(r.state) == reused and _bits(r) == _bits(fresh[0])


def test_the_sharp_step_gives_the_bits_of_the_smooth_steps_products():
    t = np.append(np.arange(3001) * 1e-3, 3.0)
    for ref in (Step(end=(1.0, 0.0, 0.0)), Step(start=(0.5, -2.0, 1.0), end=(-1.0, 3.0, -0.25), t_step=0.3,
                                                  yaw=0.2, yaw_end=-0.7), Step(end=(0.0, 0.0, 0.0), yaw=-1.0)):
        s = np.zeros((5, t.size))  # the general formula with s = (t >= t_step, 0, 0, 0, 0)
        s[0] = t >= ref.t_step
        expected = np.zeros((t.size, 4, 5))
        dp = np.subtract(ref.end, ref.start)
        expected[:, :3, :] = dp[None, :, None] * s.T[:, None, :]
        expected[:, :3, 0] += ref.start
        expected[:, 3, :3] = (ref.final_yaw - ref.yaw) * s[:3].T
        expected[:, 3, 0] += ref.yaw
        got = ref.evaluate(t)
        assert got.tobytes() == expected.tobytes()
        assert np.signbit(got[:, :3, 1:]).any() == bool((dp < 0).any())  # -0.0 kept where dp < 0


def _harmonic_as_products(theta: np.ndarray, omega: float, fn: str) -> np.ndarray:
    k = np.arange(5)
    shifted = theta[:, None] + k * (np.pi / 2.0)
    return (np.sin(shifted) if fn == "sin" else np.cos(shifted)) * omega**k


def test_the_periodic_references_give_the_bits_of_their_products_with_temporaries():
    from quadlaw.references import Circle, FigureEight, Sinusoid

    t = np.append(np.arange(3001) * 1e-3, 3.0)
    c = Circle(radius=2.5, frequency=0.7, center=(1.0, -2.0, 3.0), phase=0.3, yaw=0.1)
    w = c.omega
    theta = w * t + c.phase
    expected = np.zeros((t.size, 4, 5))
    expected[:, 0, :] = c.radius * _harmonic_as_products(theta, w, "cos")
    expected[:, 1, :] = c.radius * _harmonic_as_products(theta, w, "sin")
    expected[:, :3, 0] += c.center
    expected[:, 3, 0] = c.yaw
    assert c.evaluate(t).tobytes() == expected.tobytes()
    f = FigureEight()
    w = 2 * np.pi * f.frequency
    expected = np.zeros((t.size, 4, 5))
    expected[:, 0, :] = f.amplitude_x * _harmonic_as_products(w * t, w, "sin")
    expected[:, 1, :] = f.amplitude_y * _harmonic_as_products(2.0 * w * t, 2.0 * w, "sin")
    expected[:, :3, 0] += f.center
    expected[:, 3, 0] = f.yaw
    assert f.evaluate(t).tobytes() == expected.tobytes()
    s = Sinusoid(amplitude=(1.0, -0.5, 0.25), frequency=(0.2, 0.3, 0.5), phase=(0.0, 1.0, -2.0))
    expected = np.zeros((t.size, 4, 5))
    for i in range(3):
        w = 2 * np.pi * s.frequency[i]
        expected[:, i, :] = s.amplitude[i] * _harmonic_as_products(w * t + s.phase[i], w, "sin")
        expected[:, i, 0] += s.offset[i]
    assert s.evaluate(t).tobytes() == expected.tobytes()


def test_flights_in_threads_never_share_memory():
    from concurrent.futures import ThreadPoolExecutor

    p, c, ref = quadlaw.preset("paper"), quadlaw.make_controller("fl-pd"), Step(end=(1.0, 0.0, 0.0))
    expected = _bits(quadlaw.simulate(p, c, ref, duration=1.5))

    def fly(_: int) -> list[quadlaw.SimResult]:
        kept = []
        for k in range(6):
            r = quadlaw.simulate(p, c, ref, duration=1.5)
            if k % 2:  # every other result dropped: its buffers go back to the pool meanwhile
                kept.append(r)
        return kept

    with ThreadPoolExecutor(2) as ex:
        results = [r for batch in ex.map(fly, range(2)) for r in batch]
    assert all(_bits(r) == expected for r in results)
    for r1, r2 in itertools.combinations(results, 2):
        assert not any(np.shares_memory(a, b) for a in _arrays(r1) for b in _arrays(r2))


def test_held_bytes_counts_the_buffers():
    pool = BufferPool(max_bytes=10 * 8 * SIZE)
    kept = [pool.take(SIZE * (1 + k % 3)) for k in range(8)]
    assert pool.held_bytes() == sum(b.nbytes for b in pool._buffers) <= pool.max_bytes
    del kept
    pool.take(5 * SIZE)  # evicts
    assert pool.held_bytes() == sum(b.nbytes for b in pool._buffers) <= pool.max_bytes
    pool.clear()
    assert pool.held_bytes() == 0
