"""The vectorizable trig of quadlaw._trig against libm (math.*), in ulps."""

from __future__ import annotations

import math

import numpy as np
import pytest

from quadlaw import _trig as trig
from quadlaw.sim.vector.ulp import max_ulps, ulp_distance


@pytest.mark.parametrize("kind", ["sin", "cos", "asin", "atan2"])
def test_within_two_ulps_of_libm(kind):
    # benchmarks/vector_trig.py checks 10^7 arguments; here 10^5 of the same kinds
    assert max_ulps(kind, 100_000, seed=7) <= 2


def test_ulp_distance_counts_doubles():
    one = np.array([1.0])
    assert ulp_distance(one, np.nextafter(one, 2.0))[0] == 1
    assert ulp_distance(np.array([-0.0]), np.array([0.0]))[0] == 0
    assert ulp_distance(np.array([-5e-324]), np.array([5e-324]))[0] == 2
    assert ulp_distance(np.array([np.nan]), one)[0] > 10**18


def test_special_values_as_libm():
    x = np.array([0.0, -0.0, math.pi / 4, -math.pi / 4, math.pi / 2, math.pi, 1e-300, 3e5])
    s, c = np.empty_like(x), np.empty_like(x)
    trig.sin_into(x, s)
    trig.cos_into(x, c)
    assert np.all(ulp_distance(s, np.array([math.sin(v) for v in x])) <= 1)
    assert np.all(ulp_distance(c, np.array([math.cos(v) for v in x])) <= 1)
    assert math.copysign(1.0, s[1]) < 0  # sin(-0) = -0
    a = np.array([0.0, -0.0, 1.0, -1.0, 0.5, -0.5, 0.975, -0.975, 1e-300])
    out = np.empty_like(a)
    trig.asin_into(a, out)
    assert np.all(ulp_distance(out, np.array([math.asin(v) for v in a])) <= 1)
    ys = np.array([0.0, -0.0, 0.0, -0.0, 1.0, -1.0, 0.0, 1e300, 1e-300, -2.0])
    xs = np.array([0.0, 0.0, -0.0, -0.0, 0.0, 0.0, -1.0, 1e-300, -1e300, -2.0])
    out = np.empty_like(xs)
    trig.atan2_into(ys, xs, out)
    ref = np.array([math.atan2(a, b) for a, b in zip(ys, xs)])
    assert np.all(ulp_distance(out, ref) <= 1)
    assert np.array_equal(np.signbit(out), np.signbit(ref))


def test_outside_the_domain_is_nan_never_wrong():
    x = np.array([trig.SINCOS_MAX * 1.01, -1e10, np.inf, np.nan])
    s, c = np.empty_like(x), np.empty_like(x)
    trig.sin_into(x, s)
    trig.cos_into(x, c)
    assert np.all(np.isnan(s)) and np.all(np.isnan(c))
    out = np.empty(2)
    trig.asin_into(np.array([1.0 + 1e-15, -2.0]), out)
    assert np.all(np.isnan(out))


def test_pythagoras_and_quadrants():
    x = np.linspace(-20.0, 20.0, 4001)
    s, c = np.empty_like(x), np.empty_like(x)
    trig.sin_into(x, s)
    trig.cos_into(x, c)
    assert np.max(np.abs(s * s + c * c - 1.0)) < 4e-16
    assert np.array_equal(np.sign(s), np.sign(np.sin(x)))
    assert np.array_equal(np.sign(c), np.sign(np.cos(x)))


def test_the_scalar_form_has_the_lanes_bits():
    """sincos_call (the scalar plant's and controllers', with its unreduced fast path) gives
    the bits of the lanes' branch-free sincos, around the fast path's edge too."""
    rng = np.random.default_rng(26)
    edge = trig._NO_REDUCTION
    x = np.concatenate([rng.uniform(-4.0, 4.0, 200_000), rng.uniform(-1e-300, 1e-300, 1000),
                        np.nextafter(edge, 0.0) * np.array([1.0, -1.0]), [edge, -edge, 0.0, -0.0, 1e5, -7e5],
                        rng.uniform(edge - 1e-9, edge + 1e-9, 1000), -rng.uniform(edge - 1e-9, edge + 1e-9, 1000),
                        rng.uniform(np.pi / 4 - 1e-6, np.pi / 4 + 1e-6, 1000)])
    s, c = np.empty_like(x), np.empty_like(x)
    trig.sin_into(x, s)
    trig.cos_into(x, c)
    pairs = np.array([trig.sincos_call(v) for v in x])
    assert np.array_equal(pairs[:, 0], s) and np.array_equal(pairs[:, 1], c)
    assert np.array_equal(np.signbit(pairs), np.signbit(np.stack([s, c], axis=1)))  # zeros' signs too


