"""Disturbances and unmodelled dynamics acting in the plant (eqs. 16-17 and beyond)."""

from .base import Disturbance, Term, channel_index, combine
from .channels import ConstantDelta, SinusoidDelta, StateSineDelta, StepDelta
from .random import BandLimitedRandomDelta
from .wind import ConstantWind, DrydenWind, Gust, RotorDrag

__all__ = [
    "Disturbance",
    "Term",
    "channel_index",
    "combine",
    "ConstantDelta",
    "StepDelta",
    "SinusoidDelta",
    "StateSineDelta",
    "BandLimitedRandomDelta",
    "ConstantWind",
    "Gust",
    "DrydenWind",
    "RotorDrag",
]
