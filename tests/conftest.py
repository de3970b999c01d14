"""Shared fixtures: an independent rigid-body reference written here, not imported."""

from __future__ import annotations

import numpy as np
import pytest

import quadlaw


@pytest.fixture(scope="session")
def paper() -> quadlaw.QuadParams:
    return quadlaw.preset("paper")


@pytest.fixture(scope="session")
def asymmetric() -> quadlaw.QuadParams:
    """A vehicle with asymmetric, non-diagonal inertia (Jxx != Jyy and products of inertia)."""
    J = np.array([[4.0e-3, 2.0e-4, -1.5e-4], [2.0e-4, 6.5e-3, 3.0e-4], [-1.5e-4, 3.0e-4, 9.0e-3]])
    return quadlaw.QuadParams(
        mass=0.6, inertia=J, arm_length=0.2, k_thrust=3e-6, k_moment=1e-7, name="asym"
    )


class ConstantWrench(quadlaw.PythonController):
    """Open loop: the same wrench for every vehicle and sample."""

    name = "constant"

    def __init__(self, wrench):
        self.wrench = np.asarray(wrench, dtype=float)

    def compute(self, t, state, reference):
        return np.broadcast_to(self.wrench, (state.shape[0], 4)).copy()


@pytest.fixture
def constant_wrench():
    return ConstantWrench
