"""Simulation: the compiled RK4 loop, its options and results."""

from .options import DivergenceBounds, Measurement
from .result import SimResult
from .simulate import simulate

__all__ = ["simulate", "SimResult", "DivergenceBounds", "Measurement"]
