"""The line quadlaw prints before it compiles a kernel that is not in the disk cache."""

from __future__ import annotations

import logging
import os
import subprocess
import sys

import numba
import numpy as np
import pytest

from quadlaw import _compile
from quadlaw.sim import precompile as planner

JIT_OFF = os.environ.get("NUMBA_DISABLE_JIT", "0") not in ("", "0")

# The simulator calls ensure_compiled before its compiled loop.
CHILD = r"""
import quadlaw

for _ in range(2):
    quadlaw.simulate(quadlaw.preset("paper"), "fl-pd", "hover", duration=0.01, save_every=0)
print("ok")
"""


STEP_HITS = r"""
from quadlaw.control.families import FAMILIES
from quadlaw.control.step import LOOP_SIGNATURE

print(FAMILIES.by_name("fl").step_function().dispatcher.stats.cache_hits.get(LOOP_SIGNATURE.args, 0))
"""


def _notices(stderr: str) -> tuple[list[str], list[str]]:
    lines = stderr.splitlines()
    return [s for s in lines if s.startswith("quadlaw: compiling ")], [s for s in lines if s.startswith("quadlaw: compiled in ")]


@pytest.mark.skipif(JIT_OFF, reason="nothing is compiled with NUMBA_DISABLE_JIT=1")
def test_first_flight_says_it_compiles_once_and_a_second_process_says_nothing(tmp_path):
    import shutil
    from pathlib import Path

    import quadlaw
    from quadlaw import _jit

    # A fresh cache that lacks the simulation kernel but has its callees (copied from this
    # session's cache), so that the child compiles only the kernel: a few seconds, not eight.
    quadlaw.simulate(quadlaw.preset("paper"), "fl-pd", "hover", duration=0.01, save_every=0)
    kernel = ("_kernel._run_range",)
    src = Path(_jit.CACHE_DIR)
    shutil.copytree(src, tmp_path / src.name, ignore=lambda d, names: [n for n in names if n.startswith(kernel)])
    env = {k: v for k, v in os.environ.items() if k != "QUADLAW_QUIET"}
    env["QUADLAW_CACHE_DIR"] = str(tmp_path)
    first = subprocess.run([sys.executable, "-c", CHILD], env=env, capture_output=True, text=True, check=True)
    compiling, done = _notices(first.stderr)
    assert len(compiling) == 1 and len(done) == 1, first.stderr
    assert "simulation kernel" in compiling[0] and "once per machine" in compiling[0]
    assert ".py:" not in first.stderr  # no source tags
    second = subprocess.run([sys.executable, "-c", CHILD], env=env, capture_output=True, text=True, check=True)
    assert _notices(second.stderr) == ([], []), second.stderr
    assert first.stdout.strip() == second.stdout.strip() == "ok"


@pytest.mark.skipif(JIT_OFF, reason="nothing is compiled with NUMBA_DISABLE_JIT=1")
def test_kernel_and_step_compile_at_once_in_two_processes(tmp_path):
    """An empty cache for both the kernel and the family's step, an idle core (forced here):
    one line for both, the step compiled by the worker process (this process loads it from the
    disk cache: a cache hit) and the kernel here, and the next process loads both silently.
    The program is a script without a ``__main__`` guard, as a user's often is: the worker
    must not run it again (it would print "ok" twice)."""
    import shutil
    from pathlib import Path

    import quadlaw
    from quadlaw import _jit

    quadlaw.simulate(quadlaw.preset("paper"), "fl-pd", "hover", duration=0.01, save_every=0)
    missing = ("_kernel._run_range", "cascade.step_fl-")
    src = Path(_jit.CACHE_DIR)
    shutil.copytree(src, tmp_path / src.name, ignore=lambda d, names: [n for n in names if n.startswith(missing)])
    env = {k: v for k, v in os.environ.items() if k != "QUADLAW_QUIET"}
    env.update(QUADLAW_CACHE_DIR=str(tmp_path), QUADLAW_COMPILE_WORKERS="2")
    script = tmp_path / "first_flight.py"
    script.write_text(CHILD + STEP_HITS)
    first = subprocess.run([sys.executable, str(script)], env=env, capture_output=True, text=True, check=True)
    compiling, done = _notices(first.stderr)
    assert len(compiling) == 1 and len(done) == 1, first.stderr
    assert "simulation kernel" in compiling[0] and "fl controller step, 2 at a time" in compiling[0]
    assert first.stdout.split() == ["ok", "1"], first.stdout  # the worker's step, loaded here
    second = subprocess.run([sys.executable, "-c", CHILD], env=env, capture_output=True, text=True, check=True)
    assert _notices(second.stderr) == ([], []), second.stderr


