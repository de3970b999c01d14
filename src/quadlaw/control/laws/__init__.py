"""Outer laws for one double-integrator channel s'' = u: the registry and the one dispatch point.

Each law lives in its own module (``pd``, ``backstepping``, ``smc``), which declares its
per-channel parameters by name and provides its compiled value and jet (see ``base.py``).
A gains vector holds six channels (x y z phi theta psi) of :data:`CHAN_SIZE` floats each,
the largest law's parameter count; a law reads its parameters at ``gains[k + offset]``.

Adding a law: write its module (PARAMS, value, jet, ``LAWS.register(OuterLaw(code, ...))``),
import it below and add its two branches to :func:`outer_law` and :func:`outer_law_jet`. The
import-time check below refuses a registered law without a branch; the test-suite reads the
branches from this source (each registered code has one, which calls that law's own function:
``tests/test_coded_registry.py``) and runs every registered law's jet against finite
differences of its value.
"""

from __future__ import annotations

import numpy as np

from ..._jit import njit_hot
from .._jets import Jet
from . import backstepping, pd, smc
from .base import LAWS, LawRegistry, OuterLaw, sat

LAW_PD = pd.LAW.code
LAW_BACKSTEPPING = backstepping.LAW.code
LAW_SMC = smc.LAW.code
LAW_SMC_EQ = smc.LAW_EQ.code

CHAN_SIZE = LAWS.channel_size
"""Floats per channel in a gains vector (the largest law's parameter count)."""

_DISPATCHED = (LAW_PD, LAW_BACKSTEPPING, LAW_SMC, LAW_SMC_EQ)  # the branches below, in order
if sorted(_DISPATCHED) != [law.code for law in LAWS]:
    raise ImportError(f"outer_law dispatches codes {_DISPATCHED}, the registry holds {[law.code for law in LAWS]}")

_pd_value, _pd_jet = pd.value, pd.jet
_bs_value, _bs_jet = backstepping.value, backstepping.jet
_smc_value, _smc_jet = smc.value, smc.jet
_smc_eq_value, _smc_eq_jet = smc.value_eq, smc.jet_eq


@njit_hot
def outer_law(law: int, gains: np.ndarray, k: int, e1: float, e2: float, sdd_d: float) -> float:
    """Command u for one channel s'' = u (+ delta), with e1 = s - s_d, e2 = s' - s_d', by the
    law with code ``law``, whose parameters are ``gains[k : k + CHAN_SIZE]``."""
    if law == LAW_PD:
        return _pd_value(gains, k, e1, e2, sdd_d)
    if law == LAW_BACKSTEPPING:
        return _bs_value(gains, k, e1, e2, sdd_d)
    if law == LAW_SMC:
        return _smc_value(gains, k, e1, e2, sdd_d)
    return _smc_eq_value(gains, k, e1, e2, sdd_d)


@njit_hot
def outer_law_jet(law: int, gains: np.ndarray, k: int, e1: Jet, e2: Jet, sdd_d: Jet) -> Jet:
    """Jet of :func:`outer_law`: the command and its first two time derivatives, from the jets
    of e1, e2 and s_d'' (same laws, same parameters)."""
    if law == LAW_PD:
        return _pd_jet(gains, k, e1, e2, sdd_d)
    if law == LAW_BACKSTEPPING:
        return _bs_jet(gains, k, e1, e2, sdd_d)
    if law == LAW_SMC:
        return _smc_jet(gains, k, e1, e2, sdd_d)
    return _smc_eq_jet(gains, k, e1, e2, sdd_d)


__all__ = [
    "CHAN_SIZE",
    "LAWS",
    "LAW_BACKSTEPPING",
    "LAW_PD",
    "LAW_SMC",
    "LAW_SMC_EQ",
    "LawRegistry",
    "OuterLaw",
    "outer_law",
    "outer_law_jet",
    "sat",
]
