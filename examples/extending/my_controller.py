"""Template: a controller of your own, flown inside the compiled loop.

Feedback linearization (eqs. 10-11) with PD outer laws (eqs. 13-15) and no commanded-attitude
derivatives: the same law as the built-in ``fl-pd`` with ``attitude_derivatives="zero"``,
written only with the public API of ``docs/extending.md``. Copy this file and change the
step function.

    python examples/extending/my_controller.py
"""

from __future__ import annotations

import numba

import quadlaw
from quadlaw.kernels import (
    P_G, P_J, P_MASS, euler, euler_rate, invert_thrust_attitude, invert_torque, limit_acceleration, position_W,
    velocity_W, wrap_angle,
)

# 1. Declare the parameters by name; the offsets are generated. Module-level ints are
#    compile-time constants inside numba functions.
GAINS = quadlaw.Layout("my-fl-pd gains", [
    quadlaw.Field("kp_position", 1, "1/s^2", "position error gain"),
    quadlaw.Field("kv_position", 1, "1/s", "velocity error gain"),
    quadlaw.Field("kp_attitude", 1, "1/s^2", "attitude error gain"),
    quadlaw.Field("kv_attitude", 1, "1/s", "Euler-rate error gain"),
    quadlaw.Field("limits", 3, "", "vertical_min (m/s^2), tan(tilt_max), accel_max (m/s^2)"),
])
KP, KV, KP_ATT, KV_ATT, LIMITS = GAINS.offsets("kp_position", "kv_position", "kp_attitude", "kv_attitude", "limits")


# 2. The step, with the documented signature; it must allocate nothing.
@numba.njit(nogil=True)  # add cache=True to keep the compiled step on disk between processes
def fl_pd_step(t, state, reference, params, gains, cstate, wrench, aux):
    m, g = params[P_MASS], params[P_G]
    # read the state through the kinematics accessors (frames in their names), not by index
    x, y, z = position_W(state)
    xd, yd, zd = velocity_W(state)
    phi, theta, psi = euler(state)
    phid, thetad, psid = euler_rate(state)
    # outer PD law per position channel: u = s_d'' - kp e - kv e'   (eqs. 13-15)
    ux = reference[0, 2] - gains[KP] * (x - reference[0, 0]) - gains[KV] * (xd - reference[0, 1])
    uy = reference[1, 2] - gains[KP] * (y - reference[1, 0]) - gains[KV] * (yd - reference[1, 1])
    uz = reference[2, 2] - gains[KP] * (z - reference[2, 0]) - gains[KV] * (zd - reference[2, 1])
    ux, uy, uz, flags = limit_acceleration(ux, uy, uz, g, gains[LIMITS], gains[LIMITS + 1], gains[LIMITS + 2])
    psi_c = reference[3, 0]
    phi_c, theta_c, thrust = invert_thrust_attitude(ux, uy, uz, psi_c, m, g)  # eq. (10)
    # attitude PD law; the commanded angles are held constant (zero derivatives)
    u_phi = -gains[KP_ATT] * (phi - phi_c) - gains[KV_ATT] * phid
    u_theta = -gains[KP_ATT] * (theta - theta_c) - gains[KV_ATT] * thetad
    u_psi = (reference[3, 2] - gains[KP_ATT] * wrap_angle(psi - psi_c)
             - gains[KV_ATT] * (psid - reference[3, 1]))
    wrench[0] = thrust
    invert_torque(state, u_phi, u_theta, u_psi, params[P_J : P_J + 9], wrench, 1)  # eq. (11)
    aux[0], aux[1], aux[2], aux[3] = phi_c, theta_c, psi_c, flags


# 3. The gains for a vehicle: poles of s'' = u at omega with damping zeta (kp = w^2, kv = 2 zeta w).
def make_controller(omega_position: float, omega_attitude: float, damping: float = 0.9) -> quadlaw.UserController:
    def gains(params: quadlaw.QuadParams, dt: float):
        return GAINS.pack(
            kp_position=omega_position**2, kv_position=2 * damping * omega_position,
            kp_attitude=omega_attitude**2, kv_attitude=2 * damping * omega_attitude,
            limits=quadlaw.AccelerationLimits().resolve(params),
        )

    return quadlaw.UserController(fl_pd_step, gains, name="my-fl-pd")


if __name__ == "__main__":
    from quadlaw.references import Step

    vehicle = quadlaw.preset("paper")
    mine = quadlaw.simulate(vehicle, make_controller(2.0, 20.0), Step(end=(1.0, 0.0, 0.0)), duration=5.0)
    builtin = quadlaw.simulate(
        vehicle, quadlaw.make_controller("fl-pd", omega_position=2.0, omega_attitude=20.0, damping=0.9,
                                         attitude_derivatives="zero"),
        Step(end=(1.0, 0.0, 0.0)), duration=5.0,
    )
    print(mine.summary(), "rmse", mine.metrics["rmse"][0])
    print("largest difference from the built-in:", abs(mine.state - builtin.state)[..., :3].max(), "m")
