"""The struct-of-arrays block: LANES vehicles side by side in one flat float64 array.

Every per-vehicle quantity the vector kernel touches in its inner loop is a field of
:data:`BLOCK` (declared once, offsets generated); field ``f`` entry ``c`` of lane ``l`` lives
at ``(f + c) * LANES + l``. One array, not one per field: LLVM then sees every access as the
same base at constant offsets, proves the lanes independent and vectorizes the loop over
``l`` without runtime alias checks (a 2-D ``a[c, l]`` or one array per field asks for them,
and the small trip count then stays scalar). LANES = 16 fills two 512-bit registers of doubles
a field: two independent chains of 8 vehicles, which the out-of-order core overlaps (a block of
8, one register, is one chain of dependent operations, bound by their latency; docs/simulator.md
measures 16 against 8).
"""

from __future__ import annotations

import numpy as np

from ..._jit import njit_inline
from ...control.layout import AUX_SIZE, G_SIZE
from ...layout import Field, Layout
from ...plant.params import PACKED_SIZE
from .. import _kernel as K

LANES = 16
"""Vehicles per block (twice the vector width in doubles on AVX-512; four registers on AVX2).
Not a choice of the paper: a block computes every lane whether it flies or not, so a larger
block costs small batches padding (N = 100: 112 lanes for 100 vehicles, 104 at 8); measured
against 8 at N = 10 000 and N = 100 (docs/simulator.md, "One thread or two")."""

MAX_TERMS = 2
"""Disturbance terms a vector flight may carry (the paper's: z'' += sin x, or sin t, alone)."""
TERM_SIZE = 5
"""Floats of one term's parameter row (both kinds covered have five)."""

BLOCK = Layout(
    "vector block",
    [
        Field("y", 12, "", "state [x y z (m), phi theta psi (rad), velocities (m/s, rad/s)]"),
        Field("yt", 12, "", "RK4 stage state"),
        Field("ya", 12, "", "RK4 accumulated next state"),
        Field("trig", 6, "", "cos/sin of phi, theta, psi of y"),
        Field("trig_t", 6, "", "cos/sin of phi, theta, psi of the RK4 stage state yt"),
        Field("u", 4, "N, N m", "commanded wrench [T, tau_B], held between control samples"),
        Field("u_prev", 4, "N, N m", "the wrench of the previous control sample"),
        Field("aux_prev", AUX_SIZE, "", "the diagnostics of the previous control sample"),
        Field("om", 4, "rad/s", "rotor speeds (constant under ideal actuators)"),
        Field("aux", AUX_SIZE, "", "the controller's diagnostics"),
        Field("mt", K.M_SIZE, "", "running metrics (sim/_kernel.py M_*)"),
        Field("ref", 20, "", "reference sample (4, 5) row-major: x y z yaw by derivative order"),
        Field("p", PACKED_SIZE, "", "plant parameters (packed QuadParams)"),
        Field("pn", PACKED_SIZE, "", "the controller's nominal parameters"),
        Field("gains", G_SIZE, "", "the controller's gains vector"),
        Field("d", 6, "m/s^2, rad/s^2", "disturbance accelerations on the six channels at the RK4 stage"),
        Field("dp", 2 * TERM_SIZE, "", "the disturbance terms' parameter rows (MAX_TERMS of TERM_SIZE)"),
        Field("alive", 1, "", "1.0 while the lane flies, 0.0 once stopped or padding"),
        Field("why", 1, "", "divergence reason of the last step (REASON_*)"),
        Field("sat", 1, "", "rotor saturation flag of the last sample (0 under ideal actuators)"),
        Field("flown", 1, "", "1.0 if the lane flew at the call's start: its rows are written back"),
        # the cascade families' control sample, stage to stage (sim/vector/cascade.py)
        Field("ci", 3, "m s", "the cascade's position-error integrals (its controller state)"),
        Field("filt", 4, "rad, rad/s", "the filter mode's state: (phi, phi') and (theta, theta') of the filter"),
        Field("fready", 1, "", "1.0 once the filter mode's state is set (its first sample)"),
        Field("le", 9, "", "outer-law inputs of three channels: e1, e2, s_d'' (channel by channel)"),
        Field("lu", 3, "", "outer-law outputs of the three channels"),
        Field("je", 27, "", "outer-law jet inputs of x y z: e1, e2, s_d'' jets (3 each, channel by channel)"),
        Field("ju", 9, "", "outer-law jet outputs of x y z (3 each)"),
        Field("cas", 10, "", "cascade: cos/sin psi_c, phi_c, theta_c, T_c, flags, phi_c' phi_c'' theta_c' theta_c''"),
        Field("lanes", 1, "", "LANES in every lane (:func:`lanes`)"),
        # the SO(3) plant (sim/vector/so3_plant.py), last: the other fields keep their offsets
        Field("z", 13, "", "SO(3) state [p (m), q_WB, v (m/s), w_B (rad/s)]; y is its Euler view"),
        Field("zt", 13, "", "SO(3) RK4 stage state"),
        Field("za", 13, "", "SO(3) RK4 accumulated next state"),
        Field("tm", 1, "m/s^2", "T / m of the held wrench, once a step (both plants' RK4 stages read it)"),
        Field("at", 6, "", "the control sample's atan2 and asin arguments (quotient, y, x), loop to loop"),
        Field("zv", 7, "", "the SO(3) end of step's Euler-view arguments (sim/vector/so3_plant.py V_*), loop to loop"),
    ],
)
(F_Y, F_YT, F_YA, F_TRIG, F_TRIG_T, F_U, F_UPREV, F_AUXPREV, F_OM, F_AUX, F_MT, F_REF, F_P, F_PN, F_GAINS, F_D, F_DP,
 F_ALIVE, F_WHY, F_SAT, F_FLOWN, F_CI, F_FILT, F_FREADY, F_LE, F_LU, F_JE, F_JU, F_CAS, F_LANES, F_Z, F_ZT, F_ZA,
 F_TM, F_AT, F_ZV) = (
    BLOCK.offset(n) for n in BLOCK.names
)
BLOCK_SIZE = BLOCK.stop * LANES


BLOCK_ALIGN = 64
"""Bytes: a block starts on a cache line, so that no 512-bit access of a lane loop (a field's 8
lanes) straddles two lines (numpy's own allocations are aligned to 16 bytes only)."""


def new_block() -> np.ndarray:
    """One block's storage (zeros: padding lanes compute on finite numbers), BLOCK_SIZE floats
    from a BLOCK_ALIGN boundary (a view into a slightly larger array)."""
    storage = np.zeros(BLOCK_SIZE + BLOCK_ALIGN // 8)
    k = (-storage.ctypes.data % BLOCK_ALIGN) // 8
    w = storage[k : k + BLOCK_SIZE]
    w[F_LANES * LANES : (F_LANES + 1) * LANES] = LANES
    return w


@njit_inline
def lanes(w: np.ndarray) -> int:
    """LANES, read from the block: the trip count of a lane loop whose body is small. LLVM
    unrolls a loop of a known few iterations with a small body completely, and the unrolled
    code stays scalar; over a count it cannot know, it vectorizes the loop instead (the body
    runs once per 8 lanes, on all of them)."""
    return int(w[F_LANES * LANES])