@pytest.mark.skipif(JIT_OFF, reason="nothing is compiled with NUMBA_DISABLE_JIT=1")
def test_in_process_notice_once_then_silent(capsys, monkeypatch):
    monkeypatch.setattr(_compile.LOG, "hasHandlers", lambda: False)  # as outside pytest, which adds its own

    @numba.njit(cache=False)
    def add(a, b):
        return a + b

    _compile.ensure_compiled(add, (1, 2.0), "a test function")
    _compile.ensure_compiled(add, (1, 2.0), "a test function")  # compiled now: silent
    err = capsys.readouterr().err.splitlines()
    assert err[0] == "quadlaw: compiling a test function (once per machine; cached in " + _compile._home(
        _compile._jit.CACHE_DIR
    ) + ")"
    assert err[1].startswith("quadlaw: compiled in ") and len(err) == 2
    assert add.signatures  # compiled by the helper itself


@pytest.mark.skipif(JIT_OFF, reason="nothing is compiled with NUMBA_DISABLE_JIT=1")
def test_configured_logging_gets_the_lines(caplog):
    @numba.njit(cache=False)
    def sub(a, b):
        return a - b

    with caplog.at_level(logging.INFO, logger="quadlaw"):
        _compile.ensure_compiled(sub, (1, 2), "another test function")
    msgs = [r.getMessage() for r in caplog.records if r.name == "quadlaw"]
    assert msgs[0].startswith("compiling another test function") and msgs[1].startswith("compiled in ")


def test_probe_never_breaks_a_run(capsys):
    def plain(a):  # what a dispatcher is under NUMBA_DISABLE_JIT=1
        return a

    class Broken:
        overloads: dict = {}

        @property
        def _cache(self):
            raise RuntimeError("no cache")

    _compile.ensure_compiled(plain, (1,), "plain")
    _compile.ensure_compiled(Broken(), (object(),), "broken")
    assert capsys.readouterr().err == ""


def test_kernel_call_captures_the_loop_arguments_without_flying():
    import quadlaw

    flight = dict(vehicle=quadlaw.preset("paper"), controller="fl-pd", reference="hover", duration=0.01, save_every=0)
    args, what = planner.kernel_call(flight)
    assert len(args) == 23 and args[:2] == (0, 1)  # i0, i1, run_batch's 20 arguments, the scratch
    assert args[19] is None and args[20] is None and args[21] is None  # no user disturbance, no events
    assert what == "the simulation kernel for controller steps"  # every family and user step shares it
    assert args[18] is None  # no measurement noise or delay: the kernel compiles no sensor
    rotors = planner.kernel_call(dict(flight, actuators="rotors"))[1]
    assert rotors == "the simulation kernel for controller steps with disturbances or the rotor plant"
    noisy = planner.kernel_call(dict(flight, measurement=quadlaw.Measurement(delay=0.002)))
    assert noisy[1] == "the simulation kernel for controller steps with measurement noise or delay"
    assert noisy[0][18][0] == 2  # the delay in steps


@pytest.mark.skipif(JIT_OFF, reason="nothing is compiled with NUMBA_DISABLE_JIT=1")
def test_precompile_of_a_flown_kernel_does_nothing():
    import quadlaw

    flight = dict(vehicle=quadlaw.preset("paper"), controller="fl-pd", reference="hover", duration=0.01, save_every=0)
    quadlaw.simulate(**flight)
    assert planner.missing_kernels([flight, dict(flight, duration=0.02)]) == []
    assert planner.precompile([flight]) == 0


