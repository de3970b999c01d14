"""The vector kernel's RK4 block step alone (``so3_block_step.py``'s block: 8 hovering crazyflie
vehicles, each plant's step with its monitor, one thread) of two git revisions, in pairs of
fresh processes, the order alternating from pair to pair; each process times both plants'
steps over ``--rounds`` alternating rounds and reports the medians.

    python benchmarks/block_step_ab.py REV_A REV_B [--pairs 4] [--rounds 5] [--steps 200000]
        [--angles small|large]

``--angles large`` gives each lane a yaw beyond 0.785 rad (the whole block then takes the
full sincos with its reduction). Printed per plant: each revision's median ns of CPU time per
vehicle-step over the pairs, B/A per pair (median, min, max) and each revision's fastest round
(the least disturbed on a loaded machine), with the load average. Each round's block starts on
a 64-byte boundary in both revisions' processes (as ``block.new_block``'s do). On a shared
machine only the ratios of one run mean anything.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from ab import Revision

CHILD = r"""
import json, statistics, sys, time
import numpy as np
sys.path.insert(0, "benchmarks")
import quadlaw
import so3_block_step as S
from quadlaw.sim.vector import kernel as VK, so3_plant
from quadlaw.sim.vector.block import F_Y, F_Z, F_ZA, F_ZT, LANES
from quadlaw.plant.so3 import so3_state
rounds, steps, large = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3] == "large"
w0 = S.block()
if large:  # yaw beyond the reduction's threshold on every lane (the SO(3) state to match)
    for l in range(LANES):
        w0[(F_Y + 5) * LANES + l] += 2.0 + 0.1 * l
        y = w0[F_Y * LANES + l : (F_Y + 12) * LANES : LANES].copy()
        for f in (F_Z, F_ZT, F_ZA):
            w0[f * LANES + l : (f + 13) * LANES : LANES] = so3_state(y)
    VK._trig_block(w0)
def aligned_copy(w0):  # each round's block on a cache line (a misaligned copy is slower)
    out = np.zeros(w0.size + 8)
    k = (-out.ctypes.data % 64) // 8
    out = out[k : k + w0.size]
    out[:] = w0
    return out
cases = {"Euler plant": VK._step_block, "SO(3) plant": so3_plant.step_block}
for step in cases.values():
    S._fly(step, aligned_copy(w0), 10)
ns = {k: [] for k in cases}
for _ in range(rounds):
    for k, step in cases.items():
        w = aligned_copy(w0)
        t0 = time.process_time()
        if S._fly(step, w, steps) != 0:
            raise SystemExit(k + ": a lane stopped")
        ns[k].append((time.process_time() - t0) / (steps * LANES) * 1e9)
print(json.dumps({"ns": {k: statistics.median(v) for k, v in ns.items()}, "min": {k: min(v) for k, v in ns.items()},
                  "file": quadlaw.__file__}))
"""


def run(rev: Revision, rounds: int, steps: int, angles: str) -> dict[str, dict[str, float]]:
    """One process of the revision's tree: ns of CPU a vehicle-step per plant, the median
    ("ns") and the fastest ("min") of its rounds."""
    out = subprocess.run([rev.python, "-c", CHILD, str(rounds), str(steps), angles], env=rev.env,
                         capture_output=True, text=True, check=False, cwd=rev.tree)
    if out.returncode != 0:
        raise SystemExit(f"{rev.label}: {out.stderr[-2000:]}")
    got = json.loads(out.stdout.strip().splitlines()[-1])
    if not Path(got["file"]).resolve().is_relative_to(rev.tree.resolve()):
        raise SystemExit(f"{rev.label} imported quadlaw from {got['file']}")
    return {"ns": got["ns"], "min": got["min"]}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("rev_a")
    ap.add_argument("rev_b")
    ap.add_argument("--pairs", type=int, default=4)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--steps", type=int, default=200_000)
    ap.add_argument("--angles", choices=("small", "large"), default="small")
    args = ap.parse_args(argv)
    if args.pairs < 1 or args.rounds < 1 or args.steps < 1:
        raise SystemExit("block_step_ab.py: error: --pairs, --rounds and --steps must be >= 1")
    with tempfile.TemporaryDirectory(prefix="quadlaw-block-ab-") as tmp:
        a = Revision("a", args.rev_a, Path(tmp), sys.executable)
        b = Revision("b", args.rev_b, Path(tmp), sys.executable)
        a.warm()
        b.warm()
        got: dict[str, list[dict[str, dict[str, float]]]] = {"a": [], "b": []}
        loads = []
        for k in range(args.pairs):
            for rev in ((a, b) if k % 2 == 0 else (b, a)):
                got[rev.label].append(run(rev, args.rounds, args.steps, args.angles))
            loads.append(os.getloadavg()[0])
            print(f"pair {k + 1}/{args.pairs} done (load {loads[-1]:.1f})", flush=True)
        print(f"A = {args.rev_a} {a.commit[:10]}, B = {args.rev_b} {b.commit[:10]}; {args.angles} angles, "
              f"{args.pairs} pairs x {args.rounds} rounds of {args.steps} steps, 1 thread, CPU time; "
              f"load average {min(loads):.1f}-{max(loads):.1f} (shared machine)")
        for plant in got["a"][0]["ns"]:
            va, vb = [g["ns"][plant] for g in got["a"]], [g["ns"][plant] for g in got["b"]]
            ratio = [y / x for x, y in zip(va, vb)]
            fa, fb = min(g["min"][plant] for g in got["a"]), min(g["min"][plant] for g in got["b"])
            print(f"  {plant:12s} A {statistics.median(va):6.2f}  B {statistics.median(vb):6.2f} ns a vehicle-step;"
                  f"  B/A per pair: median {statistics.median(ratio):.3f} (min {min(ratio):.3f}, max {max(ratio):.3f});"
                  f"  fastest round A {fa:.2f}  B {fb:.2f} ({fb / fa:.3f})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