def test_the_scalar_atan2_has_the_lanes_bits():
    """atan2_call (the scalar controllers', which computes only the range |y / x| falls in)
    gives the bits of the lanes' atan2, which computes all five ranges and blends: on both
    sides of every range's edge, in every quadrant, at signed zeros and at extremes."""
    rng = np.random.default_rng(23)
    edges = np.array([0.4375, 0.6875, 1.1875, 2.4375])
    near = np.concatenate([edges, np.nextafter(edges, 0.0), np.nextafter(edges, 10.0),
                           (edges[:, None] * (1.0 + rng.uniform(-1e-12, 1e-12, (4, 200)))).ravel()])
    ratio = np.concatenate([near, rng.uniform(0.0, 4.0, 100_000), 10.0 ** rng.uniform(-300, 300, 2000), [0.0, 1.0]])
    x = rng.uniform(0.1, 20.0, ratio.size)
    y = ratio * x
    signs = rng.integers(0, 4, ratio.size)
    y = np.where(signs & 1, -y, y)
    x = np.where(signs & 2, -x, x)
    ys = np.concatenate([y, [0.0, -0.0, 0.0, -0.0, 1.0, -1.0, 1e300, 1e-300, 5e-324, -2.0, 3.0]])
    xs = np.concatenate([x, [0.0, 0.0, -0.0, -0.0, 0.0, -0.0, 1e-300, -1e300, 1.0, -2.0, 3.0]])
    lanes = np.empty_like(xs)
    trig.atan2_into(ys, xs, lanes)
    scalar = np.array([trig.atan2_call(a, b) for a, b in zip(ys, xs)])
    assert np.array_equal(scalar, lanes) and np.array_equal(np.signbit(scalar), np.signbit(lanes))
    assert all(np.sum((np.abs(ratio) >= lo) & (np.abs(ratio) < hi)) > 100
               for lo, hi in zip([0.0, *edges], [*edges, np.inf]))  # every range is exercised


def test_the_scalar_asin_has_the_lanes_bits():
    """asin_call (se3's) gives the bits of the lanes' asin on both sides of each range's edge,
    at signed zeros and outside [-1, 1] (a scalar form that skips ranges must keep them)."""
    rng = np.random.default_rng(24)
    edges = np.array([0.5, 0.975, 1.0])
    near = np.concatenate([edges, np.nextafter(edges, 0.0), np.nextafter(edges, 2.0),
                           (edges[:2, None] * (1.0 + rng.uniform(-1e-12, 1e-12, (2, 200)))).ravel()])
    x = np.concatenate([rng.uniform(-1.0, 1.0, 100_000), near, -near, [0.0, -0.0, 1e-300, -5e-324, 1.5, np.nan]])
    lanes = np.empty_like(x)
    trig.asin_into(x, lanes)
    scalar = np.array([trig.asin_call(v) for v in x])
    same = (scalar == lanes) | (np.isnan(scalar) & np.isnan(lanes))
    assert np.all(same) and np.array_equal(np.signbit(scalar), np.signbit(lanes))


def _block_trig(angles: np.ndarray) -> np.ndarray:
    """The vector kernel's trig of a block whose lanes have the given (LANES, 3) Euler angles:
    the trig field (y's, :func:`_trig_block`) and trig_t (yt's, :func:`_stage_trig_block`), as
    (2, LANES, 6) [cos phi, sin phi, cos theta, sin theta, cos psi, sin psi] per lane."""
    from quadlaw.sim.vector import kernel as VK
    from quadlaw.sim.vector.block import F_TRIG, F_TRIG_T, F_Y, F_YT, LANES, new_block

    w = new_block()
    for l in range(LANES):
        for c in range(3):
            w[(F_Y + 3 + c) * LANES + l] = angles[l, c]
            w[(F_YT + 3 + c) * LANES + l] = angles[l, c]
    VK._trig_block(w)
    VK._stage_trig_block(w)
    return np.stack([w[f * LANES:(f + 6) * LANES].reshape(6, LANES).T for f in (F_TRIG, F_TRIG_T)])


