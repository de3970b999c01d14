"""The outer laws (:mod:`quadlaw.control.laws`) on one lane of a block, three channels at a
time: values from the ``le`` field into ``lu``, jets from ``je`` into ``ju``
(:mod:`.block`). Each law's operations are those of its module (``pd``, ``backstepping``,
``smc``), in the same order, with ``sat``, ``jsat`` and ``jabs`` as blends. The kernel
chooses the law once per block (every vehicle of a vector flight has the same law codes:
:func:`.kernel.covers`), so a lane loop holds one law and no branch.
"""

from __future__ import annotations

from ..._jit import njit_inline
from ...control.laws import CHAN_SIZE, backstepping, pd, smc
from ...control.layout import G_CHAN
from .block import F_GAINS, F_JE, F_JU, F_LE, F_LU, LANES
from .jets import jabs, jadd, jmul, jsat, jscale, jsub

L = LANES


@njit_inline
def _sat(x: float) -> float:
    """``laws.base.sat``: clip(x, -1, 1) (eq. (22), E9)."""
    return min(1.0, max(-1.0, x))


@njit_inline
def _gain(w, l: int, chan: int, offset: int) -> float:
    """Parameter ``offset`` of channel ``chan``'s law (x y z phi theta psi = 0 .. 5)."""
    return w[(F_GAINS + G_CHAN + chan * CHAN_SIZE + offset) * L + l]


@njit_inline
def _inputs(w, l: int, c: int):
    """(e1, e2, s_d'') of the c-th channel of a value call."""
    return w[(F_LE + c) * L + l], w[(F_LE + 3 + c) * L + l], w[(F_LE + 6 + c) * L + l]


@njit_inline
def _jet_inputs(w, l: int, c: int):
    """The (e1, e2, s_d'') jets of channel c of a jet call."""
    q = F_JE + 3 * c
    e1 = (w[q * L + l], w[(q + 1) * L + l], w[(q + 2) * L + l])
    q += 9
    e2 = (w[q * L + l], w[(q + 1) * L + l], w[(q + 2) * L + l])
    q += 9
    return e1, e2, (w[q * L + l], w[(q + 1) * L + l], w[(q + 2) * L + l])


@njit_inline
def _put_jet(w, l: int, c: int, u) -> None:
    q = F_JU + 3 * c
    w[q * L + l], w[(q + 1) * L + l], w[(q + 2) * L + l] = u[0], u[1], u[2]


# -- values: u for channels chan0 .. chan0 + 2 -------------------------------------------------


@njit_inline
def _pd_value(w, l: int, c: int, chan: int) -> None:
    """``pd.value`` on the c-th channel of a value call (law channel ``chan``)."""
    e1, e2, sdd = _inputs(w, l, c)
    kp, kv = _gain(w, l, chan, pd.KP), _gain(w, l, chan, pd.KV)
    w[(F_LU + c) * L + l] = sdd - kp * e1 - kv * e2


@njit_inline
def pd_values(w, l: int, chan0: int) -> None:
    """``pd.value``: u = s_d'' - kp e1 - kv e2 (eqs. (13)-(15)). The channels written out, not
    a loop: a loop over them would be the innermost loop, and LLVM vectorizes only that one
    (the lane loop around it then stays scalar)."""
    _pd_value(w, l, 0, chan0)
    _pd_value(w, l, 1, chan0 + 1)
    _pd_value(w, l, 2, chan0 + 2)


@njit_inline
def backstepping_values(w, l: int, chan0: int) -> None:
    """``backstepping.value`` (eqs. (20)-(26), E9-E11)."""
    for c in range(3):
        e1, e2, sdd = _inputs(w, l, c)
        ch = chan0 + c
        cc, kappa = _gain(w, l, ch, backstepping.C), _gain(w, l, ch, backstepping.KAPPA)
        eta = _gain(w, l, ch, backstepping.DELTA) + _gain(w, l, ch, backstepping.ETA_O)
        zeta = e2 + cc * e1
        w[(F_LU + c) * L + l] = (sdd - (1.0 + cc * kappa) * e1 - (cc + kappa) * e2
                                 - eta * _sat(eta * zeta / _gain(w, l, ch, backstepping.EPS)))


