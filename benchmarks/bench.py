"""quadlaw benchmarks: medians of several runs, printed as a table (``--json``: one JSON
object on the last line).

(a) one closed-loop 10 s flight at 1 kHz, FL+PD, ideal actuators, full log, warm;
(b) closed-loop batch throughput (same controller and plant, final state and running metrics
    only) in vehicle-steps per second for N = 1, 100, 10 000 and 100 000;
(c) cold start: a fresh process from ``import quadlaw`` to the first result, with a warm
    compile cache and with an empty one.
Context rows: a user disturbance against the built-in kinds it rewrites
(``benchmarks/user_disturbance.py``), flights with events against the same without
(``benchmarks/events.py``), control at 100 Hz, 'zero' attitude derivatives, a disturbed batch and one under
the rotor plant (the kernels with option groups), a batch half of which
diverges at once (one fixed share per thread against chunks taken in turn), and the SO(3)
plant against the Euler plant (N = 1 and 10 000, same controller and flight, alternating).
Baseline in the same process: the same flight through the Python-controller slow path
(``PythonController`` wrapping the same built-in controller), so the ratio says what the
compiled loop buys; and the lean scalar kernel (``benchmarks/lean_kernel.py``: a plain 12-state
RK4 + PD, ``prange`` over vehicles) against fl-pd and se3 on the crazyflie preset's 1 m circle,
interleaved round by round, so every A/B carries the ratio to the scalar limit.

    python benchmarks/bench.py [--json] [--quick]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time

from alternate import alternate  # benchmarks/ is on sys.path when this runs as a script

import quadlaw
from quadlaw.control.evaluate import controller_output
from quadlaw.references import Step

try:
    from quadlaw.sim.vector import kernel as vector
except ImportError:  # a tree without the struct-of-arrays kernel
    vector = None

DT = 1e-3
REFERENCE = Step(end=(1.0, 0.0, 0.0))
COLD_SCRIPT = (
    "import time; t0 = time.perf_counter(); import quadlaw; "
    "quadlaw.simulate(quadlaw.preset('paper'), 'fl-pd', 'hover', duration=0.01, save_every=0); "
    "print(time.perf_counter() - t0)"
)


def _median_time(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def single_flight_ms(params, controller, repeats: int) -> float:
    quadlaw.simulate(params, controller, REFERENCE, duration=0.1)  # warm
    return 1e3 * _median_time(lambda: quadlaw.simulate(params, controller, REFERENCE, duration=10.0), repeats)


def python_path_ms(params, controller, duration: float) -> float:
    class Wrapped(quadlaw.PythonController):
        def compute(self, t, state, reference):
            return controller_output(controller, params, state, reference)[0]

    quadlaw.simulate(params, Wrapped(), REFERENCE, duration=0.01)  # warm: load its compiled code
    t = _median_time(lambda: quadlaw.simulate(params, Wrapped(), REFERENCE, duration=duration), 1)
    return 1e3 * t * (10.0 / duration)


def throughput(params, controller, n: int, repeats: int, **kw) -> tuple[float, float]:
    duration = {1: 10.0, 100: 10.0, 10_000: 1.0, 100_000: 0.2}.get(n, 1.0)
    quadlaw.simulate(params, controller, REFERENCE, duration=0.01, n_vehicles=n, save_every=0, **kw)
    t = _median_time(
        lambda: quadlaw.simulate(
            params, controller, REFERENCE, duration=duration, n_vehicles=n, save_every=0, **kw
        ),
        repeats,
    )
    return n * round(duration / DT) / t, duration


def half_diverging_s(params, controller, chunks_per_thread: int, repeats: int) -> float:
    """1 s of N = 10 000 where the first half of the vehicles tips over at once: how well the
    threads share what is left (``CHUNKS_PER_THREAD`` = 1 is one fixed share per thread)."""
    import numpy as np

    from quadlaw.sim import _kernel

    n = 10_000
    x0 = np.zeros((n, 12))
    x0[: n // 2, 3], x0[: n // 2, 9] = np.radians(84.0), 20.0
    kept = _kernel.CHUNKS_PER_THREAD
    _kernel.CHUNKS_PER_THREAD = chunks_per_thread
    try:
        run = lambda d: quadlaw.simulate(params, controller, REFERENCE, duration=d, initial_state=x0, save_every=0)  # noqa: E731
        run(0.01)
        return _median_time(lambda: run(1.0), repeats)
    finally:
        _kernel.CHUNKS_PER_THREAD = kept


def user_controller_rates(params, repeats: int) -> dict[str, float] | None:
    """N = 10 000 throughput of the user-controller template (examples/extending/my_controller.py,
    FL+PD with zero attitude derivatives as a numba step function) and of the built-in fl-pd
    with the same gains and option, alternating in this run; None if the tree has no template."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "examples" / "extending" / "my_controller.py"
    if not path.exists() or not hasattr(quadlaw, "UserController"):
        return None
    spec = importlib.util.spec_from_file_location("bench_my_controller", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    pair = {
        "user step function": module.make_controller(2.0, 20.0),
        "built-in fl-pd": quadlaw.make_controller(
            "fl-pd", omega_position=2.0, omega_attitude=20.0, damping=0.9, attitude_derivatives="zero"
        ),
    }
    return alternate({label: lambda c=ctrl: throughput(params, c, 10_000, 1)[0] for label, ctrl in pair.items()},
                     repeats)


def plant_rates(params, controller, repeats: int) -> dict[str, dict[str, float]] | None:
    """Throughput at N = 1 and N = 10 000 of the Euler plant and of the SO(3) plant
    (``plant="so3"``), same controller and flight, alternating in this run; None if the tree
    has no SO(3) plant."""
    import inspect

    if "plant" not in inspect.signature(quadlaw.simulate).parameters:
        return None
    out = {}
    for n in (1, 10_000):
        out[str(n)] = alternate({plant: lambda n=n, plant=plant: throughput(params, controller, n, 1, plant=plant)[0]
                                 for plant in ("euler", "so3")}, repeats)
    return out


def python_overhead_us(params, n: int, periods: int = 1000) -> float | None:
    """us per control period of a do-nothing PythonController (it returns the hover wrench)
    for N vehicles at 1 kHz: the cost of the Python path itself."""
    import numpy as np

    class Hover(quadlaw.PythonController):
        def compute(self, t, state, reference):
            return np.broadcast_to([params.hover_thrust, 0.0, 0.0, 0.0], (state.shape[0], 4))

    run = lambda d: quadlaw.simulate(params, Hover(), "hover", duration=d, n_vehicles=n, save_every=0)  # noqa: E731
    run(0.01)
    return 1e6 * _median_time(lambda: run(periods * DT), 3) / periods


def lean_ratios(rounds: int) -> dict[str, dict[str, float]]:
    """Vehicle-steps/s at N = 100 (10 s) and N = 10 000 (1 s) of the lean scalar kernel and of
    quadlaw fl-pd and se3 (crazyflie, 1 m circle at 0.2 Hz, 1 kHz, save_every=0), and with the
    struct-of-arrays kernel in the tree, fl-pd and se3 on the scalar kernel and fl-backstepping, interleaved
    in ``rounds`` rounds in this process: medians and each one's ratio to the lean kernel."""
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    import lean_kernel

    params = quadlaw.preset("crazyflie")
    circle = quadlaw.references.Circle(radius=1.0, frequency=0.2)
    out = {}
    for n, duration in ((100, 10.0), (10_000, 1.0)):
        runs = {
            "lean": lambda: lean_kernel.rate(params, n, duration),
            "fl-pd": lambda: _circle_rate(params, "fl-pd", circle, n, duration),
            "se3": lambda: _circle_rate(params, "se3", circle, n, duration),
        }
        if vector is not None:  # the same flights on the scalar kernel, the vector one's baseline
            runs["se3 scalar kernel"] = lambda: _circle_rate(params, "se3", circle, n, duration, vector=False)
            runs["fl-pd scalar kernel"] = lambda: _circle_rate(params, "fl-pd", circle, n, duration, vector=False)
            runs["fl-backstepping"] = lambda: _circle_rate(params, "fl-backstepping", circle, n, duration)
        med = alternate(runs, rounds, warm=runs)
        out[str(n)] = {**med, **{f"{k}/lean": med[k] / med["lean"] for k in runs if k != "lean"}}
    return out


def se3_single_flight_ms(rounds: int) -> dict[str, float] | None:
    """One 10 s se3 flight with the full log (crazyflie, 1 m circle) on the vector kernel and on
    the scalar kernel, interleaved, medians in ms; None if the tree has no vector kernel."""
    if vector is None:
        return None
    params = quadlaw.preset("crazyflie")
    circle = quadlaw.references.Circle(radius=1.0, frequency=0.2)
    def on_kernel(vector_on: bool, duration: float):
        def run() -> float:  # ms of the flight alone
            kept = vector_enabled(vector_on)
            try:
                t0 = time.perf_counter()
                quadlaw.simulate(params, "se3", circle, duration=duration)
                return 1e3 * (time.perf_counter() - t0)
            finally:
                vector_enabled(kept)
        return run

    kernels = {"vector kernel": True, "scalar kernel": False}
    return alternate({label: on_kernel(on, 10.0) for label, on in kernels.items()}, rounds,
                     warm={label: on_kernel(on, 0.1) for label, on in kernels.items()})


def _circle_rate(params, controller: str, circle, n: int, duration: float, vector: bool = True) -> float:
    """Vehicle-steps/s of one flight; vector=False: on the scalar kernel even where the
    struct-of-arrays kernel (quadlaw.sim.vector, when the tree has it) covers it."""
    kept = vector_enabled(vector)
    try:
        t0 = time.perf_counter()
        quadlaw.simulate(params, controller, circle, duration=duration, n_vehicles=n, save_every=0)
        return n * round(duration / DT) / (time.perf_counter() - t0)
    finally:
        vector_enabled(kept)


def vector_enabled(on: bool) -> bool:
    """Switch the struct-of-arrays kernel on or off (a tree without it: nothing); the old state."""
    if vector is None:
        return False
    switch = getattr(vector, "routing", vector)  # the switch's module (older trees: the kernel's)
    kept = switch.ENABLED
    switch.ENABLED = on
    return kept


def machine_probe_ns(repeats: int) -> float:
    """ns per sin+cos pair (one libm sincos) in compiled code: a yardstick for the machine's
    speed at the time of the run (a step of the plant needs twelve)."""
    import math

    import numba

    @numba.njit(cache=False)
    def loop(n: int) -> float:
        acc = 0.0
        for i in range(n):
            a = 0.3 + i * 1e-7
            acc += math.sin(a) + math.cos(a)
        return acc

    n = 5_000_000
    loop(10)
    return 1e9 * _median_time(lambda: loop(n), repeats) / n


def cold_start_s(repeats: int) -> tuple[float, float]:
    warm = []
    for _ in range(repeats):
        out = subprocess.run([sys.executable, "-c", COLD_SCRIPT], capture_output=True, text=True, check=True)
        warm.append(float(out.stdout.strip().splitlines()[-1]))
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, QUADLAW_CACHE_DIR=tmp)
        out = subprocess.run([sys.executable, "-c", COLD_SCRIPT], capture_output=True, text=True, check=True, env=env)
        first = float(out.stdout.strip().splitlines()[-1])
    return statistics.median(warm), first


