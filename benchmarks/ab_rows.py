"""bench.py's rows that ``ab.py`` reads as lost (events, user disturbances, the Python path,
the half-diverging batch, fl-pd against the lean kernel, the warm start) across several
source trees, alternated process by process, in absolute rates and CPU time as well as ratios.

    python benchmarks/ab_rows.py TREE_A TREE_B [TREE_C ...]
        [--rows events,disturbance,python,diverging,lean,plant,start] [--rounds 6] [--repeats 3] [--n 10000]
        [--python-seconds 20]

Rows: ``events``, ``disturbance`` and ``python`` as below; ``diverging``: bench.py's
half-diverging batch (N vehicles, the first half tipped over at once, the default chunks);
``lean``: bench.py's lean-ratio circle at N vehicles, the lean kernel (this script's
``lean_kernel.py``, the same code for every tree) and fl-pd, so "of its group's first case" is
fl-pd/lean; ``plant``: bench.py's plant rows, fl-pd on the 1 m step on the Euler and the SO(3)
plant, one vehicle for 10 s a timed flight (the scalar kernel) and N vehicles for 1 s; ``start``: bench.py's warm start (a fresh process importing quadlaw and flying
0.01 s, the compile cache warm), its CPU time the child process's (user + system).

A tree is a directory with ``src/quadlaw`` (``git archive REV | tar -x -C DIR``); each gets
its own compile cache (``<tree>/.cache-ab``, warmed by a first process). Every tree flies the
same cases, written here once with the public API (``events.py``'s and
``user_disturbance.py``'s flights, ``bench.python_overhead_us``'s do-nothing controller), so
only the library differs. A round runs one process per tree, in an order that rotates; each
process times every case ``--repeats`` times, the cases interleaved, and reports per case
the median wall rate and the median CPU rate (work over ``time.process_time``, all threads:
a process waiting for a core is not charged for the wait). It also reports which kernel flew
each batch case (the vector kernel or the scalar one), so a ratio of two cases says whether
it compares two kernels. Printed: per case and tree the median over rounds of both rates, its
ratio to TREE_A, the median and range of the per-round ratios, and the load. The machine may
be shared: read the CPU columns and the per-round ratios.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

from ab import source_trees  # benchmarks/ is on sys.path when this runs as a script

CHILD = r"""
import json, statistics, sys, time
import numba, numpy as np
import quadlaw
from quadlaw.references import Step
from quadlaw.disturbances import BodyTorque, ExternalForce

rows, n, repeats = sys.argv[1].split(","), int(sys.argv[2]), int(sys.argv[3])
PY_SECONDS = float(sys.argv[6])  # simulated seconds of a Python-path flight (1 kHz: periods / 1000)
p = quadlaw.preset("paper")
DT = 1e-3
used = {}

try:
    from quadlaw.sim import vector as _vector
    from quadlaw.sim.vector import kernel as _vk
    _orig = _vk.run_batch_if_covered
    def _spy(args, work=None):
        got = _orig(args, work=work)
        used[_current[0]] = "vector" if got else "scalar"
        return got
    _vk.run_batch_if_covered = _spy
    _vector.run_batch_if_covered = _spy
except ImportError:
    pass
_current = [None]

cases = {}
if "events" in rows:
    ref = Step(end=(0.5, 0.0, 0.5))
    ev = {"events: rotor plant, no event": None,
          "events: a rotor at 80 % from 0.5 s": [quadlaw.Event(at=0.5, rotor=(0, 0.8))],
          "events:   and a payload drop when z > 0.4": [quadlaw.Event(at=0.5, rotor=(0, 0.8)),
                                                   quadlaw.Event(when="z > 0.4", scale={"mass": 0.8})]}
    for label, e in ev.items():
        cases[label] = (lambda dur, e=e: quadlaw.simulate(p, "pid", ref, duration=dur, n_vehicles=n, save_every=0,
                                                          actuators="rotors", events=e), n * 1000)
if "disturbance" in rows:
    FT = quadlaw.Layout("force and torque", [quadlaw.Field("t_on", 1, "s"), quadlaw.Field("force", 3, "N"),
                                             quadlaw.Field("torque", 3, "N m")])

    @numba.njit(nogil=True)
    def constant_force(t, state, wrench, rotor_speed, vehicle, params, dstate, out):
        if t >= params[0]:
            out[0], out[1], out[2] = params[1], params[2], params[3]
            out[3], out[4], out[5] = params[4], params[5], params[6]

    sys.path.insert(0, sys.argv[4])
    import importlib.util
    spec = importlib.util.spec_from_file_location("bench_ground_effect", sys.argv[4] + "/ground_effect.py")
    mod = importlib.util.module_from_spec(spec); sys.modules[spec.name] = mod; spec.loader.exec_module(mod)
    force, torque = (0.2, -0.1, 0.3), (0.001, 0.0, -0.002)
    ds = {"disturbance: built-in world-force + body-torque": [ExternalForce(force=force), BodyTorque(torque=torque)],
          "disturbance: UserDisturbance, the same": [
              quadlaw.UserDisturbance(constant_force, FT, dict(t_on=0.0, force=force, torque=torque))],
          "disturbance: UserDisturbance, ground effect": [mod.make_ground_effect(0.1)]}
    ref2 = Step(end=(1.0, 0.0, 0.5))
    for label, d in ds.items():
        cases[label] = (lambda dur, d=d: quadlaw.simulate(p, "fl-pd", ref2, d, duration=dur, n_vehicles=n,
                                                          save_every=0), n * 1000)
