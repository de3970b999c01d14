"""The Euler plant's RK4 block step's trig in two forms, in one process, alternating round by
round (one thread, CPU time, ``so3_block_step.py``'s block of 8 hovering crazyflie vehicles):
each stage's full sincos inside its stage's lane loop (the form before the block trig) against
``kernel._step_block`` (the trig a block at a time, reduction-free when the block allows).

The form before is rebuilt here from today's stage functions, so only the trig's place and
form differ; the two are first checked to give the same bits after 1000 steps.

    python benchmarks/trig_forms.py [--rounds 15] [--steps 100000] [--angles small|large]

Prints ns of CPU a vehicle-step (median and fastest round) and the new form's time over the old
one's per round (median, range). The machine may be shared: read the ratios.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import numba

sys.path.insert(0, str(Path(__file__).resolve().parent))
import so3_block_step as S

from quadlaw.sim.vector import kernel as VK
from quadlaw.sim.vector import stages
from quadlaw.sim.vector.block import F_TM, F_TRIG, F_TRIG_T, F_Y, F_YA, F_YT, LANES

L = LANES


@numba.njit(error_model="numpy", _nrt=False)
def euler_trig_in_stages(w, t, h2, h6, dt, dist, tilt, cos_phi, speed2, distance2):
    """``kernel._step_block`` (no disturbance) with each trig in its stage's loop, full sincos."""
    for l in range(L):
        t_over_m = stages.thrust_accel(w, l)
        w[F_TM * L + l] = t_over_m
        stages.rk4_stage(w, l, h6, h2, t_over_m, F_Y, F_TRIG, F_Y)
    for st in range(1, 4):
        wgt = 2.0 * h6 if st < 3 else h6
        nxt = h2 if st == 1 else dt
        for l in range(L):
            stages.store_trig(w, l, F_YT, F_TRIG_T)
            stages.rk4_stage(w, l, wgt, nxt, w[F_TM * L + l], F_YT, F_TRIG_T, F_YA)
    stopped = 0
    for l in range(L):
        stages.rk4_end(w, l)
        stages.store_trig(w, l, F_Y, F_TRIG)
        stopped += stages.divergence(w, l, tilt, cos_phi, speed2, distance2)
    return stopped


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=15)
    ap.add_argument("--steps", type=int, default=100_000)
    ap.add_argument("--angles", choices=("small", "large"), default="small")
    args = ap.parse_args(argv)
    w0 = S.block()
    if args.angles == "large":  # every yaw beyond 0.785 rad
        for l in range(L):
            w0[(F_Y + 5) * L + l] += 2.0 + 0.1 * l
        VK._trig_block(w0)
    pairs = {"Euler plant": (euler_trig_in_stages, VK._step_block)}
    for plant, (old, new) in pairs.items():
        w1, w2 = w0.copy(), w0.copy()
        S._fly(old, w1, 1000)
        S._fly(new, w2, 1000)
        if w1.tobytes() != w2.tobytes():
            raise SystemExit(f"{plant}: the two forms differ")
    ns = {(plant, form): [] for plant in pairs for form in ("old", "new")}
    for _ in range(args.rounds):
        for plant, (old, new) in pairs.items():
            for form, step in (("old", old), ("new", new)):
                w = w0.copy()
                t0 = time.process_time()
                S._fly(step, w, args.steps)
                ns[plant, form].append((time.process_time() - t0) / (args.steps * L) * 1e9)
    print(f"{args.angles} angles, {args.rounds} alternating rounds of {args.steps} steps, 1 thread, CPU time "
          f"(load average {os.getloadavg()[0]:.1f}; the machine may be shared)")
    for plant in pairs:
        a, b = ns[plant, "old"], ns[plant, "new"]
        r = [y / x for x, y in zip(a, b)]
        print(f"  {plant:12s} trig in the loops {statistics.median(a):6.2f} (fastest {min(a):.2f}),  a block at a time "
              f"{statistics.median(b):6.2f} ({min(b):.2f}) ns a vehicle-step;  new/old per round "
              f"{statistics.median(r):.3f} ({min(r):.3f}-{max(r):.3f})")


if __name__ == "__main__":
    main()