def _default_chunks() -> int:
    from quadlaw.sim import _kernel

    return _kernel.CHUNKS_PER_THREAD


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print one JSON object on the last line")
    ap.add_argument("--quick", action="store_true", help="fewer repeats, no N = 100 000")
    args = ap.parse_args(argv)
    repeats = 3 if args.quick else 7
    params = quadlaw.preset("paper")
    controller = quadlaw.make_controller("fl-pd")
    sizes = (1, 100, 10_000) if args.quick else (1, 100, 10_000, 100_000)

    single = single_flight_ms(params, controller, repeats)
    per_mode = {
        mode: single_flight_ms(params, quadlaw.make_controller("fl-pd", attitude_derivatives=mode), repeats)
        for mode in ("zero", "flat", "closed-loop", "filter", "bounded")
    }
    slow = python_path_ms(params, controller, duration=1.0)
    rates = {}
    for n in sizes:
        rates[str(n)], _ = throughput(params, controller, n, 3 if n >= 10_000 else repeats)
    context = {
        "N=10000, control at 100 Hz": throughput(params, controller, 10_000, 3, control_rate=100.0)[0],
        "N=10000, attitude derivatives 'zero'": throughput(
            params, quadlaw.make_controller("fl-pd", attitude_derivatives="zero"), 10_000, 3
        )[0],
        # the kernels with option groups: a disturbance (fig. 8's z += sin x), the rotor plant
        "N=10000, disturbed (z += sin x)": throughput(
            params, controller, 10_000, 3, disturbance=quadlaw.disturbances.SinusoidDelta()
        )[0],
        "N=10000, rotor plant": throughput(params, controller, 10_000, 3, actuators="rotors")[0],
    }
    balance = {
        "one share per thread": half_diverging_s(params, controller, 1, 3),
        "chunks taken in turn (default)": half_diverging_s(params, controller, _default_chunks(), 3),
    }
    # Cost split per vehicle-step per thread, from two rows above: at 1 kHz control a step costs
    # plant + controller, at 100 Hz plant + controller / 10.
    threads = int(__import__("numba").config.NUMBA_NUM_THREADS)
    t_1k = threads / rates["10000"]
    t_100 = threads / context["N=10000, control at 100 Hz"]
    controller_ns = 1e9 * (t_1k - t_100) / 0.9
    split = {"plant_ns_per_step": 1e9 * t_1k - controller_ns, "controller_ns_per_sample": controller_ns}
    user = user_controller_rates(params, 3)
    try:  # benchmarks/ is on sys.path when this runs as a script
        from user_disturbance import user_disturbance_rates
    except ImportError:  # a tree without user disturbances
        disturb = None
    else:
        disturb = user_disturbance_rates(params, 10_000, 3)
    try:
        from events import event_rates
    except ImportError:  # a tree without events
        events = None
    else:
        events = event_rates(params, 10_000, 3)
    plants = plant_rates(params, controller, 3)
    overhead = {f"N={n}": python_overhead_us(params, n) for n in (1, 100)}
    lean = lean_ratios(3)
    se3_single = se3_single_flight_ms(repeats)
    warm, first = cold_start_s(3 if not args.quick else 1)
    probe = machine_probe_ns(repeats)

    rows = [
        ("(a) single 10 s flight, full log (warm)", f"{single:.1f} ms", "< 20 ms"),
        ("    same flight, Python-controller path", f"{slow:.0f} ms", f"x{slow / single:.0f} slower"),
    ]
    for mode, ms in per_mode.items():
        rows.append((f"    same flight, attitude derivatives '{mode}'", f"{ms:.1f} ms", f"x{ms / single:.2f}"))
    for n, r in rates.items():
        rows.append((f"(b) throughput N = {int(n):,}", f"{r / 1e6:.2f} M vehicle-steps/s", ">= 5 M at 10 000"))
    for label, r in context.items():
        rows.append((f"    {label}", f"{r / 1e6:.2f} M vehicle-steps/s", "context"))
    for label, t in balance.items():
        rows.append((f"    N=10000, half diverging at once, {label}", f"{t:.2f} s", "context"))
    if user is not None:
        for label, r in user.items():
            rows.append((f"    N=10000, zero derivatives, {label}", f"{r / 1e6:.2f} M vehicle-steps/s",
                         f"x{r / user['built-in fl-pd']:.2f}"))
    if disturb is not None:
        base = disturb["built-in world-force + body-torque"]
        for label, r in disturb.items():
            rows.append((f"    N=10000, {label}", f"{r / 1e6:.2f} M vehicle-steps/s", f"x{r / base:.2f}"))
    if events is not None:
        base = events["rotor plant, no event"]
        for label, r in events.items():
            rows.append((f"    N=10000, pid, {label}", f"{r / 1e6:.2f} M vehicle-steps/s", f"x{r / base:.2f}"))
    if plants is not None:
        for n, pair in plants.items():
            for plant, r in pair.items():
                rows.append((f"    N={int(n):,}, {'SO(3)' if plant == 'so3' else 'Euler'} plant",
                             f"{r / 1e6:.2f} M vehicle-steps/s", f"x{r / pair['euler']:.2f}"))
    for n, row in lean.items():
        rows.append((f"    N={int(n):,} circle (crazyflie), lean scalar kernel", f"{row['lean'] / 1e6:.2f} M vehicle-steps/s",
                     "the scalar limit"))
        for label in [k for k in row if k != "lean" and "/" not in k]:
            rows.append((f"    N={int(n):,} circle (crazyflie), {label}", f"{row[label] / 1e6:.2f} M vehicle-steps/s",
                         f"x{row[label + '/lean']:.2f} lean"))
    if se3_single is not None:
        for label, ms in se3_single.items():
            rows.append((f"    single 10 s se3 flight, full log, {label}", f"{ms:.1f} ms",
                         f"x{ms / se3_single['scalar kernel']:.2f}"))
    for label, us in overhead.items():
        rows.append((f"    Python path, do-nothing controller, {label}", f"{us:.1f} us/period", "overhead"))
    rows.append(("    per thread: plant per RK4 step", f"{split['plant_ns_per_step']:.0f} ns", "derived"))
    rows.append(("    per thread: controller per sample", f"{split['controller_ns_per_sample']:.0f} ns", "derived"))
    rows.append(("    machine probe: one sin+cos in compiled code", f"{probe:.1f} ns", "yardstick"))
    rows.append(("(c) cold start, warm compile cache", f"{warm:.2f} s", "< 2 s"))
    rows.append(("    cold start, empty compile cache", f"{first:.1f} s", "< 15 s"))
    try:
        from rich.console import Console
        from rich.table import Table

        table = Table(title="quadlaw benchmarks (medians)")
        for col in ("measure", "value", "target / ratio"):
            table.add_column(col)
        for r in rows:
            table.add_row(*r)
        Console().print(table)
    except ImportError:  # pragma: no cover
        for r in rows:
            print(" | ".join(r))
    result = {
        "single_flight_ms": single,
        "vehicle_steps_per_s": rates,
        "cold_start_s": {"warm_cache": warm, "empty_cache": first},
        "python_path_single_flight_ms": slow,
        "single_flight_ms_by_derivative_mode": per_mode,
        "vehicle_steps_per_s_context": context,
        "cost_split_per_thread": split,
        "half_diverging_batch_s": balance,
        "machine_probe_sincos_ns": probe,
        "user_controller_vehicle_steps_per_s": user,
        "user_disturbance_vehicle_steps_per_s": disturb,
        "events_vehicle_steps_per_s": events,
        "plant_vehicle_steps_per_s": plants,
        "python_path_overhead_us_per_period": overhead,
        "lean_kernel_vehicle_steps_per_s": lean,
        "se3_single_flight_ms": se3_single,
        "config": {
            "controller": f"fl-pd ({controller.attitude_derivatives} attitude derivatives)",
            "vehicle": "paper",
            "reference": REFERENCE.describe(),
            "dt_s": DT,
            "control_rate_hz": 1.0 / DT,
            "actuators": "ideal",
            "single_flight": "10 s, full log (save_every=1), median of %d" % repeats,
            "throughput": "save_every=0 (final state and running metrics), durations 10/10/1/0.2 s for N = 1/100/1e4/1e5",
            "machine": f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}",
            "numba_threads": int(__import__("numba").get_num_threads()),
            "quadlaw": quadlaw.__version__,
        },
    }
    if args.json:
        print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
