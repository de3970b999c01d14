"""Simulation: the compiled RK4 loop, its options and results."""

from .options import DivergenceBounds, Measurement
from .result import Reason, SimResult, Status
from .simulate import simulate

__all__ = ["simulate", "SimResult", "Status", "Reason", "DivergenceBounds", "Measurement"]
