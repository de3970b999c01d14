"""The explicit limits on a commanded world acceleration that every family applies before
its attitude map (the header's ``vert_min``, ``tilt_max``, ``accel_max``), and their jet."""

from __future__ import annotations

import math

from ..._jit import njit_hot
from .._jets import Jet, jadd, jdiv, jmul, jscale, jsqrt, jsub

# Limit flags (bits), written to the diagnostics' ``flags``.
LIMIT_VERTICAL = 1
LIMIT_TILT = 2
LIMIT_THRUST = 4
LIMIT_ANGLE = 8  # the small-angle cascade's clamp on the commanded roll/pitch


@njit_hot
def limit_acceleration(
    ux: float, uy: float, uz: float, g: float, vert_min: float, tan_tilt_max: float, accel_max: float
):
    """Explicit limits on a commanded world acceleration u (m/s^2), applied before inversion.

    1. u_z >= vert_min (so a_z = u_z + g > 0; default -0.9 g);
    2. tilt: |u_h| <= a_z tan(tilt_max) (horizontal part trimmed, direction kept; the caller
       passes tan(tilt_max));
    3. thrust: |u + g e3| <= accel_max (= T_max / m): the horizontal part is trimmed first,
       then the vertical part.
    Returns (ux, uy, uz, flags) with flags bits LIMIT_VERTICAL | LIMIT_TILT | LIMIT_THRUST.
    """
    flags = 0
    az = uz + g
    amin = vert_min + g
    if not az >= amin:
        az, flags = amin, flags | LIMIT_VERTICAL
    h = math.sqrt(ux * ux + uy * uy)
    hmax = az * tan_tilt_max
    scale = 1.0
    if h > hmax:
        scale, flags = hmax / h, flags | LIMIT_TILT
    hs = h * scale
    if hs * hs + az * az > accel_max * accel_max:
        flags |= LIMIT_THRUST
        if az >= accel_max:
            az, hs = accel_max, 0.0
        else:
            hs = math.sqrt(accel_max * accel_max - az * az)
        scale = hs / h if h > 0.0 else 0.0
    # an untouched vertical command is returned bit for bit (no round trip through u_z + g)
    uz_out = uz if az == uz + g and (flags & LIMIT_VERTICAL) == 0 else az - g
    return ux * scale, uy * scale, uz_out, flags


@njit_hot
def limit_acceleration_jet(
    ux: Jet, uy: Jet, uz: Jet, g: float, vert_min: float, tan_tilt_max: float, accel_max: float
) -> tuple[Jet, Jet, Jet]:
    """Jets through :func:`limit_acceleration`: the branch taken is the one the values take
    (the same tests on the same numbers), differentiated."""
    zero = (0.0, 0.0, 0.0)
    az = (uz[0] + g, uz[1], uz[2])
    amin = vert_min + g
    if not az[0] >= amin:
        az = (amin, 0.0, 0.0)
    h2 = jadd(jmul(ux, ux), jmul(uy, uy))
    h = math.sqrt(h2[0])
    hmax = az[0] * tan_tilt_max
    scale = (1.0, 0.0, 0.0)
    tilt = h > hmax
    hs = h
    if tilt:
        scale = jdiv(jscale(tan_tilt_max, az), jsqrt(h2))  # h > hmax >= 0
        hs = h * (hmax / h)  # the value limit_acceleration tests, bit for bit
    if hs * hs + az[0] * az[0] > accel_max * accel_max:
        if az[0] >= accel_max:
            az, scale = (accel_max, 0.0, 0.0), zero
        elif h > 0.0:
            hs_j = jsqrt(jsub((accel_max * accel_max, 0.0, 0.0), jmul(az, az)))
            scale = jdiv(hs_j, jsqrt(h2))
        else:
            scale = zero
    elif not tilt:
        return ux, uy, (az[0] - g, az[1], az[2])
    return jmul(ux, scale), jmul(uy, scale), (az[0] - g, az[1], az[2])
