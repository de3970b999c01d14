"""Shared fixtures: an independent rigid-body reference written here, not imported."""

from __future__ import annotations

import signal

import numpy as np
import pytest

import quadlaw

# A suite started in the background of a non-interactive shell (`pytest &`, nohup) inherits
# SIGINT ignored (POSIX), and Python keeps it ignored: the Ctrl-C tests need Python's own
# handler, here and in the processes they start (a Python handler is the default after exec).
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)

# The files that take longest (docs/testing.md), handed out first: pytest-xdist gives a file
# to the next free process in collection order (`--no-loadscope-reorder` in pyproject), so a
# long file started last would keep one process busy while the others have finished.
SLOW_FIRST = ("test_interrupt.py", "test_paper.py", "test_studies_faults.py", "test_cache_faults.py",
              "test_jit.py", "test_docs_examples.py", "test_vector_kernel.py", "test_controllers.py",
              "test_feedforward.py", "test_studies.py", "test_extending.py")


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """The SLOW_FIRST files first, the rest in their order (within a file, the file's order)."""
    rank = {name: k for k, name in enumerate(SLOW_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))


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