def test_precompile_runs_its_calls_beside_missing_parts_only(monkeypatch):
    """``calls`` name functions that compile more by calling (the paper's batch functions):
    a call job runs them, in this process or a worker; on a warm cache nothing runs."""
    import types

    import quadlaw

    called: list[str] = []
    fake = types.ModuleType("quadlaw_fake_warm")
    fake.warm = lambda: called.append("warm")
    monkeypatch.setitem(sys.modules, "quadlaw_fake_warm", fake)
    planner._compile_jobs([("call", "quadlaw_fake_warm:warm", "fake")])
    assert called == ["warm"]
    flight = dict(vehicle=quadlaw.preset("paper"), controller="fl-pd", reference="hover", duration=0.01, save_every=0)
    quadlaw.simulate(**flight)
    assert planner.precompile([flight], calls=("quadlaw_fake_warm:warm",)) == 0
    assert called == ["warm"]  # nothing missing: the call is not made
    assert planner._cost(("call", "quadlaw_fake_warm:warm", "fake")) == planner.CALL_S


# a child's prelude: the names of the functions numba compiles (not loads) go to ``compiled``
COUNT_COMPILES = r"""
from numba.core import event

compiled = []


class Count(event.Listener):
    def on_start(self, ev):
        compiled.append(ev.data["dispatcher"].py_func.__name__)

    def on_end(self, ev):
        pass


event.register("numba:compile", Count())
"""

BATCH_STEP = COUNT_COMPILES + r"""
import numpy as np

import quadlaw
from quadlaw.control import evaluate

evaluate.compile_batch_step()
first = list(compiled)
evaluate.controller_output(quadlaw.make_controller("fl-pd"), quadlaw.preset("paper"), np.zeros(12), np.zeros((4, 5)))
print(first.count("_step_batch"), compiled.count("_step_batch"))
"""


@pytest.mark.skipif(JIT_OFF, reason="nothing is compiled with NUMBA_DISABLE_JIT=1")
def test_the_batch_step_compiles_by_its_signature_without_a_step(tmp_path):
    """compile_batch_step gives controller_output's batch function the types a call has: in a
    process whose cache lacks it, it compiles once, and a controller's output afterwards
    compiles it no more."""
    import shutil
    from pathlib import Path

    import numpy as np

    import quadlaw
    from quadlaw import _jit
    from quadlaw.control import evaluate

    evaluate.controller_output(quadlaw.make_controller("fl-pd"), quadlaw.preset("paper"), np.zeros(12), np.zeros((4, 5)))
    src = Path(_jit.CACHE_DIR)
    shutil.copytree(src, tmp_path / src.name, ignore=lambda d, names: [n for n in names if n.startswith("evaluate._step_batch")])
    env = dict(os.environ, QUADLAW_CACHE_DIR=str(tmp_path), QUADLAW_QUIET="1")
    child = subprocess.run([sys.executable, "-c", BATCH_STEP], env=env, capture_output=True, text=True, check=True)
    assert child.stdout.split() == ["1", "1"], child.stdout + child.stderr


def test_compile_workers(monkeypatch):
    monkeypatch.setenv("QUADLAW_COMPILE_WORKERS", "3")
    assert _compile.compile_workers() == 3
    monkeypatch.delenv("QUADLAW_COMPILE_WORKERS")
    assert 1 <= _compile.compile_workers() <= 2


UNPREPARED = COUNT_COMPILES + r"""
from quadlaw.control.families import FAMILIES

FAMILIES.by_name("fl").step_function(variant="ablated").__wrapper_address__()  # no prepare() first
print(compiled)
"""


