"""Template: a reference of your own (an Archimedean spiral), checked, registered and flown.

    python examples/extending/my_reference.py

A reference maps time t (s) to an array (4, 5): rows x y z psi, columns the value and its first
four time derivatives (yaw: up to its second derivative, columns 3 and 4 zero). Implement
``_evaluate`` for a 1-D array of times (the base class's ``evaluate`` validates t and handles
scalars), ``duration_hint`` and ``describe``; ``initial_state`` and ``breaks`` have defaults.
"""

from __future__ import annotations

import dataclasses
import math
from typing import ClassVar

import numpy as np

import quadlaw
from quadlaw.errors import check_finite, check_nonnegative, check_positive
from quadlaw.references import Reference
from quadlaw.registry import REFERENCES


@dataclasses.dataclass(frozen=True)
class Spiral(Reference):
    """Counter-clockwise Archimedean spiral at constant height and yaw.

    ``x = r(t) cos(w t)``, ``y = r(t) sin(w t)``, ``r(t) = radius + growth t``, ``w = 2 pi f``;
    ``radius`` (m, >= 0) at t = 0, ``growth`` (m/s), ``frequency`` f (Hz, > 0), ``height`` (m),
    ``yaw`` (rad).
    """

    name: ClassVar[str] = "spiral"
    radius: float = 0.5
    growth: float = 0.1
    frequency: float = 0.2
    height: float = 1.0
    yaw: float = 0.0

    def __post_init__(self) -> None:
        # bad input is a ParameterError naming the field: "frequency must be > 0 Hz, got 0"
        check_nonnegative("radius", self.radius, "m")
        check_finite("growth", self.growth)
        check_positive("frequency", self.frequency, "Hz")
        check_finite("height", self.height)
        check_finite("yaw", self.yaw)

    def _evaluate(self, t: np.ndarray) -> np.ndarray:
        """(len(t), 4, 5). With c_k = d^k cos(w t)/dt^k = w^k cos(w t + k pi/2) and r'' = 0,
        Leibniz gives d^k (r cos)/dt^k = r c_k + k r' c_(k-1) (the same with sin)."""
        w = 2.0 * math.pi * self.frequency
        k = np.arange(5)
        phase = w * t[:, None] + k * (math.pi / 2.0)
        c, s = np.cos(phase) * w**k, np.sin(phase) * w**k  # (n, 5): c_k, s_k
        c_prev = np.roll(c, 1, axis=1)  # c_(k-1); its k = 0 column is multiplied by 0 below
        s_prev = np.roll(s, 1, axis=1)
        r = (self.radius + self.growth * t)[:, None]
        out = np.zeros((t.size, 4, 5))
        out[:, 0, :] = r * c + k * self.growth * c_prev
        out[:, 1, :] = r * s + k * self.growth * s_prev
        out[:, 2, 0] = self.height
        out[:, 3, 0] = self.yaw
        return out

    def initial_state(self) -> np.ndarray:
        """At rest at the spiral's start (the default; override to start elsewhere, and then
        set ``starts_on_reference = False`` on the class)."""
        x = np.zeros(12)
        x[0:3] = self.evaluate(0.0)[0:3, 0]
        x[5] = self.yaw
        return x

    def duration_hint(self) -> float:
        return 2.0 / self.frequency  # two turns

    def describe(self) -> str:
        return (f"{self.name} from r={self.radius:g} m growing {self.growth:g} m/s, "
                f"f={self.frequency:g} Hz, height {self.height:g} m")


# Registered by name, a scenario file can use it: [reference] name = "spiral" (once this
# module is imported). Registering a name twice is an error.
REFERENCES.register(Spiral.name, Spiral, "Archimedean spiral at constant height (example)")


def main() -> quadlaw.SimResult:
    ref = Spiral()
    quadlaw.check_reference(ref)  # shapes, finiteness, derivative columns, initial state
    result = quadlaw.simulate(quadlaw.preset("paper"), "fl-pd", ref, save_every=10)
    print(ref.describe())
    print(result.summary(), f"rmse {result.metrics['rmse'][0]:.4f} m")
    return result


if __name__ == "__main__":
    main()