def test_the_block_trig_has_the_lanes_bits():
    """The kernel's block trig (reduction-free when every angle of the block is below 0.785
    rad, the full sincos else) gives each lane the bits of the full sincos and of the scalar
    kernel's sincos_call: a block all below, one lane above the rest below, the boundary and
    just under pi/4, signed zeros, tiny angles, nan and inf."""
    from quadlaw.sim.vector.block import LANES

    rng = np.random.default_rng(2626)
    edge = trig._NO_REDUCTION
    below = [np.nextafter(edge, 0.0), -np.nextafter(edge, 0.0), -0.0, 0.0, 1e-300, -5e-324, 0.3, -0.7]
    blocks = [rng.uniform(-edge, edge, (LANES, 3)) for _ in range(200)]
    blocks.append(np.resize(np.array(below * 3).reshape(3, 8).T, (LANES, 3)))
    for odd in (2.0, -3.5, edge, -edge, np.pi / 4, np.nextafter(np.pi / 4, 0.0), 1e5, np.nan, np.inf, -np.inf):
        for c in range(3):
            a = rng.uniform(-0.5, 0.5, (LANES, 3))
            a[5, c] = odd
            blocks.append(a)
    for a in blocks:
        got = _block_trig(a)
        s, co = np.empty(3 * LANES), np.empty(3 * LANES)
        trig.sin_into(a.ravel(), s)
        trig.cos_into(a.ravel(), co)
        want = np.stack([co, s], axis=1).reshape(LANES, 6)  # per lane: cos, sin of each angle in turn
        scalar = np.array([trig.sincos_call(v)[::-1] for v in a.ravel()]).reshape(LANES, 6)
        for g in got:
            assert np.array_equal(g, want, equal_nan=True), a
            assert np.array_equal(np.signbit(g), np.signbit(want)), a
            assert np.array_equal(g, scalar, equal_nan=True), a
    assert np.isnan(_block_trig(blocks[-1])[0, 5, 4:]).all()  # -inf's sincos is nan, the rest flies on


def test_the_reduction_free_sincos_is_the_full_one_below_the_threshold():
    """sincos_small on 10^5 arguments below 0.785 rad (and the edges) has sincos's bits."""
    import numba

    @numba.njit(error_model="numpy")
    def small_into(x, s, c):
        for i in range(x.shape[0]):
            s[i], c[i] = trig.sincos_small(x[i])

    rng = np.random.default_rng(26)
    edge = trig._NO_REDUCTION
    x = np.concatenate([rng.uniform(-edge, edge, 100_000), rng.uniform(-1e-8, 1e-8, 1000),
                        [np.nextafter(edge, 0.0), -np.nextafter(edge, 0.0), 0.0, -0.0, 5e-324, -5e-324]])
    assert np.all([trig.below_reduction(v) for v in x[-6:]]) and not trig.below_reduction(edge)
    assert not trig.below_reduction(np.nan) and not trig.below_reduction(np.inf)
    s, c, s0, c0 = (np.empty_like(x) for _ in range(4))
    small_into(x, s, c)
    trig.sin_into(x, s0)
    trig.cos_into(x, c0)
    assert np.array_equal(s, s0) and np.array_equal(c, c0)
    assert np.array_equal(np.signbit(s), np.signbit(s0))


def test_the_first_range_forms_have_the_blended_bits():
    """atan2_small_of and asin_small (a block whose lanes all lie in the first range computes
    only that range) give the bits of the blended atan2 and asin wherever the block's test
    (|y / x| < ATAN_SMALL, |x| < ASIN_SMALL) admits them: every quadrant, up to the edge from
    below, signed zeros, tiny and subnormal quotients; nan and the edge itself fail the test."""
    rng = np.random.default_rng(25)
    edge = trig.ATAN_SMALL
    ratio = np.concatenate([rng.uniform(0.0, edge, 100_000), np.nextafter(edge, 0.0) * (1.0 - rng.uniform(0, 1e-12, 200)),
                            [np.nextafter(edge, 0.0), 0.0, 5e-324], 10.0 ** rng.uniform(-300, -1, 2000)])
    x = rng.uniform(0.1, 20.0, ratio.size)
    y = ratio * x
    signs = rng.integers(0, 4, ratio.size)
    y = np.where(signs & 1, -y, y)
    x = np.where(signs & 2, -x, x)
    ys = np.concatenate([y, [0.0, -0.0, 0.0, -0.0, 1e-300, -1e-300]])
    xs = np.concatenate([x, [1.0, 1.0, -1.0, -1.0, 1.0, -1e10]])
    admitted = np.abs(ys / xs) < trig.ATAN_SMALL
    assert np.all(admitted)
    blended, small = np.empty_like(xs), np.empty_like(xs)
    trig.atan2_into(ys, xs, blended)
    trig.atan2_small_into(ys, xs, small)
    assert np.array_equal(blended, small) and np.array_equal(np.signbit(blended), np.signbit(small))
    # the block's test refuses what the first range does not cover
    assert not np.any(np.abs(np.array([edge, np.nan, 1.0, np.inf])) < trig.ATAN_SMALL)

    e = trig.ASIN_SMALL
    x = np.concatenate([rng.uniform(-e, e, 100_000), [np.nextafter(e, 0.0), -np.nextafter(e, 0.0), 0.0, -0.0, 1e-300,
                                                      -5e-324], 10.0 ** rng.uniform(-300, -1, 2000)])
    assert np.all(np.abs(x) < trig.ASIN_SMALL)
    blended, small = np.empty_like(x), np.empty_like(x)
    trig.asin_into(x, blended)
    trig.asin_small_into(x, small)
    assert np.array_equal(blended, small) and np.array_equal(np.signbit(blended), np.signbit(small))
    assert not np.any(np.abs(np.array([e, np.nan, -e])) < trig.ASIN_SMALL)
