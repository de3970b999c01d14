"""The vector kernel's block step alone: the SO(3) plant's (``sim/vector/so3_plant.step_block``)
against the Euler plant's (``sim/vector/kernel._step_block``), each with its monitor, on one
block of 8 vehicles of the crazyflie preset (random small attitudes and velocities, no body
rates, hover thrust: no lane stops, and both steps take their first-range and reduction-free
trig; ``block_step_ab.py --angles large`` has the full forms), alternating in one process on
one thread, each round on a copy of the block that starts on a cache line, as the kernel's do.

    python benchmarks/so3_block_step.py [--rounds 7] [--steps 200000] [--parts]

Prints ns of CPU time per vehicle-step (median of the rounds) and the ratio; no control
sample, no reference, no log: the plant's share of a flight. ``--parts`` times cumulative
variants of both steps instead (where a step's time goes; see the variants' comment). On a
shared machine only the ratios of one run mean anything.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import time

import numba
import numpy as np

import quadlaw
from quadlaw import _trig
from quadlaw._blend import blend
from quadlaw.plant.so3 import so3_state
from quadlaw.sim.vector import kernel as VK
from quadlaw.sim.vector import so3_plant, stages
from quadlaw.sim.vector.block import (
    F_ALIVE,
    F_P,
    F_TM,
    F_TRIG,
    F_TRIG_T,
    F_U,
    F_Y,
    F_YA,
    F_YT,
    F_Z,
    F_ZA,
    F_ZT,
    LANES,
    lanes,
    new_block,
)

L = LANES
DT = 1e-3


@numba.njit(error_model="numpy")
def _fly(step, w, steps):
    """steps block steps of step (either plant's) from t = 0; returns the lanes stopped."""
    stopped = 0
    for k in range(steps):
        stopped += step(w, k * DT, 0.5 * DT, DT / 6.0, DT, None, -1.0, 0.0, 1e30, 1e30)
    return stopped


def aligned_copy(w0: np.ndarray) -> np.ndarray:
    """A copy of block w0 on a 64-byte boundary, as the kernel's blocks (``w0.copy()`` lands on
    whatever numpy's allocator gives: a misaligned copy is slower, by up to 15 % in one process)."""
    out = np.zeros(w0.size + 8)
    k = (-out.ctypes.data % 64) // 8
    out = out[k : k + w0.size]
    out[:] = w0
    return out


def block() -> np.ndarray:
    """One block of 8 flying vehicles (each lane's Euler state y and its SO(3) state z)."""
    p = quadlaw.preset("crazyflie")
    rng = np.random.default_rng(1)
    w = new_block()
    for l in range(L):
        y = np.zeros(12)
        y[3:6] = rng.normal(scale=0.1, size=3)
        y[6:9] = rng.normal(scale=0.5, size=3)
        z = so3_state(y)
        w[F_Y * L + l : (F_Y + 12) * L : L] = y
        for f in (F_Z, F_ZT, F_ZA):  # as so3_plant.load_block leaves them
            w[f * L + l : (f + 13) * L : L] = z
        w[F_P * L + l : (F_P + p.packed.size) * L : L] = p.packed
        w[F_U * L + l] = p.hover_thrust
        w[F_ALIVE * L + l] = 1.0
    VK._trig_block(w)
    return w


# ------------------------------------------------------------------ --parts: where a step's time goes
# Cumulative variants of each plant's step: each adds one part of the real step to the one
# before, so the difference of two neighbours' times is that part's cost (in the company of
# the rest: the parts overlap in the pipelines). The SO(3) end is written out here with every
# part behind a compile-time level, in the structure of 5544a84's step (every stage at zt, its
# sum from za; the end writing z, zt and za; the full forms at its last level); "full step"
# beside them is the real step of the tree that runs the script.

@numba.njit(inline="always")
def _settle(w, l, c, v, on):
    """z[c] = v where on, and zt[c] = za[c] = z[c] (5544a84's structure: the next stage at zt,
    its sum from za)."""
    q = (F_Z + c) * L + l
    x = blend(on, v, w[q])
    w[q] = x
    w[(F_ZT + c) * L + l] = x
    w[(F_ZA + c) * L + l] = x


def _so3_variant(level: int, first_range: bool):
    """The SO(3) block step with the end's parts up to ``level`` (0: z = za only; 1: + the
    quaternion's renormalisation; 2: + the view's angles, asin and two atan2, and yaw's unwrap;
    3: + sincos of phi and theta and the Euler rates; 4: + sincos of psi; 5: + the monitor).
    first_range: the angles and sincos by their first-range forms (asin_small, atan2_small_of,
    sincos_small), valid on this script's block."""

    @numba.njit(error_model="numpy", _nrt=False)
    def step(w, t, h2, h6, dt, dist, tilt, cos_phi, speed2, distance2):
        for l in range(lanes(w)):
            so3_plant.thrust_accel(w, l)
        for st in range(4):
            wgt = h6 if st == 0 or st == 3 else 2.0 * h6
            nxt = h2 if st < 2 else dt
            for l in range(L):
                so3_plant.stage(w, l, wgt, nxt, F_ZT, F_ZA, 0.0, 0.0, 0.0)
        stopped = 0
        for l in range(L):
            on = w[F_ALIVE * L + l] != 0.0
            qw, qx, qy, qz = w[(F_ZA + 3) * L + l], w[(F_ZA + 4) * L + l], w[(F_ZA + 5) * L + l], w[(F_ZA + 6) * L + l]
            if level >= 1:
                n = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
                qw, qx, qy, qz = qw / n, qx / n, qy / n, qz / n
            wx, wy, wz = w[(F_ZA + 10) * L + l], w[(F_ZA + 11) * L + l], w[(F_ZA + 12) * L + l]
            phi, theta, psi = w[(F_Y + 3) * L + l], w[(F_Y + 4) * L + l], w[(F_Y + 5) * L + l]
            phid, thetad, psid = w[(F_Y + 9) * L + l], w[(F_Y + 10) * L + l], w[(F_Y + 11) * L + l]
            cf, sf, ct, st_ = w[F_TRIG * L + l], w[(F_TRIG + 1) * L + l], w[(F_TRIG + 2) * L + l], w[(F_TRIG + 3) * L + l]
            cp, sp = w[(F_TRIG + 4) * L + l], w[(F_TRIG + 5) * L + l]
            if level >= 2:
                r01 = 2.0 * (qx * qy - qw * qz)
                r11 = 1.0 - 2.0 * (qx * qx + qz * qz)
                r20 = 2.0 * (qx * qz - qw * qy)
                r21 = 2.0 * (qy * qz + qw * qx)
                r22 = 1.0 - 2.0 * (qx * qx + qy * qy)
                psi_prev = psi
                if first_range:
                    phi = _trig.asin_small(r21)
                    theta = _trig.atan2_small_of(-r20 / r22, -r20, r22)
                    psi = _trig.atan2_small_of(-r01 / r11, -r01, r11)
                    psi = psi_prev + (psi - psi_prev)
                else:
                    r21 = blend(r21 > 1.0, 1.0, blend(r21 < -1.0, -1.0, r21))
                    phi = _trig.asin(r21)
                    theta = _trig.atan2(-r20, r22)
                    psi = _trig.atan2(-r01, r11)
                    psi = psi_prev + (psi - psi_prev) - 2.0 * math.pi * np.floor((psi - psi_prev + math.pi) / (2.0 * math.pi))
            if level >= 3:
                if first_range:
                    sf, cf = _trig.sincos_small(phi)
                    st_, ct = _trig.sincos_small(theta)
                else:
                    sf, cf = _trig.sincos(phi)
                    st_, ct = _trig.sincos(theta)
                icf = 1.0 / cf
                tf = sf * icf
                phid = ct * wx + st_ * wz
                thetad = st_ * tf * wx + wy - ct * tf * wz
                psid = (-st_ * wx + ct * wz) * icf
            if level >= 4:
                sp, cp = _trig.sincos_small(psi) if first_range else _trig.sincos(psi)
            for c in range(3):
                pc, vc = w[(F_ZA + c) * L + l], w[(F_ZA + 7 + c) * L + l]
                _settle(w, l, c, pc, on)
                _settle(w, l, 7 + c, vc, on)
                so3_plant._keep(w, (F_Y + c) * L + l, pc, on)
                so3_plant._keep(w, (F_Y + 6 + c) * L + l, vc, on)
            _settle(w, l, 3, qw, on)
            _settle(w, l, 4, qx, on)
            _settle(w, l, 5, qy, on)
            _settle(w, l, 6, qz, on)
            _settle(w, l, 10, wx, on)
            _settle(w, l, 11, wy, on)
            _settle(w, l, 12, wz, on)
            so3_plant._keep(w, (F_Y + 3) * L + l, phi, on)
            so3_plant._keep(w, (F_Y + 4) * L + l, theta, on)
            so3_plant._keep(w, (F_Y + 5) * L + l, psi, on)
            so3_plant._keep(w, (F_Y + 9) * L + l, phid, on)
            so3_plant._keep(w, (F_Y + 10) * L + l, thetad, on)
            so3_plant._keep(w, (F_Y + 11) * L + l, psid, on)
            so3_plant._keep(w, F_TRIG * L + l, cf, on)
            so3_plant._keep(w, (F_TRIG + 1) * L + l, sf, on)
            so3_plant._keep(w, (F_TRIG + 2) * L + l, ct, on)
            so3_plant._keep(w, (F_TRIG + 3) * L + l, st_, on)
            so3_plant._keep(w, (F_TRIG + 4) * L + l, cp, on)
            so3_plant._keep(w, (F_TRIG + 5) * L + l, sp, on)
            if level >= 5:
                stopped += stages.divergence(w, l, tilt, cos_phi, speed2, distance2)
        return stopped

    return step


def _euler_variant(level: int):
    """The Euler block step up to ``level`` (0: the four stages, the later ones on a stale
    trig_t, and y = ya; 1: + each later stage's trig; 2: + the new state's trig; 3: + the
    monitor, which is ``kernel._step_block``)."""

    @numba.njit(error_model="numpy", _nrt=False)
    def step(w, t, h2, h6, dt, dist, tilt, cos_phi, speed2, distance2):
        for l in range(L):
            t_over_m = stages.thrust_accel(w, l)
            w[F_TM * L + l] = t_over_m
            stages.rk4_stage(w, l, h6, h2, t_over_m, F_Y, F_TRIG, F_Y)
        for st in range(1, 4):
            wgt = 2.0 * h6 if st < 3 else h6
            nxt = h2 if st == 1 else dt
            if level >= 1:
                VK._stage_trig_block(w)
            for l in range(L):
                stages.rk4_stage(w, l, wgt, nxt, w[F_TM * L + l], F_YT, F_TRIG_T, F_YA)
        for l in range(L):
            stages.rk4_end(w, l)
        if level >= 2:
            VK._trig_block(w)
        stopped = 0
        if level >= 3:
            for l in range(L):
                stopped += stages.divergence(w, l, tilt, cos_phi, speed2, distance2)
        return stopped

    return step


SO3_PARTS = ("RK4 stages, z = za", "+ renormalisation", "+ view angles (asin, 2 atan2, unwrap)",
             "+ sincos phi, theta; Euler rates", "+ sincos psi", "+ monitor")
EULER_PARTS = ("RK4 stages (stale stage trig), y = ya", "+ stages' trig (3 blocks)", "+ new state's trig",
               "+ monitor")


def parts(rounds: int, steps: int) -> None:
    """Print each cumulative variant's ns a vehicle-step (median of rounds, alternating)."""
    w0 = block()
    cases: dict[str, object] = {}
    base: dict[str, str] = {}  # the variant each one adds a part to
    for k, label in enumerate(SO3_PARTS):
        cases[f"SO(3) {label}"] = _so3_variant(k, False)
        if k:
            base[f"SO(3) {label}"] = f"SO(3) {SO3_PARTS[k - 1]}"
    for k, label in enumerate(SO3_PARTS[2:], start=2):
        cases[f"SO(3) {label}, first ranges"] = _so3_variant(k, True)
        base[f"SO(3) {label}, first ranges"] = f"SO(3) {SO3_PARTS[k - 1]}" + (", first ranges" if k > 2 else "")
    cases["SO(3) full step (so3_plant.step_block)"] = so3_plant.step_block
    for k, label in enumerate(EULER_PARTS):
        cases[f"Euler {label}"] = _euler_variant(k)
        if k:
            base[f"Euler {label}"] = f"Euler {EULER_PARTS[k - 1]}"
    cases["Euler full step (kernel._step_block)"] = VK._step_block
    for step in cases.values():
        _fly(step, aligned_copy(w0), 10)
    ns: dict[str, list[float]] = {label: [] for label in cases}
    for _ in range(rounds):
        for label, step in cases.items():
            w = aligned_copy(w0)
            t0 = time.process_time()
            _fly(step, w, steps)
            ns[label].append((time.process_time() - t0) / (steps * L) * 1e9)
    print(f"parts of the block step, cumulative, 1 thread, {steps} steps, medians of {rounds} alternating rounds "
          f"(load average {os.getloadavg()[0]:.1f}; the machine may be shared)")
    med = {label: statistics.median(v) for label, v in ns.items()}
    for label, m in med.items():
        delta = f"  ({m - med[base[label]]:+6.2f} on its base)" if label in base else ""
        print(f"  {label:58s} {m:6.2f} ns{delta}")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--steps", type=int, default=200_000)
    ap.add_argument("--parts", action="store_true", help="where each step's time goes (cumulative variants)")
    args = ap.parse_args(argv)
    if args.parts:
        parts(args.rounds, args.steps)
        return
    w0 = block()
    cases = {"SO(3) plant": so3_plant.step_block, "Euler plant": VK._step_block}
    for step in cases.values():  # compile (or load) before timing
        _fly(step, aligned_copy(w0), 10)
    ns: dict[str, list[float]] = {label: [] for label in cases}
    for _ in range(args.rounds):
        for label, step in cases.items():
            w = aligned_copy(w0)
            t0 = time.process_time()
            if _fly(step, w, args.steps) != 0:
                raise SystemExit(f"{label}: a lane stopped; the benchmark's block is not a hovering one")
            ns[label].append((time.process_time() - t0) / (args.steps * L) * 1e9)
    med = {label: statistics.median(v) for label, v in ns.items()}
    print(f"block step alone, 1 thread, {args.steps} steps, medians of {args.rounds} alternating rounds "
          f"(load average {os.getloadavg()[0]:.1f}; the machine may be shared)")
    for label, v in med.items():
        print(f"  {label:12s} {v:6.2f} ns CPU a vehicle-step   x{med['Euler plant'] / v:.2f} the Euler plant's speed")


if __name__ == "__main__":
    main()