@njit_inline
def smc_values(w, l: int, chan0: int) -> None:
    """``smc.value``, as printed (eqs. (27)-(30), E12): u = -beta sat(S / eps)."""
    for c in range(3):
        e1, e2, sdd = _inputs(w, l, c)
        ch = chan0 + c
        alpha = _gain(w, l, ch, smc.ALPHA)
        S = alpha * e1 + e2
        beta = abs(alpha * e2 - sdd) + _gain(w, l, ch, smc.DELTA) + _gain(w, l, ch, smc.BETA_O)
        w[(F_LU + c) * L + l] = -beta * _sat(S / _gain(w, l, ch, smc.EPS))


@njit_inline
def smc_eq_values(w, l: int, chan0: int) -> None:
    """``smc.value_eq``: u = s_d'' - alpha e2 - (Delta + beta_o) sat(S / eps)."""
    for c in range(3):
        e1, e2, sdd = _inputs(w, l, c)
        ch = chan0 + c
        alpha = _gain(w, l, ch, smc.ALPHA)
        S = alpha * e1 + e2
        w[(F_LU + c) * L + l] = (sdd - alpha * e2 - (_gain(w, l, ch, smc.DELTA) + _gain(w, l, ch, smc.BETA_O))
                                 * _sat(S / _gain(w, l, ch, smc.EPS)))


# -- jets: x y z ----------------------------------------------------------------------------------


@njit_inline
def pd_jets(w, l: int) -> None:
    """``pd.jet``."""
    for c in range(3):
        e1, e2, sdd = _jet_inputs(w, l, c)
        kp, kv = _gain(w, l, c, pd.KP), _gain(w, l, c, pd.KV)
        _put_jet(w, l, c, jsub(jsub(sdd, jscale(kp, e1)), jscale(kv, e2)))


@njit_inline
def backstepping_jets(w, l: int) -> None:
    """``backstepping.jet``."""
    for c in range(3):
        e1, e2, sdd = _jet_inputs(w, l, c)
        cc, kappa = _gain(w, l, c, backstepping.C), _gain(w, l, c, backstepping.KAPPA)
        eta = _gain(w, l, c, backstepping.DELTA) + _gain(w, l, c, backstepping.ETA_O)
        zeta = jadd(e2, jscale(cc, e1))
        lin = jsub(jsub(sdd, jscale(1.0 + cc * kappa, e1)), jscale(cc + kappa, e2))
        _put_jet(w, l, c, jsub(lin, jscale(eta, jsat(jscale(eta / _gain(w, l, c, backstepping.EPS), zeta)))))


@njit_inline
def smc_jets(w, l: int) -> None:
    """``smc.jet``."""
    for c in range(3):
        e1, e2, sdd = _jet_inputs(w, l, c)
        alpha = _gain(w, l, c, smc.ALPHA)
        S = jadd(jscale(alpha, e1), e2)
        sat_s = jsat(jscale(1.0 / _gain(w, l, c, smc.EPS), S))
        b = jabs(jsub(jscale(alpha, e2), sdd))
        beta = (b[0] + _gain(w, l, c, smc.DELTA) + _gain(w, l, c, smc.BETA_O), b[1], b[2])
        _put_jet(w, l, c, jscale(-1.0, jmul(beta, sat_s)))


@njit_inline
def smc_eq_jets(w, l: int) -> None:
    """``smc.jet_eq``."""
    for c in range(3):
        e1, e2, sdd = _jet_inputs(w, l, c)
        alpha = _gain(w, l, c, smc.ALPHA)
        S = jadd(jscale(alpha, e1), e2)
        sat_s = jsat(jscale(1.0 / _gain(w, l, c, smc.EPS), S))
        _put_jet(w, l, c, jsub(jsub(sdd, jscale(alpha, e2)),
                               jscale(_gain(w, l, c, smc.DELTA) + _gain(w, l, c, smc.BETA_O), sat_s)))
