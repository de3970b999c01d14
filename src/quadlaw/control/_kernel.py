"""Compiled controller step: the one dispatch point over the built-in families.

The families' compiled code lives in :mod:`quadlaw.control.families` (one module per
family), the outer laws in :mod:`quadlaw.control.laws`; the names below are re-exported so
that the simulator, the public functions of :mod:`quadlaw.control` and the tests import them
from one place. Layout constants: ``layout.py``.
"""

from __future__ import annotations

import numpy as np

from .._jit import njit_borrow
from ..kinematics import euler_trig
from .families.base import G_FAMILY
from .families.cascade import (
    FAMILY_SMALL_ANGLE,
    _filter_update,
    _position_chain,
    attitude_rates,
    attitude_reference_derivatives,
    cascade_step,
    wrap_angle,
)
from .families.fl import invert_thrust_attitude, invert_thrust_attitude_cs, invert_torque, invert_torque_cs
from .families.limits import limit_acceleration, limit_acceleration_jet
from .families.se3 import CODE as FAMILY_SE3
from .families.se3 import WM_SIZE, WS_SIZE, _se3_step
from .families.small_angle import small_angle_attitude_cs
from .laws import outer_law, outer_law_jet, sat


@njit_borrow
def controller_step(
    gains: np.ndarray, pn: np.ndarray, t: float, s: np.ndarray, r: np.ndarray,
    cstate: np.ndarray, wrench: np.ndarray, aux: np.ndarray, ws: np.ndarray, wm: np.ndarray,
) -> None:
    """One control sample of any built-in family: write the commanded wrench (4,) and
    diagnostics aux (AUX_SIZE,).

    gains: gains vector (``layout.GAINS_LAYOUTS``); pn: the controller's nominal packed
    parameters; s: (12,) state as measured; r: (4, 5) reference at t; cstate: controller
    state (C_SIZE,); ws: (WS_SIZE,) and wm: (WM_SIZE, 3, 3) scratch. (The simulator calls the
    family's own step, so that a flight compiles only the family it flies.)
    """
    if int(gains[G_FAMILY]) == FAMILY_SE3:
        _se3_step(gains, pn, s, r, wrench, aux, ws, wm)
    else:
        cascade_step(gains, pn, t, s, r, cstate, wrench, aux, euler_trig(s))


__all__ = [
    "FAMILY_SMALL_ANGLE",
    "WM_SIZE",
    "WS_SIZE",
    "_filter_update",
    "_position_chain",
    "_se3_step",
    "attitude_rates",
    "attitude_reference_derivatives",
    "cascade_step",
    "controller_step",
    "invert_thrust_attitude",
    "invert_thrust_attitude_cs",
    "invert_torque",
    "invert_torque_cs",
    "limit_acceleration",
    "limit_acceleration_jet",
    "outer_law",
    "outer_law_jet",
    "sat",
    "small_angle_attitude_cs",
    "wrap_angle",
]
