"""The se3 family's control sample on one lane of a block: ``control/families/se3.py``'s
``_se3_step`` with the explicit limits as blends (``control/families/limits.py``'s
``limit_acceleration``) and the vectorizable trig; the same operations in the same order, so
a lane differs from the scalar step only by the trig's last bits (within 1 ulp)."""

from __future__ import annotations

import math

from ..._blend import blend
from ..._jit import njit_inline
from ..._trig import ASIN_SMALL, ATAN_SMALL, asin, asin_small, atan2_of, atan2_small_of, sincos
from ...control.families.base import (
    AUX_FLAGS,
    AUX_PHI_C,
    AUX_PSI_C,
    AUX_THETA_C,
    G_ACCEL_MAX,
    G_TILT_MAX,
    G_VERT_MIN,
)
from ...control.families.limits import LIMIT_THRUST, LIMIT_TILT, LIMIT_VERTICAL
from ...control.families.se3 import G_KR, G_KV, G_KW, G_KX
from ...plant.params import P_G, P_J, P_MASS
from .block import F_AT, F_AUX, F_GAINS, F_PN, F_REF, F_TRIG, F_U, F_Y, LANES

L = LANES


@njit_inline
def limit_acceleration(ux: float, uy: float, uz: float, g: float, vert_min: float, tan_tilt_max: float,
                       accel_max: float):
    """``limits.limit_acceleration`` without branches: each limit's result computed and
    selected by its test (the same tests on the same numbers). Returns (ux, uy, uz, flags)."""
    az = uz + g
    amin = vert_min + g
    vertical = not az >= amin
    az = blend(vertical, amin, az)
    h = math.sqrt(ux * ux + uy * uy)
    hmax = az * tan_tilt_max
    tilt = h > hmax
    scale = blend(tilt, hmax / h, 1.0)
    hs = h * scale
    thrust = hs * hs + az * az > accel_max * accel_max
    top = az >= accel_max
    hs_t = blend(top, 0.0, math.sqrt(max(accel_max * accel_max - az * az, 0.0)))
    scale_t = blend(h > 0.0, hs_t / h, 0.0)
    scale = blend(thrust, scale_t, scale)
    az = blend(thrust & top, accel_max, az)
    flags = blend(vertical, LIMIT_VERTICAL, 0) | blend(tilt, LIMIT_TILT, 0) | blend(thrust, LIMIT_THRUST, 0)
    uz_out = blend((az == uz + g) & (not vertical), uz, az - g)
    return ux * scale, uy * scale, uz_out, flags


