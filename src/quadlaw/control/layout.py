"""Layout of the flat vectors through which the compiled loop talks to a controller.

A built-in controller is data: an integer family, law codes and a float vector of gains
(``G_*`` indices below), so one compiled loop, cached on disk, serves every controller on
every reference with every disturbance. ``Controller.spec()`` fills the vector.
"""

from __future__ import annotations

# Families.
FAMILY_FL = 0  # exact feedback linearization, eqs. (10)-(11)
FAMILY_SMALL_ANGLE = 1  # conventional cascade on the linearized model (the paper's PID)
FAMILY_SE3 = 2  # geometric controller (Lee, Leok, McClamroch 2010)
FAMILY_EXTERNAL = 3  # a user's Python controller: the loop applies a given wrench

# Outer laws for one double-integrator channel s'' = u.
LAW_PD = 0  # eqs. (13)-(15)
LAW_BACKSTEPPING = 1  # eqs. (20)-(26), errata E9-E11, generalized with c
LAW_SMC = 2  # eqs. (27)-(30), errata E12, as printed (no feedforward)
LAW_SMC_EQ = 3  # sliding mode with the equivalent-control term

# Derivatives of the commanded attitude (phi_c, theta_c) for the attitude loop.
DERIV_ZERO = 0
DERIV_FLAT = 1
DERIV_CLOSED_LOOP = 2
DERIV_FILTER = 3
DERIV_NAMES = ("zero", "flat", "closed-loop", "filter")

# Gains vector.
G_FAMILY = 0
G_POS_LAW = 1
G_ATT_LAW = 2
G_DERIV = 3
G_FILTER_WN = 4  # rad/s, bandwidth of the dirty-derivative filter
G_DT = 5  # s, control period
G_VERT_MIN = 6  # m/s^2, u_z >= this
G_TILT_MAX = 7  # tan(tilt_max) of the commanded attitude
G_ACCEL_MAX = 8  # m/s^2, |u + g e3| <= this (thrust limit / nominal mass)
G_KI = 9  # 3 entries, 1/s^3: integral gains of the small-angle cascade
G_I_MAX = 12  # m s, anti-windup clamp on each position-error integral
# 13: unused (was the finite-difference step before the derivatives became exact jets)
G_I_BAND = 14  # m, integrate a position error only while |e| < this (conditional integration)
G_CHAN = 16  # 6 channels x CHAN_SIZE parameters: x y z phi theta psi
CHAN_SIZE = 6
G_SE3 = G_CHAN + 6 * CHAN_SIZE  # kx(3) kv(3) kR(3) kw(3), SE(3) gains
G_SIZE = G_SE3 + 12

# Per-vehicle controller state.
C_INT = 0  # 3 position-error integrals, m s
C_FILT = 3  # phi_c filter (p, v), theta_c filter (p, v)
C_INIT = 7  # 1 once the filter is initialised
C_SIZE = 8

# Per-call diagnostics written by the controller.
AUX_PHI_C, AUX_THETA_C, AUX_PSI_C, AUX_FLAGS = 0, 1, 2, 3
AUX_SIZE = 4

# Limit flags (bits).
LIMIT_VERTICAL = 1
LIMIT_TILT = 2
LIMIT_THRUST = 4
