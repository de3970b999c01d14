"""The A/B gate's two rows, tightly alternated: a single 10 s flight (fl-pd, full log, ms)
and N = 10 000 throughput (fl-pd, 1 s, vehicle-steps/s) of two git revisions; beside them the
Python path's overhead (us per ``Simulation.step()`` of one period, a do-nothing
``PythonController``, N = 1, as ``benchmarks/python_path.py`` times it).

``benchmarks/ab.py`` alternates whole ``bench.py`` runs (minutes each); on a shared machine
whose speed drifts by more than the effect being measured within such a run, its medians
compare different machines. Here each pair is one short process per revision, A then B
(then B then A: the order alternates), each timing both rows, so a pair sees nearly the same
machine; the ratio reported is the median of the per-pair ratios, beside each revision's
median. Exports, caches and the import check are ab.py's.

Beside the wall-clock rows, the single flight and the Python path in CPU time of the calling
thread (``time.thread_time``; both run in it): a process that waits for a core, on a machine
shared with other work, is not charged for the wait, so these rows hold under load where the
wall-clock rows do not (cache and core sharing still cost CPU time).

    python benchmarks/ab_gate.py REV_A REV_B [--pairs 8]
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
from ab import Revision  # noqa: E402

CHILD = r"""
import json, statistics, time
import numpy as np
import quadlaw
from quadlaw.references import Step
p, ref = quadlaw.preset("paper"), Step(end=(1.0, 0.0, 0.0))
c = quadlaw.make_controller("fl-pd")
quadlaw.simulate(p, c, ref, duration=0.1)
quadlaw.simulate(p, c, ref, duration=0.01, n_vehicles=10000, save_every=0)
def med(fn, k, clock=time.perf_counter):
    ts = []
    for _ in range(k):
        t0 = clock(); fn(); ts.append(clock() - t0)
    return statistics.median(ts)
single = 1e3 * med(lambda: quadlaw.simulate(p, c, ref, duration=10.0), 7)
single_cpu = 1e3 * med(lambda: quadlaw.simulate(p, c, ref, duration=10.0), 7, time.thread_time)
rate = 10000 * 1000 / med(lambda: quadlaw.simulate(p, c, ref, duration=1.0, n_vehicles=10000, save_every=0), 3)
class Hover(quadlaw.PythonController):
    def reset(self, n_vehicles, params):
        self.u = np.array([params.hover_thrust, 0.0, 0.0, 0.0])
    def compute(self, t, state, reference):
        return np.broadcast_to(self.u, (state.shape[0], 4))
def stepped():
    sim = quadlaw.Simulation(p, Hover(), "hover", duration=2.0, save_every=0)
    for _ in range(2000):
        sim.step()
stepped()
step_us = 1e6 * med(stepped, 5) / 2000
step_cpu_us = 1e6 * med(stepped, 5, time.thread_time) / 2000
print(json.dumps({"single_flight_ms": single, "n10000_vehicle_steps_per_s": rate, "python_step_us_per_period": step_us,
                  "single_flight_cpu_ms": single_cpu, "python_step_cpu_us_per_period": step_cpu_us,
                  "file": quadlaw.__file__}))
"""


def run(rev: Revision) -> dict:
    out = subprocess.run([rev.python, "-c", CHILD], env=rev.env, capture_output=True, text=True, cwd=rev.tree)
    if out.returncode != 0:
        raise SystemExit(f"{rev.label}: {out.stderr[-2000:]}")
    got = json.loads(out.stdout.strip().splitlines()[-1])
    if not Path(got["file"]).resolve().is_relative_to(rev.tree.resolve()):
        raise SystemExit(f"{rev.label} imported quadlaw from {got['file']}")
    return got


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("rev_a")
    ap.add_argument("rev_b")
    ap.add_argument("--pairs", type=int, default=8)
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="quadlaw-ab-gate-") as tmp:
        a = Revision("a", args.rev_a, Path(tmp), sys.executable)
        b = Revision("b", args.rev_b, Path(tmp), sys.executable)
        a.warm()
        b.warm()
        rows = {name: ([], [], []) for name in (
            "single_flight_ms", "n10000_vehicle_steps_per_s", "python_step_us_per_period",
            "single_flight_cpu_ms", "python_step_cpu_us_per_period")}
        for k in range(args.pairs):
            first, second = (a, b) if k % 2 == 0 else (b, a)
            r1, r2 = run(first), run(second)
            ra, rb = (r1, r2) if first is a else (r2, r1)
            for name, (va, vb, ratio) in rows.items():
                va.append(ra[name])
                vb.append(rb[name])
                ratio.append(rb[name] / ra[name])
            print(f"pair {k + 1}/{args.pairs}: single {ra['single_flight_ms']:.1f} / {rb['single_flight_ms']:.1f} ms, "
                  f"N=10000 {ra['n10000_vehicle_steps_per_s'] / 1e6:.2f} / {rb['n10000_vehicle_steps_per_s'] / 1e6:.2f} M/s, "
                  f"Python step {ra['python_step_us_per_period']:.1f} / {rb['python_step_us_per_period']:.1f} us; "
                  f"CPU: single {ra['single_flight_cpu_ms']:.2f} / {rb['single_flight_cpu_ms']:.2f} ms, "
                  f"Python step {ra['python_step_cpu_us_per_period']:.1f} / {rb['python_step_cpu_us_per_period']:.1f} us "
                  f"(load {os.getloadavg()[0]:.1f})", flush=True)
        print(f"A = {args.rev_a} {a.commit[:10]}, B = {args.rev_b} {b.commit[:10]}, {args.pairs} pairs")
        for name, (va, vb, ratio) in rows.items():
            print(f"{name:28s} A {statistics.median(va):10.4g}  B {statistics.median(vb):10.4g}  "
                  f"B/A per pair: median {statistics.median(ratio):.3f} (min {min(ratio):.3f}, max {max(ratio):.3f})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
