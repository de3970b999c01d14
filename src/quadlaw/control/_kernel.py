"""The built-in families' compiled code, re-exported from one place.

Each family's step is called through its function pointer (``Family.step_function()``,
:mod:`quadlaw.control.step`): the family registry is the one dispatch point. The families'
code lives in :mod:`quadlaw.control.families` (one module per family), the outer laws in :mod:`quadlaw.control.laws`; the names below are re-exported so
that the simulator, the public functions of :mod:`quadlaw.control` and the tests import them
from one place. Layout constants: ``layout.py``.
"""

from __future__ import annotations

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


__all__ = [
    "FAMILY_SE3",
    "FAMILY_SMALL_ANGLE",
    "WM_SIZE",
    "WS_SIZE",
    "_filter_update",
    "_position_chain",
    "_se3_step",
    "attitude_rates",
    "attitude_reference_derivatives",
    "cascade_step",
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
