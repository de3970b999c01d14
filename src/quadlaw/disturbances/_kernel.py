"""Compiled evaluation of the plant's disturbance terms (unknown to the controller).

A batch carries ``kinds`` (n_terms,) int64, ``offsets`` (n_terms,) int64 and a parameter table
``prm`` (n_vehicles or 1, L) float64; term j of vehicle i reads ``prm[i, offsets[j]:]``. Every
term adds accelerations to the six second-order channels of eqs. (16)-(17),
``out = [x'' y'' z'' (m/s^2), phi'' theta'' psi'' (rad/s^2)]``.

Kinds and their parameter layouts:

* ``KIND_CONSTANT``  (6 values)
* ``KIND_STEP``      (t_on, 6 values): zero before t_on
* ``KIND_SINUSOID``  (channel, amplitude, frequency Hz, phase rad, t_on): A sin(2 pi f t + phase)
* ``KIND_STATE_SINE`` (channel, state index, amplitude, wavenumber, phase):
  A sin(k * state[index] + phase); the paper's figure 7 disturbance is ``z'' += sin(x)``
* ``KIND_SUM_OF_SINES`` (channel, K, K x (amplitude, omega rad/s, phase)): band-limited random
  signal whose hard bound is the sum of the |amplitudes|
* ``KIND_WIND_DRAG`` (wind (3), gust amplitude (3), gust start, gust length, K,
  then for each world axis K x (amplitude, omega, phase)): air velocity
  ``w(t) = mean + (1 - cos) gust + sum of cosines`` in the world frame, acting through the
  plant's linear drag: ``a = -R diag(drag) R^T (v - w) / m``.
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import njit_internal
from ..model import _rotation_into
from ..params import P_DRAG, P_MASS

KIND_CONSTANT = 1
KIND_STEP = 2
KIND_SINUSOID = 3
KIND_STATE_SINE = 4
KIND_SUM_OF_SINES = 5
KIND_WIND_DRAG = 6
DIST_SCRATCH = 9


@njit_internal
def wind_velocity(prm: np.ndarray, o: int, t: float, out: np.ndarray) -> None:
    """World-frame air velocity (3,) m/s of a KIND_WIND_DRAG term starting at prm[o]."""
    t0, length = prm[o + 6], prm[o + 7]
    gust = 0.0
    if length > 0.0 and t0 <= t <= t0 + length:
        gust = 0.5 * (1.0 - math.cos(2.0 * math.pi * (t - t0) / length))
    K = int(prm[o + 8])
    for a in range(3):
        w = prm[o + a] + gust * prm[o + 3 + a]
        base = o + 9 + a * 3 * K
        for k in range(K):
            q = base + 3 * k
            w += prm[q] * math.cos(prm[q + 1] * t + prm[q + 2])
        out[a] = w


@njit_internal
def disturbance_into(
    kinds: np.ndarray, offsets: np.ndarray, prm: np.ndarray, t: float, s: np.ndarray,
    p: np.ndarray, out: np.ndarray, ws: np.ndarray, R: np.ndarray,
) -> None:
    """Sum of the terms' channel accelerations at time t (s) and plant state s (12,).

    p: the plant's packed parameters; ws: (DIST_SCRATCH,) and R: (3, 3) scratch arrays.
    """
    for c in range(6):
        out[c] = 0.0
    for j in range(kinds.shape[0]):
        kind, o = kinds[j], offsets[j]
        if kind == KIND_CONSTANT:
            for c in range(6):
                out[c] += prm[o + c]
        elif kind == KIND_STEP:
            if t >= prm[o]:
                for c in range(6):
                    out[c] += prm[o + 1 + c]
        elif kind == KIND_SINUSOID:
            if t >= prm[o + 4]:
                out[int(prm[o])] += prm[o + 1] * math.sin(2.0 * math.pi * prm[o + 2] * t + prm[o + 3])
        elif kind == KIND_STATE_SINE:
            out[int(prm[o])] += prm[o + 2] * math.sin(prm[o + 3] * s[int(prm[o + 1])] + prm[o + 4])
        elif kind == KIND_SUM_OF_SINES:
            K = int(prm[o + 1])
            acc = 0.0
            for k in range(K):
                q = o + 2 + 3 * k
                acc += prm[q] * math.sin(prm[q + 1] * t + prm[q + 2])
            out[int(prm[o])] += acc
        elif kind == KIND_WIND_DRAG:
            w, va, fb = ws[0:3], ws[3:6], ws[6:9]
            wind_velocity(prm, o, t, w)
            _rotation_into(s[3], s[4], s[5], R)
            for a in range(3):
                va[a] = s[6 + a] - w[a]
            # body-frame air velocity, drag force in body frame, back to world
            for b in range(3):
                vb = R[0, b] * va[0] + R[1, b] * va[1] + R[2, b] * va[2]
                fb[b] = -p[P_DRAG + b] * vb
            m = p[P_MASS]
            for a in range(3):
                out[a] += (R[a, 0] * fb[0] + R[a, 1] * fb[1] + R[a, 2] * fb[2]) / m