@pytest.mark.skipif(JIT_OFF, reason="nothing is compiled with NUMBA_DISABLE_JIT=1")
def test_a_step_first_reached_through_its_pointer_loads_what_the_cache_holds(tmp_path):
    """A kernel call unboxes the step's pointer (``__wrapper_address__``); a step not
    prepared in this process (a batch flown by a kernel already known) must load what another
    process compiled into the disk cache, not compile it again under another key, silently
    (quadlaw paper recompiled its worker's ablated fl step so)."""
    import shutil
    from pathlib import Path

    from quadlaw import _jit
    from quadlaw.control.families import FAMILIES

    FAMILIES.by_name("fl").step_function(variant="ablated").prepare()  # in this session's cache
    src = Path(_jit.CACHE_DIR)
    shutil.copytree(src, tmp_path / src.name)
    env = {k: v for k, v in os.environ.items() if k != "QUADLAW_QUIET"}
    env["QUADLAW_CACHE_DIR"] = str(tmp_path)
    child = subprocess.run([sys.executable, "-c", UNPREPARED], env=env, capture_output=True, text=True, check=True)
    assert child.stdout.strip() == "[]", child.stdout + child.stderr
    assert _notices(child.stderr) == ([], []), child.stderr


def test_idle_cores_are_measured_not_read_from_the_load_average(monkeypatch):
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    if os.path.exists("/proc/self/stat"):  # the real files parse
        idle, total, own = _compile._cpu_times()
        assert 0 <= idle <= total and own >= 0
    monkeypatch.setattr(os, "cpu_count", lambda: 4)
    monkeypatch.setattr(os, "getloadavg", lambda: (3.5, 3.5, 3.5))  # waiting tasks, no CPU use
    times = iter([(1000, 4000, 50), (1300, 4400, 50)])  # 300 of 400 jiffies idle on 4 CPUs: 3 idle
    monkeypatch.setattr(_compile, "_cpu_times", lambda: next(times))
    assert _compile.idle_cores(window=0.0) == pytest.approx(min(cores, 3.0))
    # 100 of the busy jiffies are this process's own (its threads): they count as idle
    times = iter([(1000, 4000, 50), (1200, 4400, 150)])
    assert _compile.idle_cores(window=0.0) == pytest.approx(min(cores, 3.0))

    def no_proc_stat():
        raise OSError("no /proc/stat")

    monkeypatch.setattr(_compile, "_cpu_times", no_proc_stat)
    assert _compile.idle_cores(window=0.0) == pytest.approx(cores - 3.5)  # elsewhere: the load average


