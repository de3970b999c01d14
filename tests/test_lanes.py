"""quadlaw.symbolic.lanes: the C loop over 8 lanes is CasADi's own evaluation of the step, bit
for bit, with its sums, first and last samples and peaks."""

from __future__ import annotations

import numpy as np
import pytest

ca = pytest.importorskip("casadi")
lanes = pytest.importorskip("quadlaw.symbolic.lanes")

import quadlaw

pytestmark = pytest.mark.skipif(lanes.compiler() is None, reason="no C compiler for the lane loops")


def _step() -> ca.Function:
    """A step with every form the emitter writes: arithmetic, comparisons and logic, if_else
    (a NaN in the branch not taken), CasADi's sign (0 stays 0), the lane-wise library calls and
    a sin and cos of one argument (one sincos)."""
    x, a, b = ca.SX.sym("x", 3), ca.SX.sym("a", 2), ca.SX.sym("b", 2)
    guarded = ca.if_else(x[2] > 0, ca.sqrt(ca.if_else(x[2] > 0, x[2], -1.0)), -x[2] / 3.0)
    logic = ca.logic_and(x[0] < a[0], ca.logic_not(x[1] >= 0.2)) + ca.logic_or(x[0] == a[1], x[1] != b[0])
    lib = (ca.sin(x[0]) * ca.cos(a[0]) + ca.cos(x[1]) - ca.sin(x[1]) * x[2] + ca.atan2(x[1], a[1] + 2.5) + ca.asin(ca.tanh(x[2])) + ca.exp(-ca.fabs(x[0]))
           + ca.fmin(x[0], b[1]) - ca.fmax(x[1], b[0]) + ca.floor(3 * x[2]) + ca.ceil(x[0]) + ca.sign(ca.floor(x[1]))
           + ca.log(1 + x[0] ** 2) + x[1] ** 3 + ca.power(1.5 + ca.fabs(x[2]), a[0]) + 1 / (2 + x[0] ** 2))
    xn = ca.vertcat(x[0] + 1e-2 * lib, 0.99 * x[1] + 1e-2 * guarded * b[0], x[2] - 1e-2 * (logic + a[1]))
    o = ca.vertcat(ca.sumsqr(x), lib, logic, guarded, ca.sign(x[2] - x[2]))
    return ca.Function("f", [x, a, b], [xn, o])


def test_the_lane_loop_is_casadis_evaluation_bit_for_bit():
    f = _step()
    assert "SINCOS(" in lanes.step_source(f)  # sin and cos of x[1] in one call
    loop = lanes.lane_loop(f, (1,), (lanes.Peak(0, (1, 3)), lanes.Peak(2)))
    rng = np.random.default_rng(3)
    n, S = 11, 40  # a full group and a padded one
    x0 = rng.normal(size=(n, 3))
    seq = [rng.normal(size=(S, 2)) for _ in range(n)]
    fixed = rng.normal(size=(n, 2))
    res = loop.run(x0, [fixed], [seq], threads=2)
    for i in range(n):
        x, outs = x0[i], []
        for k in range(S):
            xn, o = f(x, seq[i][k], fixed[i])
            x = np.array(xn).ravel()
            outs.append(np.array(o).ravel())
        outs = np.array(outs)
        np.testing.assert_array_equal(res.state[i], x)
        np.testing.assert_array_equal(res.first[i], outs[0])
        np.testing.assert_array_equal(res.last[i], outs[-1])
        np.testing.assert_allclose(res.total[i], outs.sum(axis=0), rtol=1e-13, atol=1e-13)
        k = int(np.argmax(outs[:, 0]))
        np.testing.assert_array_equal(res.peaks[0][i], outs[k, [0, 1, 3]])
        np.testing.assert_array_equal(res.peaks[1][i], [outs[:, 2].max()])
    assert len({float(v) for v in res.state[:, 0]}) == n  # the lanes are independent flights


def test_refusals():
    x = ca.SX.sym("x")
    with pytest.raises(quadlaw.ParameterError, match="the SX operation OP_ERF has no vector form"):
        lanes.step_source(ca.Function("f", [x], [ca.erf(x)]))
    with pytest.raises(quadlaw.ParameterError, match="must return .the next state, the sample's outputs"):
        lanes.lane_loop(ca.Function("f", [x], [x]), ())
    with pytest.raises(quadlaw.ParameterError, match="sequence: input 3 is not an input"):
        lanes.lane_loop(ca.Function("f", [x], [x, x]), (3,))


def test_the_arrays_are_checked_before_the_c_loop_reads_them():
    f = _step()
    loop = lanes.lane_loop(f, (1,))
    x0, fixed, seq = np.zeros((2, 3)), [np.zeros((2, 2))], [[np.zeros((5, 2))] * 2]
    loop.run(x0, fixed, seq)
    with pytest.raises(quadlaw.ParameterError, match=r"x0 must be \(N >= 1, 3\)"):
        loop.run(np.zeros((2, 4)), fixed, seq)
    with pytest.raises(quadlaw.ParameterError, match="fixed: input 2 must be"):
        loop.run(x0, [np.zeros((2, 1))], seq)
    with pytest.raises(quadlaw.ParameterError, match="sequences: input 1 needs 2 arrays of"):
        loop.run(x0, fixed, [[np.zeros((5, 2)), np.zeros((4, 2))]])
    with pytest.raises(quadlaw.ParameterError, match="fixed and sequences must hold 1 and 1"):
        loop.run(x0, [], seq)
