"""Environment steps per second: ``quadlaw.gym.QuadlawVectorEnv`` (one compiled call of N
vehicles per step) against gymnasium's ``SyncVectorEnv`` over N single ``HoverEnv`` (a Python
loop of N one-vehicle calls), in the same run, same settings and the same random actions
(hover task, defaults: RK4 at 5 ms, control at 100 Hz, 5 s episodes, NEXT_STEP autoreset).

    python benchmarks/gym_bench.py [--envs 1024] [--steps 200] [--sync-steps 20] [--repeats 3] [--json]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np
from gymnasium.vector import SyncVectorEnv

import quadlaw.gym


def steps_per_second(envs, n: int, steps: int, repeats: int) -> float:
    """Median over repeats of n * steps / wall time, random actions in [-0.05, 0.05]."""
    rng = np.random.default_rng(0)
    actions = (rng.uniform(-0.05, 0.05, (steps, n, 4))).astype(np.float32)
    envs.reset(seed=0)
    envs.step(actions[0])  # warm
    rates = []
    for _ in range(repeats):
        envs.reset(seed=0)
        t0 = time.perf_counter()
        for k in range(steps):
            envs.step(actions[k])
        rates.append(n * steps / (time.perf_counter() - t0))
    return statistics.median(rates)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--envs", type=int, default=1024)
    ap.add_argument("--steps", type=int, default=200, help="vector steps per repeat (vector env)")
    ap.add_argument("--sync-steps", type=int, default=20, help="vector steps per repeat (SyncVectorEnv)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    vec = quadlaw.gym.QuadlawVectorEnv(a.envs, task="hover")
    t0 = time.perf_counter()
    sync = SyncVectorEnv([quadlaw.gym.HoverEnv for _ in range(a.envs)])
    build_sync = time.perf_counter() - t0
    rows = {}
    # alternate, so that a drift of the shared machine hits both
    for _ in range(2):
        rows.setdefault("vector", []).append(steps_per_second(vec, a.envs, a.steps, a.repeats))
        rows.setdefault("sync", []).append(steps_per_second(sync, a.envs, a.sync_steps, a.repeats))
    v, s = max(rows["vector"]), max(rows["sync"])
    out = {"num_envs": a.envs, "vector_steps_per_s": v, "sync_steps_per_s": s, "ratio": v / s,
           "sync_build_s": build_sync}
    if a.json:
        print(json.dumps(out))
        return
    print(f"num_envs = {a.envs} (hover, RK4 5 ms, control 100 Hz)")
    print(f"QuadlawVectorEnv        {v:12,.0f} env-steps/s   (runs: {', '.join(f'{x:,.0f}' for x in rows['vector'])})")
    print(f"SyncVectorEnv(HoverEnv) {s:12,.0f} env-steps/s   (runs: {', '.join(f'{x:,.0f}' for x in rows['sync'])})")
    print(f"ratio                   {v / s:12.1f} x")


if __name__ == "__main__":
    main()
