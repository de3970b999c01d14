"""Template: the smallest complete outer law (not registered; copy this file to add one).

Here a PD law on the composite error ``z = e2 + lam e1``: u = s_d'' - k z, whose closed loop
``e1'' + (k + lam) e1' + k lam e1 = 0`` has its poles at -k and -lam. To ship a law:

1. copy this module, declare its per-channel ``PARAMS`` by name and write ``value`` and
   ``jet`` (the same law carried through jets; :mod:`quadlaw.control._jets`);
2. register it: ``LAW = LAWS.register(OuterLaw(<free code>, "<name>", PARAMS, value, jet, "<summary>"))``;
3. import it in ``laws/__init__.py`` and add its branch to ``outer_law`` and ``outer_law_jet``;
4. give a controller a ``position_law``/``attitude_law`` of its code and its
   ``_channel_params`` by the names of ``PARAMS``.

``tests/test_controllers.py`` then checks its jet against finite differences of its value and,
through the controllers that fly it, the closed-loop attitude derivatives. It runs the same
check on this template.
"""

from __future__ import annotations

import numpy as np

from ..._jit import njit_borrow
from ...layout import Field, Layout
from .._jets import Jet, jadd, jscale, jsub

PARAMS = Layout(
    "template",
    [
        Field("k", 1, "1/s", "gain on the composite error z = e2 + lam e1"),
        Field("lam", 1, "1/s", "composite-error pole"),
    ],
)
K, LAM = PARAMS.offset("k"), PARAMS.offset("lam")


@njit_borrow
def value(gains: np.ndarray, k: int, e1: float, e2: float, sdd_d: float) -> float:
    return sdd_d - gains[k + K] * (e2 + gains[k + LAM] * e1)


@njit_borrow
def jet(gains: np.ndarray, k: int, e1: Jet, e2: Jet, sdd_d: Jet) -> Jet:
    return jsub(sdd_d, jscale(gains[k + K], jadd(e2, jscale(gains[k + LAM], e1))))
