"""Disturbances as physics: an external force in the world frame, a torque in the body frame.

The model adds them where they act: ``m v_W' += f_W`` and ``J w_B' += tau_B`` (eq. 6). On the
paper's channels (eqs. 16-17) that is ``x'' += f_W / m`` and ``eta'' += R_omega^-1 J^-1 tau_B``
with the plant's mass and inertia, the form both plants integrate.
"""

from __future__ import annotations

import dataclasses
from typing import ClassVar

import numpy as np

from ..errors import ParameterError, check_finite, check_nonnegative, check_vector
from ..registry import DISTURBANCES
from .base import Disturbance, Term
from .kinds import force, torque


def _three(name: str, value: object, unit: str) -> tuple[float, float, float]:
    return check_vector(name, value, 3, unit)  # type: ignore[return-value]


@dataclasses.dataclass(frozen=True)
class ExternalForce(Disturbance):
    """A constant force ``force`` (3,) N in the world frame from ``t_on`` (s): a tether, a
    payload's pull, a push (the plant's mass turns it into accelerations)."""

    force: tuple[float, ...] = (0.5, 0.0, 0.0)
    t_on: float = 0.0
    name: ClassVar[str] = "force"

    def __post_init__(self) -> None:
        object.__setattr__(self, "force", _three("force", self.force, "N"))
        check_nonnegative("t_on", self.t_on, "s")

    def terms(self, n_vehicles, rngs, params) -> list[Term]:
        return [Term(force.CODE, force.KIND.row(t_on=self.t_on, force=self.force)[None])]

    def describe(self) -> str:
        return f"world force {self.force} N from t = {self.t_on:g} s"


@dataclasses.dataclass(frozen=True)
class BodyTorque(Disturbance):
    """A constant torque ``torque`` (3,) N m about the body axes from ``t_on`` (s): an off-centre
    payload, a bent arm, a rotor's failing bearing."""

    torque: tuple[float, ...] = (0.0, 0.0, 0.002)
    t_on: float = 0.0
    name: ClassVar[str] = "torque"

    def __post_init__(self) -> None:
        object.__setattr__(self, "torque", _three("torque", self.torque, "N m"))
        check_nonnegative("t_on", self.t_on, "s")

    def terms(self, n_vehicles, rngs, params) -> list[Term]:
        return [Term(torque.CODE, torque.KIND.row(t_on=self.t_on, torque=self.torque)[None])]

    def describe(self) -> str:
        return f"body torque {self.torque} N m from t = {self.t_on:g} s"

    def bound(self) -> np.ndarray:
        return np.full(6, np.inf)  # through R_omega^-1: unbounded near phi = +-90 deg


DISTURBANCES.register("force", ExternalForce, "a force in the world frame (N), from t_on")
DISTURBANCES.register("torque", BodyTorque, "a torque about the body axes (N m), from t_on")
