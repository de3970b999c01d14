"""Geometric tracking on SE(3) (Lee, Leok & McClamroch 2010), z up: the ``se3`` family."""

from __future__ import annotations

import math

import numpy as np

from ..._jit import njit_borrow, njit_pointer
from ..._trig import asin_call, atan2_call, sincos_call
from ...layout import Field, Layout
from ...plant.kinematics import R_WB_trig_into, euler_trig, position_W, velocity_W, w_B_trig
from ...plant.params import P_G, P_J, P_MASS
from .base import (
    AUX_FLAGS,
    AUX_PHI_C,
    AUX_PSI_C,
    AUX_THETA_C,
    FAMILIES,
    G_ACCEL_MAX,
    G_TILT_MAX,
    G_VERT_MIN,
    HEADER,
    Family,
)
from .limits import limit_acceleration

CODE = 2
"""Family code of the geometric SE(3) controller."""

BLOCK = Layout(
    "se3 gains",
    [
        Field("kx", 3, "1/s^2", "position gains per unit mass, x y z"),
        Field("kv", 3, "1/s", "velocity gains per unit mass, x y z"),
        Field("kR", 3, "1/s^2", "attitude gains per unit inertia, body x y z"),
        Field("kw", 3, "1/s", "body-rate gains per unit inertia, body x y z"),
    ],
    start=HEADER.stop,
)
GAINS = HEADER + BLOCK
G_SE3 = BLOCK.start
G_KX, G_KV, G_KR, G_KW = (BLOCK.offset(n) for n in BLOCK.names)

WS_SIZE = 4  # scratch floats a controller step needs
WM_SIZE = 3  # scratch 3x3 matrices a controller step needs: ``np.empty((WM_SIZE, 3, 3))``
# Scratch comes in ready-shaped arrays: a reshape in compiled code costs seconds of compile.


@njit_borrow
def _se3_step(
    gains: np.ndarray, pn: np.ndarray, s: np.ndarray, r: np.ndarray, wrench: np.ndarray,
    aux: np.ndarray, ws: np.ndarray, wm: np.ndarray,
):
    """One control sample of the geometric controller: wrench (4,) and diagnostics aux.

    u = a_d - kx e_x - kv e_v (then the same explicit limits), f_W = m (u + g e3),
    b3_d = f_W/|f_W|, b1 from the desired yaw, T = f_W . b3, M = -kR e_R - kw e_w + w_B x J w_B,
    e_R = vee(R_WD^T R_WB - R_WB^T R_WD)/2, e_w = w_B - R_WB^T R_WD w_D with w_D from the
    reference jerk (D: the desired body frame). Gains are per unit mass/inertia.
    ws: (WS_SIZE,) and wm: (WM_SIZE, 3, 3) scratch.
    """
    _se3_step_trig(gains, pn, s, r, wrench, aux, ws, wm, euler_trig(s))