@njit_inline
def control(w, l: int) -> int:
    """One control sample of the geometric controller on lane l: u (the wrench) and aux from
    y, its trig field, the reference sample, pn and the gains (docstring of ``_se3_step``),
    but for the commanded roll and pitch: their asin and atan2 arguments go to the at field
    for :func:`attitude_small` or :func:`attitude_blended`. Returns 1 if both arguments lie
    in those functions' first ranges (the block then takes :func:`attitude_small`), else 0."""
    gq = F_GAINS * L + l
    m, g = w[(F_PN + P_MASS) * L + l], w[(F_PN + P_G) * L + l]
    r0 = (F_REF + 0) * L + l  # reference (4, 5): channel a, derivative b at (F_REF + 5 a + b)
    u0x = w[(F_REF + 2) * L + l] - w[gq + G_KX * L] * (w[F_Y * L + l] - w[r0]) \
        - w[gq + G_KV * L] * (w[(F_Y + 6) * L + l] - w[(F_REF + 1) * L + l])
    u0y = w[(F_REF + 7) * L + l] - w[gq + (G_KX + 1) * L] * (w[(F_Y + 1) * L + l] - w[(F_REF + 5) * L + l]) \
        - w[gq + (G_KV + 1) * L] * (w[(F_Y + 7) * L + l] - w[(F_REF + 6) * L + l])
    u0z = w[(F_REF + 12) * L + l] - w[gq + (G_KX + 2) * L] * (w[(F_Y + 2) * L + l] - w[(F_REF + 10) * L + l]) \
        - w[gq + (G_KV + 2) * L] * (w[(F_Y + 8) * L + l] - w[(F_REF + 11) * L + l])
    ux, uy, uz, flags = limit_acceleration(
        u0x, u0y, u0z, g, w[gq + G_VERT_MIN * L], w[gq + G_TILT_MAX * L], w[gq + G_ACCEL_MAX * L]
    )
    fx, fy, fz = m * ux, m * uy, m * (uz + g)
    fn = math.sqrt(fx * fx + fy * fy + fz * fz)
    b3x, b3y, b3z = fx / fn, fy / fn, fz / fn
    psi_d = w[(F_REF + 15) * L + l]
    c1y, c1x = sincos(psi_d)
    b2x, b2y, b2z = -b3z * c1y, b3z * c1x, b3x * c1y - b3y * c1x
    n2 = math.sqrt(b2x * b2x + b2y * b2y + b2z * b2z)
    b2x, b2y, b2z = b2x / n2, b2y / n2, b2z / n2
    b1x, b1y, b1z = b2y * b3z - b2z * b3y, b2z * b3x - b2x * b3z, b2x * b3y - b2y * b3x
    cf, sf = w[F_TRIG * L + l], w[(F_TRIG + 1) * L + l]
    ct, st = w[(F_TRIG + 2) * L + l], w[(F_TRIG + 3) * L + l]
    cp, sp = w[(F_TRIG + 4) * L + l], w[(F_TRIG + 5) * L + l]
    # R_WB's columns, eq. (1) corrected (plant.model._rotation_columns_cs)
    W00, W10, W20 = cp * ct - sf * sp * st, ct * sp + cp * sf * st, -cf * st
    W01, W11, W21 = -cf * sp, cf * cp, sf
    W02, W12, W22 = cp * st + ct * sf * sp, sp * st - cp * ct * sf, cf * ct
    # R_BD = R_WB^T R_WD, R_WD's columns b1_d b2_d b3_d
    B00 = W00 * b1x + W10 * b1y + W20 * b1z
    B01 = W00 * b2x + W10 * b2y + W20 * b2z
    B02 = W00 * b3x + W10 * b3y + W20 * b3z
    B10 = W01 * b1x + W11 * b1y + W21 * b1z
    B11 = W01 * b2x + W11 * b2y + W21 * b2z
    B12 = W01 * b3x + W11 * b3y + W21 * b3z
    B20 = W02 * b1x + W12 * b1y + W22 * b1z
    B21 = W02 * b2x + W12 * b2y + W22 * b2z
    B22 = W02 * b3x + W12 * b3y + W22 * b3z
    eR0, eR1, eR2 = 0.5 * (B12 - B21), 0.5 * (B20 - B02), 0.5 * (B01 - B10)
    s9, s10, s11 = w[(F_Y + 9) * L + l], w[(F_Y + 10) * L + l], w[(F_Y + 11) * L + l]
    wBx, wBy, wBz = ct * s9 - st * cf * s11, s10 + sf * s11, st * s9 + cf * ct * s11  # eq. (3)
    jx, jy, jz = w[(F_REF + 3) * L + l], w[(F_REF + 8) * L + l], w[(F_REF + 13) * L + l]
    jb = jx * b3x + jy * b3y + jz * b3z
    hx, hy, hz = (m / fn) * (jx - jb * b3x), (m / fn) * (jy - jb * b3y), (m / fn) * (jz - jb * b3z)
    wD0 = -(hx * b2x + hy * b2y + hz * b2z)
    wD1 = hx * b1x + hy * b1y + hz * b1z
    wD2 = w[(F_REF + 16) * L + l] * b3z
    ew0 = wBx - (B00 * wD0 + B01 * wD1 + B02 * wD2)
    ew1 = wBy - (B10 * wD0 + B11 * wD1 + B12 * wD2)
    ew2 = wBz - (B20 * wD0 + B21 * wD1 + B22 * wD2)
    j = (F_PN + P_J) * L + l
    J0, J1, J2 = w[j], w[j + L], w[j + 2 * L]
    J3, J4, J5 = w[j + 3 * L], w[j + 4 * L], w[j + 5 * L]
    J6, J7, J8 = w[j + 6 * L], w[j + 7 * L], w[j + 8 * L]
    T = fx * W02 + fy * W12 + fz * W22
    hx = J0 * wBx + J1 * wBy + J2 * wBz
    hy = J3 * wBx + J4 * wBy + J5 * wBz
    hz = J6 * wBx + J7 * wBy + J8 * wBz
    ax = -w[gq + G_KR * L] * eR0 - w[gq + G_KW * L] * ew0
    ay = -w[gq + (G_KR + 1) * L] * eR1 - w[gq + (G_KW + 1) * L] * ew1
    az = -w[gq + (G_KR + 2) * L] * eR2 - w[gq + (G_KW + 2) * L] * ew2
    w[F_U * L + l] = T
    w[(F_U + 1) * L + l] = J0 * ax + J1 * ay + J2 * az + (wBy * hz - wBz * hy)
    w[(F_U + 2) * L + l] = J3 * ax + J4 * ay + J5 * az + (wBz * hx - wBx * hz)
    w[(F_U + 3) * L + l] = J6 * ax + J7 * ay + J8 * az + (wBx * hy - wBy * hx)
    w[(F_AUX + AUX_PSI_C) * L + l] = psi_d
    w[(F_AUX + AUX_FLAGS) * L + l] = float(flags)
    s = min(1.0, max(-1.0, b2z))
    q = -b1z / b3z
    w[F_AT * L + l], w[(F_AT + 1) * L + l] = s, q
    w[(F_AT + 2) * L + l], w[(F_AT + 3) * L + l] = -b1z, b3z
    return 1 if (abs(s) < ASIN_SMALL) & (abs(q) < ATAN_SMALL) else 0


@njit_inline
def attitude_blended(w, l: int) -> None:
    """The commanded roll and pitch from the at field: phi_c = asin(b2_d,z clipped to [-1, 1]),
    theta_c = atan2(-b1_d,z, b3_d,z), every range blended."""
    w[(F_AUX + AUX_PHI_C) * L + l] = asin(w[F_AT * L + l])
    w[(F_AUX + AUX_THETA_C) * L + l] = atan2_of(w[(F_AT + 1) * L + l], w[(F_AT + 2) * L + l], w[(F_AT + 3) * L + l])


@njit_inline
def attitude_small(w, l: int) -> None:
    """:func:`attitude_blended` when every lane of the block is in the first ranges (the same
    bits, without the other ranges' work)."""
    w[(F_AUX + AUX_PHI_C) * L + l] = asin_small(w[F_AT * L + l])
    w[(F_AUX + AUX_THETA_C) * L + l] = atan2_small_of(w[(F_AT + 1) * L + l], w[(F_AT + 2) * L + l],
                                                      w[(F_AT + 3) * L + l])