if "python" in rows:
    class Hover(quadlaw.PythonController):
        def compute(self, t, state, reference):
            return np.broadcast_to([p.hover_thrust, 0.0, 0.0, 0.0], (state.shape[0], 4))
    for m in (1, 100):
        # rate: control periods per second (bench.py prints its inverse, us/period)
        # a period is mostly Python: PY_SECONDS (not 1 s) per timed flight, or one flight's rate
        # moves 2x with the process
        cases[f"python path: do-nothing, N = {m} (periods/s)"] = (
            lambda dur, m=m: quadlaw.simulate(p, Hover(), "hover", duration=dur * PY_SECONDS, n_vehicles=m,
                                              save_every=0), 1000 * PY_SECONDS)

if "diverging" in rows:
    # bench.half_diverging_s with the default chunking: the first half tips over at once
    x0 = np.zeros((n, 12))
    x0[: n // 2, 3], x0[: n // 2, 9] = np.radians(84.0), 20.0
    ref1 = Step(end=(1.0, 0.0, 0.0))
    cases["diverging: half at once, default chunks"] = (
        lambda dur: quadlaw.simulate(p, "fl-pd", ref1, duration=dur, initial_state=x0, save_every=0), n * 1000)
if "lean" in rows:
    # bench.lean_ratios's N-vehicle circle: the lean kernel (this script's copy) and fl-pd
    sys.path.insert(0, sys.argv[5])
    import lean_kernel
    cf = quadlaw.preset("crazyflie")
    circle = quadlaw.references.Circle(radius=1.0, frequency=0.2)
    cases["lean: lean scalar kernel, circle"] = (lambda dur: lean_kernel.rate(cf, n, dur), n * 1000)
    cases["lean: fl-pd, circle"] = (
        lambda dur: quadlaw.simulate(cf, "fl-pd", circle, duration=dur, n_vehicles=n, save_every=0), n * 1000)
if "plant" in rows:
    # bench.plant_rates: fl-pd on the 1 m step, no log, the Euler and the SO(3) plant; N = 1 for
    # 10 s a timed flight (the scalar kernel), N vehicles for 1 s
    ref3 = Step(end=(1.0, 0.0, 0.0))
    for m, secs in ((1, 10.0), (n, 1.0)):
        for plant in ("euler", "so3"):
            cases[f"plant: {plant}, N = {m}"] = (
                lambda dur, m=m, secs=secs, plant=plant: quadlaw.simulate(
                    p, "fl-pd", ref3, duration=dur * secs, n_vehicles=m, save_every=0, plant=plant),
                m * 1000 * secs)
if "start" in rows:
    # bench.cold_start_s's warm start: a fresh process, import and a 0.01 s flight, the
    # compile cache warm; its CPU time is the child's (resource.RUSAGE_CHILDREN)
    import resource, subprocess
    START = ("import quadlaw; quadlaw.simulate(quadlaw.preset('paper'), 'fl-pd', 'hover', duration=0.01, "
             "save_every=0)")

    def _start(dur):
        if dur < 0.1:
            subprocess.run([sys.executable, "-c", START], check=True)
            return
        r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        subprocess.run([sys.executable, "-c", START], check=True)
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        _child_cpu[0] = (r1.ru_utime + r1.ru_stime) - (r0.ru_utime + r0.ru_stime)
    cases["start: warm start (starts/s)"] = (_start, 1)
_child_cpu = [None]

for label, (fly, _) in cases.items():
    _current[0] = label
    fly(0.01)  # warm: compiles or loads
wall = {k: [] for k in cases}
cpu = {k: [] for k in cases}
for _ in range(repeats):
    for label, (fly, work) in cases.items():
        _current[0] = label
        w0, c0 = time.perf_counter(), time.process_time()
        _child_cpu[0] = None
        fly(1.0)
        c1, w1 = time.process_time(), time.perf_counter()
        if _child_cpu[0] is not None:  # the work ran in a child process
            c0, c1 = 0.0, _child_cpu[0]
        wall[label].append(work / (w1 - w0)); cpu[label].append(work / (c1 - c0))
print(json.dumps({"wall": {k: statistics.median(v) for k, v in wall.items()},
                  "cpu": {k: statistics.median(v) for k, v in cpu.items()},
                  "kernel": used, "file": quadlaw.__file__, "threads": numba.config.NUMBA_NUM_THREADS}))
"""


ROWS = ("events", "disturbance", "python", "diverging", "lean", "plant", "start")


def run(tree: Path, rows: str, n: int, repeats: int, examples: Path, python_seconds: float = 20.0) -> dict:
    """One process of ``tree`` flying the cases of ``rows``: its JSON (rates, kernels, file)."""
    env = dict(os.environ, PYTHONPATH=str(tree / "src"), QUADLAW_CACHE_DIR=str(tree / ".cache-ab"),
               QUADLAW_QUIET="1")
    env.pop("NUMBA_DISABLE_JIT", None)
    out = subprocess.run([sys.executable, "-c", CHILD, rows, str(n), str(repeats), str(examples),
                          str(Path(__file__).resolve().parent), str(python_seconds)], env=env,
                         capture_output=True, text=True, cwd=tree, check=False)
    if out.returncode != 0:
        raise SystemExit(f"{tree}: {out.stderr[-2000:]}")
    got = json.loads(out.stdout.strip().splitlines()[-1])
    if not Path(got["file"]).resolve().is_relative_to(tree.resolve()):
        raise SystemExit(f"{tree} imported quadlaw from {got['file']}")
    return got


def _first(rates: dict[str, float], case: str) -> str:
    """The first case of ``case``'s group (the label's words before the colon): its base."""
    group = case.split(":")[0]
    return next(k for k in rates if k.split(":")[0] == group)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("trees", nargs="+", type=Path)
    ap.add_argument("--rows", default="events,disturbance,python", help="comma-separated, of: " + ", ".join(ROWS))
    ap.add_argument("--rounds", type=int, default=6)
    ap.add_argument("--repeats", type=int, default=3, help="timed flights per case per process")
    ap.add_argument("--n", type=int, default=10_000, help="vehicles of the events and disturbance flights")
    ap.add_argument("--python-seconds", type=float, default=20.0,
                    help="simulated seconds of each timed Python-path flight (1000 control periods a second)")
    args = ap.parse_args(argv)
    trees = source_trees(args.trees)
    if args.rounds < 1 or args.repeats < 1 or args.n < 1:
        raise SystemExit("--rounds, --repeats and --n: each at least 1")
    if not 0.01 <= args.python_seconds <= 3600:
        raise SystemExit("--python-seconds: between 0.01 and 3600")
    unknown = set(args.rows.split(",")) - set(ROWS)
    if unknown:
        raise SystemExit(f"--rows: {sorted(unknown)} not among {', '.join(ROWS)}")
    examples = Path(__file__).resolve().parents[1] / "examples" / "extending"
    for t in trees:
        got = run(t, args.rows, args.n, 1, examples, 0.5)  # warms its compile cache
        print(f"{t.name}: threads {got['threads']}, kernels " + ", ".join(f"{k}: {v}" for k, v in got["kernel"].items()),
              flush=True)
    res: dict[Path, list[dict]] = {t: [] for t in trees}
    loads = []
    for r in range(args.rounds):
        order = trees[r % len(trees):] + trees[:r % len(trees)]
        for t in order:
            loads.append(os.getloadavg()[0])
            res[t].append(run(t, args.rows, args.n, args.repeats, examples, args.python_seconds))
        print(f"round {r + 1}/{args.rounds} done (load {os.getloadavg()[0]:.1f})", flush=True)
    a = trees[0]
    print(f"{args.rounds} rounds, {args.repeats} flights per case per process; load {min(loads):.1f}-{max(loads):.1f}")
    for key in ("wall", "cpu"):
        print(f"{key}: rate (M vehicle-steps/s; python rows: periods/s), median over rounds; / {a.name}: "
              "ratio of medians, then per-round ratios median [min, max]")
        for case in res[a][0][key]:
            print(f"  {case}")
            for t in trees:
                vals = [g[key][case] for g in res[t]]
                ratios = [g[key][case] / ga[key][case] for g, ga in zip(res[t], res[a])]
                scale = 1.0 if case.startswith(("python", "start")) else 1e-6
                print(f"    {t.name:20s} {statistics.median(vals) * scale:10.3f}  x{statistics.median(vals) / statistics.median([g[key][case] for g in res[a]]):.3f}"
                      f"  per round {statistics.median(ratios):.3f} [{min(ratios):.3f}, {max(ratios):.3f}]"
                      f"  of its group's first case x{statistics.median([g[key][case] / g[key][_first(g[key], case)] for g in res[t]]):.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