@njit_borrow
def _se3_step_trig(
    gains: np.ndarray, pn: np.ndarray, s: np.ndarray, r: np.ndarray, wrench: np.ndarray,
    aux: np.ndarray, ws: np.ndarray, wm: np.ndarray, trig: tuple[float, float, float, float, float, float],
):
    """:func:`_se3_step` with the state's :func:`quadlaw.plant.kinematics.euler_trig` given
    (the loop's, which it computed for the plant: the same bits)."""
    m, g = pn[P_MASS], pn[P_G]
    J = pn[P_J : P_J + 9]
    u0 = ws[0:3]
    p_W, v_W = position_W(s), velocity_W(s)
    for j in range(3):
        u0[j] = r[j, 2] - gains[G_KX + j] * (p_W[j] - r[j, 0]) - gains[G_KV + j] * (v_W[j] - r[j, 1])
    ux, uy, uz, flags = limit_acceleration(
        u0[0], u0[1], u0[2], g, gains[G_VERT_MIN], gains[G_TILT_MAX], gains[G_ACCEL_MAX]
    )
    fx, fy, fz = m * ux, m * uy, m * (uz + g)  # f_W, the commanded force in the world frame
    fn = math.sqrt(fx * fx + fy * fy + fz * fz)
    b3x, b3y, b3z = fx / fn, fy / fn, fz / fn
    psi_d = r[3, 0]
    c1y, c1x = sincos_call(psi_d)
    # b2_d = b3_d x b1_c / |.|, b1_d = b2_d x b3_d
    b2x, b2y, b2z = -b3z * c1y, b3z * c1x, b3x * c1y - b3y * c1x
    n2 = math.sqrt(b2x * b2x + b2y * b2y + b2z * b2z)
    b2x, b2y, b2z = b2x / n2, b2y / n2, b2z / n2
    b1x, b1y, b1z = b2y * b3z - b2z * b3y, b2z * b3x - b2x * b3z, b2x * b3y - b2y * b3x
    R_WD = wm[0]  # desired body frame D to world: columns b1_d b2_d b3_d
    R_WD[0, 0], R_WD[1, 0], R_WD[2, 0] = b1x, b1y, b1z
    R_WD[0, 1], R_WD[1, 1], R_WD[2, 1] = b2x, b2y, b2z
    R_WD[0, 2], R_WD[1, 2], R_WD[2, 2] = b3x, b3y, b3z
    R_WB = wm[1]
    R_WB_trig_into(trig, R_WB)  # trig: one set of cos/sin for R_WB and the body rates
    R_BD = wm[2]  # R_WB^T R_WD
    for i in range(3):
        for j in range(3):
            R_BD[i, j] = R_WB[0, i] * R_WD[0, j] + R_WB[1, i] * R_WD[1, j] + R_WB[2, i] * R_WD[2, j]
    # E = R_WD^T R_WB - R_WB^T R_WD = R_BD^T - R_BD; e_R = vee(E) / 2
    eR = (
        0.5 * (R_BD[1, 2] - R_BD[2, 1]),
        0.5 * (R_BD[2, 0] - R_BD[0, 2]),
        0.5 * (R_BD[0, 1] - R_BD[1, 0]),
    )
    wBx, wBy, wBz = w_B_trig(s, trig)
    # Desired body rates from differential flatness (Mellinger & Kumar 2011) with the
    # reference jerk: h = (m / |f_W|) (j - (b3_d . j) b3_d), w_D = (-h . b2_d, h . b1_d, psi_d' b3_d,z).
    jx, jy, jz = r[0, 3], r[1, 3], r[2, 3]
    jb = jx * b3x + jy * b3y + jz * b3z
    hx, hy, hz = (m / fn) * (jx - jb * b3x), (m / fn) * (jy - jb * b3y), (m / fn) * (jz - jb * b3z)
    wD0 = -(hx * b2x + hy * b2y + hz * b2z)
    wD1 = hx * b1x + hy * b1y + hz * b1z
    wD2 = r[3, 1] * b3z
    ew = (
        wBx - (R_BD[0, 0] * wD0 + R_BD[0, 1] * wD1 + R_BD[0, 2] * wD2),
        wBy - (R_BD[1, 0] * wD0 + R_BD[1, 1] * wD1 + R_BD[1, 2] * wD2),
        wBz - (R_BD[2, 0] * wD0 + R_BD[2, 1] * wD1 + R_BD[2, 2] * wD2),
    )
    b3a = (R_WB[0, 2], R_WB[1, 2], R_WB[2, 2])  # actual thrust axis b3 = R_WB e3
    wrench[0] = fx * b3a[0] + fy * b3a[1] + fz * b3a[2]
    hx = J[0] * wBx + J[1] * wBy + J[2] * wBz
    hy = J[3] * wBx + J[4] * wBy + J[5] * wBz
    hz = J[6] * wBx + J[7] * wBy + J[8] * wBz
    ax = -gains[G_KR] * eR[0] - gains[G_KW] * ew[0]
    ay = -gains[G_KR + 1] * eR[1] - gains[G_KW + 1] * ew[1]
    az = -gains[G_KR + 2] * eR[2] - gains[G_KW + 2] * ew[2]
    wrench[1] = J[0] * ax + J[1] * ay + J[2] * az + (wBy * hz - wBz * hy)
    wrench[2] = J[3] * ax + J[4] * ay + J[5] * az + (wBz * hx - wBx * hz)
    wrench[3] = J[6] * ax + J[7] * ay + J[8] * az + (wBx * hy - wBy * hx)
    aux[AUX_PHI_C] = asin_call(min(1.0, max(-1.0, R_WD[2, 1])))
    aux[AUX_THETA_C] = atan2_call(-R_WD[2, 0], R_WD[2, 2])
    aux[AUX_PSI_C] = psi_d
    aux[AUX_FLAGS] = flags


STATE = Layout(
    "se3 scratch",
    [
        Field("scratch_floats", WS_SIZE, "", "scratch of one step (no state is kept between samples)"),
        Field("scratch_matrices", 9 * WM_SIZE, "", "scratch 3x3 matrices of one step, row-major"),
    ],
)
C_WS = STATE.offset("scratch_floats")
C_WM = STATE.offset("scratch_matrices")


@njit_pointer
def step(
    t: float, s: np.ndarray, r: np.ndarray, pn: np.ndarray, gains: np.ndarray,
    cstate: np.ndarray, wrench: np.ndarray, aux: np.ndarray, trig: np.ndarray,
) -> None:
    """:func:`_se3_step` as the loop calls a step (:data:`quadlaw.control.step.LOOP_SIGNATURE`,
    through its function pointer; trig (6,) is the loop's of ``s``); its scratch lives in the
    vehicle's controller-state row (which the step overwrites every sample)."""
    ws = cstate[C_WS : C_WS + WS_SIZE]
    wm = cstate[C_WM : C_WM + 9 * WM_SIZE].reshape((WM_SIZE, 3, 3))
    tr = (trig[0], trig[1], trig[2], trig[3], trig[4], trig[5])
    _se3_step_trig(gains, pn, s, r, wrench, aux, ws, wm, tr)


SE3 = FAMILIES.register(
    Family(CODE, "se3", GAINS, STATE, _se3_step, "geometric tracking on SE(3)", entry=step)
)
