"""A warm start loads only what a flight needs: numba's registries load without the
``scipy.linalg`` import of its BLAS probe (``quadlaw._jit.load_registries``), and BLAS still
works where numba compiles a BLAS call."""

from __future__ import annotations

import subprocess
import sys

import quadlaw

CHILD = r"""
import sys
import numpy as np
import numba
import quadlaw
quadlaw.simulate(quadlaw.preset("paper"), "fl-pd", "hover", duration=0.01, save_every=0)
import numba.np.arraymath as arraymath
import numba.np.linalg as linalg
print("scipy.linalg" in sys.modules, arraymath._HAVE_BLAS, arraymath.ensure_blas is linalg.ensure_blas)
dot = numba.njit(lambda a, b: np.dot(a, b))  # a BLAS call: numba's own check runs, scipy loads
print(dot(np.arange(3.0), np.arange(3.0)), "scipy.linalg" in sys.modules)
"""


def test_a_flight_loads_numba_without_scipy_linalg_and_blas_still_works():
    quadlaw.simulate(quadlaw.preset("paper"), "fl-pd", "hover", duration=0.01, save_every=0)  # warms the cache
    out = subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    first, second = out.stdout.split("\n")[:2]
    assert first == "False True True", out.stdout  # no scipy.linalg; np.dot may use BLAS; probe restored
    assert second == "5.0 True", out.stdout