def test_idle_cores_measure_since_the_last_reading_without_waiting(monkeypatch):
    """With ``reuse`` (what compile_workers asks), a reading of this process's from 0.1 to 5 s
    ago (its import of quadlaw, or the last measure) is the window's start: no sleep. An older
    one, or none, is no window: then it waits ``window`` s between two readings."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    monkeypatch.setattr(os, "cpu_count", lambda: 4)
    slept: list[float] = []
    monkeypatch.setattr(_compile.time, "sleep", slept.append)
    now = _compile.time.monotonic()
    # 1 s ago: 100 of 400 jiffies idle, 100 more the process's own: 2 of 4 cores free
    monkeypatch.setattr(_compile, "_LAST_READING", [(now - 1.0, (1000, 4000, 50))])
    monkeypatch.setattr(_compile, "_cpu_times", lambda: (1100, 4400, 150))
    assert _compile.idle_cores(reuse=True) == pytest.approx(min(cores, 2.0))
    assert slept == []
    assert _compile._LAST_READING[0][1] == (1100, 4400, 150)  # the next window starts here
    # without reuse (the default), a fresh window, waited for
    times = iter([(1000, 4000, 50), (1300, 4400, 50)])
    monkeypatch.setattr(_compile, "_cpu_times", lambda: next(times))
    assert _compile.idle_cores(window=0.1) == pytest.approx(min(cores, 3.0))
    assert slept == [0.1]
    # a reading older than READING_MAX_AGE is not "now": a fresh window, waited for
    monkeypatch.setattr(_compile, "_LAST_READING", [(now - 60.0, (0, 0, 0))])
    times = iter([(1000, 4000, 50), (1300, 4400, 50)])
    assert _compile.idle_cores(window=0.1, reuse=True) == pytest.approx(min(cores, 3.0))
    assert slept == [0.1, 0.1]


def test_precompile_splits_the_papers_parts_by_their_measured_costs():
    """quadlaw paper's parts: two kernels (plain; disturbances or rotors) and the fl (two
    variants), small-angle and se3 steps. The kernel with the groups costs about as much as
    the other four together; a job after one of its kind costs less (shared callees). The
    split's longest process is the best of every assignment's under that model, to 5 %."""
    import itertools

    from quadlaw.control.families import FAMILIES

    def step(name, *variants):
        return ("step", (FAMILIES.by_name(name).code, variants or ("",)), name)

    plain = ("kernel", {}, "the simulation kernel for controller steps")
    grouped = ("kernel", {}, "the simulation kernel for controller steps with disturbances or the rotor plant")
    jobs = [step("fl", "", "ablated"), step("small-angle"), step("se3"), plain, grouped]

    def makespan(bins):
        ends = []
        for b, grp in enumerate(bins):
            t, seen = (0.0 if b == 0 else planner.WORKER_START_S), set()
            for job in sorted(grp, key=planner._cost, reverse=True):
                shared = planner.SHARED_S[job[0]] if job[0] in seen else 0.0
                t += max(0.3, planner._cost(job) - shared)
                seen.add(job[0])
            ends.append(t)
        return max(ends)

    bins = planner.split_jobs(jobs, 2)
    assert sorted(j[2] for j in bins[0]) == sorted([grouped[2], "se3"])  # here
    assert sorted(j[2] for j in bins[1]) == sorted([plain[2], "fl", "small-angle"])  # the worker
    best = min(makespan([[j for j, b in zip(jobs, pick) if b == k] for k in (0, 1)])
               for pick in itertools.product((0, 1), repeat=len(jobs)))
    assert makespan(bins) <= 1.05 * best
    assert planner.split_jobs([plain, grouped], 3)[2] == []  # more processes than jobs: one left empty


@pytest.mark.skipif(JIT_OFF, reason="nothing is compiled with NUMBA_DISABLE_JIT=1")
def test_precompile_compiles_the_vector_kernel_a_batch_flies(monkeypatch):
    """A batch the struct-of-arrays kernel flies asks for that kernel (one vehicle alone does
    not: it flies on the scalar kernel); once flown nothing is missing, and a missing one is a
    ``vector`` job that compiles ``_run_chunk`` with the flight's arguments."""
    import quadlaw
    from quadlaw.sim.vector import kernel as VK
    from quadlaw.sim.vector import routing
    from quadlaw.sim.vector.pipeline import BlockStage

    n = routing.MIN_VEHICLES
    flight = dict(vehicle=quadlaw.preset("paper"), controller="fl-pd", reference="hover", duration=0.01,
                  save_every=0, n_vehicles=n)
    call = planner.vector_call(flight)
    assert call is not None and call.what.startswith("the vector simulation kernel (fl: position_inputs -> pd_position")
    control = call.args[12]  # the control sample: the fl family's, with its laws and its mode
    assert call.args[:2] == (0, n) and isinstance(control, BlockStage) and control.names in call.what
    assert planner.vector_call(dict(flight, n_vehicles=1)) is None
    assert planner.vector_call(dict(flight, actuators="rotors")) is None
    quadlaw.simulate(**flight)
    assert planner.missing_vector_kernels([flight]) == []
    monkeypatch.setattr(_compile, "will_compile", lambda dispatcher, args: ("missing",))
    monkeypatch.setattr(_compile, "_READY", set())
    assert planner.missing_vector_kernels([flight, dict(flight, duration=0.02)]) == [(flight, call.what)]
    compiled = []
    monkeypatch.setattr(_compile, "ensure_compiled", lambda dispatcher, args, what: compiled.append((dispatcher, what)))
    planner._compile_jobs([("vector", flight, call.what)])
    assert compiled == [(VK._run_chunk, call.what)]
    assert planner._cost(("vector", flight, call.what)) == planner.VECTOR_S["fl"]
