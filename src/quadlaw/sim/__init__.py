"""Simulation: the compiled RK4 stepping kernel, the stepping object, options and results."""

from .events import Event
from .flight import Flight
from .options import DivergenceBounds, Floor, Measurement
from .result import Reason, SimResult, Status
from .result_file import Decimation
from .simulate import simulate
from .stepping import Simulation

__all__ = ["simulate", "Simulation", "Flight", "SimResult", "Status", "Reason", "DivergenceBounds", "Floor", "Measurement", "Event",
           "Decimation"]
