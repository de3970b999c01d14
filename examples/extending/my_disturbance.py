"""Template: a disturbance of your own (a beat on one channel), checked, registered and flown.

    python examples/extending/my_disturbance.py

A disturbance adds accelerations to the six channels of eqs. (16)-(17),
``[x'' y'' z'' (m/s^2), phi'' theta'' psi'' (rad/s^2)]``, inside the compiled loop. It does not
compute them in Python: ``terms`` returns compiled terms (``Term(kind, prm)``: a kind code and a
parameter table of shape (1 or n_vehicles, L)), and the loop sums the terms of every
disturbance. The simplest way to a new one is to combine the terms of existing disturbances,
as here; ``bound()`` states the true hard bound that a robust law's ``Delta`` must cover.
"""

from __future__ import annotations

import dataclasses
import math
from typing import ClassVar

import numpy as np

import quadlaw
from quadlaw.disturbances import Disturbance, SinusoidDelta, Term, channel_index
from quadlaw.errors import check_finite, check_positive
from quadlaw.registry import DISTURBANCES


@dataclasses.dataclass(frozen=True)
class Beat(Disturbance):
    """Two sines of close frequencies on one channel: a slowly pulsing disturbance.

    ``delta_channel = amplitude (sin(2 pi frequency t) + sin(2 pi (frequency + beat) t))``,
    which swells and fades with period 1 / ``beat`` s; ``amplitude`` in channel units,
    ``frequency`` and ``beat`` in Hz (> 0). Hard bound: 2 |amplitude|.
    """

    channel: str = "z"
    amplitude: float = 0.5
    frequency: float = 1.0
    beat: float = 0.1
    name: ClassVar[str] = "beat"

    def __post_init__(self) -> None:
        channel_index(self.channel)  # a ParameterError naming the channel if unknown
        check_finite("amplitude", self.amplitude)
        check_positive("frequency", self.frequency, "Hz")
        check_positive("beat", self.beat, "Hz")

    def _parts(self) -> list[Disturbance]:
        return [
            SinusoidDelta(self.channel, self.amplitude, self.frequency),
            SinusoidDelta(self.channel, self.amplitude, self.frequency + self.beat),
        ]

    def terms(self, n_vehicles, rngs, params) -> list[Term]:
        # rngs: one numpy Generator per vehicle (draw per-vehicle randomness from rngs[i] and
        # return an (n_vehicles, L) table); params: each vehicle's QuadParams
        return [term for part in self._parts() for term in part.terms(n_vehicles, rngs, params)]

    def bound(self) -> np.ndarray:
        return sum(part.bound() for part in self._parts())

    def describe(self) -> str:
        return (f"{self.channel}'' += {self.amplitude:g} (sin(2 pi {self.frequency:g} t) + "
                f"sin(2 pi {self.frequency + self.beat:g} t))")


# Registered by name, a scenario file can use it: [[disturbance]] name = "beat" (once this
# module is imported). Registering a name twice is an error.
DISTURBANCES.register(Beat.name, Beat, "two close sines on one channel, a pulsing disturbance (example)")


def main() -> quadlaw.SimResult:
    params = quadlaw.preset("paper")
    beat = Beat()
    quadlaw.check_disturbance(beat, params)  # shape, finiteness, bound, determinism, a flight
    t = np.linspace(0.0, 10.0, 5)
    expected = beat.amplitude * (np.sin(2 * math.pi * beat.frequency * t)
                                 + np.sin(2 * math.pi * (beat.frequency + beat.beat) * t))
    assert np.allclose(beat.evaluate(t, np.zeros(12), params)[:, 2], expected)
    result = quadlaw.simulate(params, "fl-smc", "hover", beat, duration=10.0, save_every=10)
    print(beat.describe())
    print(result.summary(), f"max error {result.metrics['max_error'][0]:.4f} m")
    return result


if __name__ == "__main__":
    main()
