"""The struct-of-arrays kernel (quadlaw.sim.vector) against the scalar kernel, which stays the
reference: agreement to 1e-9 m and to the bit, the same statuses, reasons and times, the same
result object; a vehicle's bits independent of its batch (across the routing boundary too),
threads and chunks; the RK4 stage vectorized."""

from __future__ import annotations

import dataclasses
import subprocess
import sys

import numba
import numpy as np
import pytest

import quadlaw
from quadlaw.disturbances import SinusoidDelta, StateSineDelta
from quadlaw.references import Circle, Sinusoid, Step
from quadlaw.sim import _kernel as K
from quadlaw.sim.vector import kernel as VK
from quadlaw.sim.vector import probes, routing

CIRCLE = Circle(radius=1.0, frequency=0.2)
STEP = Step(end=(1.0, 0.0, 0.0))
FIG7 = Sinusoid(amplitude=(2.0, 0.0, 0.0), frequency=(0.1, 0.1, 0.1))  # with z'' += sin(x): fig. 7


def _arrays(result) -> dict[str, np.ndarray]:
    out = {f.name: getattr(result, f.name) for f in dataclasses.fields(result)
           if isinstance(getattr(result, f.name), np.ndarray)}
    out.update({f"metric_{k}": np.asarray(v) for k, v in result.metrics.items()})
    return out


def _fly(monkeypatch, vector: bool, *args, **kwargs):
    monkeypatch.setattr(routing, "ENABLED", vector)
    monkeypatch.setattr(routing, "MIN_VEHICLES", 1)  # a lone vehicle through the vector kernel too
    calls = []
    real = VK.run

    def spy(*a, **k):
        calls.append(a[6][0].shape[0])
        return real(*a, **k)

    monkeypatch.setattr(VK, "run", spy)
    result = quadlaw.simulate(*args, **kwargs)
    assert bool(calls) == vector  # the vector kernel flew it, or did not
    return result


def _same(x: np.ndarray, y: np.ndarray) -> bool:
    """Bit for bit (nan where nan)."""
    if x.dtype.kind == "f":
        return np.array_equal(x, y, equal_nan=True)
    return np.array_equal(x, y)


def _close(a: dict, b: dict, pos_tol: float = 1e-9) -> None:
    assert a.keys() == b.keys()
    for name, x in a.items():
        y = b[name]
        assert x.shape == y.shape, name
        if x.dtype.kind in "iub" or x.dtype == object:
            assert np.array_equal(x, y), name
            continue
        assert np.array_equal(np.isnan(x), np.isnan(y)), name
        np.testing.assert_allclose(x, y, rtol=1e-9, atol=pos_tol, equal_nan=True, err_msg=name)


def _fl(name: str, mode: str | None = None, clamp: str | None = None, ablate: tuple[str, ...] = ()):
    """A built-in cascade controller, with the attitude-derivative mode ``mode``, the angle clamp
    ``clamp`` and the ablated terms ``ablate`` (None, (): its defaults)."""
    kw = {k: v for k, v in (("attitude_derivatives", mode), ("angle_clamp", clamp), ("ablate", ablate)) if v}
    return quadlaw.make_controller(name, **kw)


@pytest.mark.parametrize("controller,preset,reference,disturbance,duration", [
    ("se3", "crazyflie", STEP, None, 4.0), ("se3", "crazyflie", CIRCLE, None, 5.0), ("se3", "paper", STEP, None, 4.0),
    ("se3", "paper", CIRCLE, None, 5.0), ("se3", "paper", FIG7, StateSineDelta(), 10.0),
    ("se3", "paper", FIG7, [StateSineDelta(), SinusoidDelta(channel="x", t_on=1.0)], 3.0),
    # the fl family: its default (bounded) mode on the step, the circle and fig. 7, every law, every mode
    ("fl-pd", "crazyflie", STEP, None, 4.0), ("fl-pd", "paper", STEP, None, 4.0), ("fl-pd", "crazyflie", CIRCLE, None, 5.0),
    ("fl-pd", "paper", FIG7, StateSineDelta(), 10.0),
    ("fl-backstepping", "paper", STEP, None, 4.0), ("fl-backstepping", "crazyflie", CIRCLE, None, 5.0),
    ("fl-backstepping", "paper", FIG7, StateSineDelta(), 10.0),
    ("fl-smc-eq", "paper", STEP, None, 4.0), ("fl-smc-eq", "crazyflie", CIRCLE, None, 5.0),
    ("fl-smc-eq", "paper", FIG7, StateSineDelta(), 10.0),
    (("fl-smc", "closed-loop"), "paper", STEP, None, 4.0), (("fl-smc", "bounded"), "paper", FIG7, StateSineDelta(), 10.0),
    (("fl-pd", "closed-loop"), "crazyflie", CIRCLE, None, 5.0), (("fl-pd", "flat"), "crazyflie", CIRCLE, None, 5.0),
    (("fl-pd", "zero"), "paper", STEP, None, 4.0),
    # the small-angle family (the PID: integral action, the 30 deg clamp of each angle)
    ("pid", "paper", STEP, None, 4.0), ("pid", "crazyflie", CIRCLE, None, 5.0), ("pid", "paper", FIG7, StateSineDelta(), 10.0),
    ("pid-lqr", "crazyflie", STEP, None, 4.0),
    # fl-smc's default derivative mode, the filter (its state in the block), for fl and the PID
    ("fl-smc", "paper", STEP, None, 4.0), ("fl-smc", "crazyflie", CIRCLE, None, 5.0),
    ("fl-smc", "paper", FIG7, StateSineDelta(), 10.0), (("pid", "filter"), "crazyflie", CIRCLE, None, 5.0),
    # pid-ff (closed-loop feedforward, no angle clamp, the integrator within its band)
    ("pid-ff", "paper", STEP, None, 4.0), ("pid-ff", "crazyflie", CIRCLE, None, 5.0),
    ("pid-ff", "paper", FIG7, StateSineDelta(), 10.0),
    # the PID's total-tilt clamp, with the feedforward modes whose rates it holds
    (("pid", None, "tilt"), "paper", STEP, None, 4.0), (("pid", "closed-loop", "tilt"), "paper", STEP, None, 4.0),
    (("pid", "bounded", "tilt"), "crazyflie", CIRCLE, None, 5.0), (("pid", "flat"), "crazyflie", CIRCLE, None, 5.0),
    (("pid", None, "tilt"), "paper", FIG7, StateSineDelta(), 10.0),
    # Remark 1's ablations of eq. (11)
    (("fl-pd", None, None, ("A",)), "paper", STEP, None, 4.0),
    (("fl-pd", None, None, ("R_w", "coriolis")), "crazyflie", CIRCLE, None, 5.0),
    (("fl-pd", None, None, ("A", "R_w", "coriolis")), "paper", FIG7, StateSineDelta(), 10.0),
])
def test_agrees_with_the_scalar_kernel(monkeypatch, controller, preset, reference, disturbance, duration):
    params = quadlaw.preset(preset)
    if isinstance(controller, tuple):
        controller = _fl(*controller)
    scalar = _fly(monkeypatch, False, params, controller, reference, disturbance, duration=duration)
    vector = _fly(monkeypatch, True, params, controller, reference, disturbance, duration=duration)
    assert type(scalar) is type(vector)
    assert vector.status[0] == "ok"
    a, b = _arrays(scalar), _arrays(vector)
    assert np.max(np.abs(a["state"][..., :3] - b["state"][..., :3])) < 1e-9  # m, the whole log
    _close(a, b)
    assert scalar.summary() == vector.summary()
    # both kernels do the same operations (the scalar plant and controllers call the lanes' trig)
    assert [k for k in a if not _same(a[k], b[k])] == []


def _tipped(n: int) -> np.ndarray:
    """n vehicles on the circle; every third tipped over at 84 deg and spinning (diverges),
    every fifth at the speed bound, the rest fly."""
    x0 = np.zeros((n, 12))
    x0[:, 0] = 1.0
    x0[::3, 3], x0[::3, 9] = np.radians(84.0), 20.0
    x0[1::5, 6] = 50.0 - 1e-7  # m/s: the first climb takes it past the 50 m/s bound
    x0[:, 2] = np.linspace(0.0, 0.3, n)
    return x0


@pytest.mark.parametrize("controller", ["se3", "fl-pd"])
def test_divergence_statuses_reasons_and_times_as_the_scalar_kernel(monkeypatch, controller):
    params = quadlaw.preset("crazyflie")
    x0 = _tipped(19)
    scalar = _fly(monkeypatch, False, params, controller, CIRCLE, duration=1.0, initial_state=x0)
    vector = _fly(monkeypatch, True, params, controller, CIRCLE, duration=1.0, initial_state=x0)
    assert np.any(scalar.diverged) and not np.all(scalar.diverged)
    # none, tilt-like and (se3's) speed: fl-pd's limits keep the fast vehicles under the bound
    assert len(set(np.asarray(scalar.reason).tolist())) >= (3 if controller == "se3" else 2)
    assert np.array_equal(scalar.status, vector.status)
    assert np.array_equal(scalar.reason, vector.reason)
    assert np.array_equal(scalar.t_diverged, vector.t_diverged, equal_nan=True)
    _close(_arrays(scalar), _arrays(vector))
    assert scalar.message == vector.message


def test_a_non_finite_wrench_is_the_controller_s_fault_as_on_the_scalar_kernel(monkeypatch):
    """Reason.CONTROL: vehicle 1's body rates make eq. (11)'s gyroscopic term overflow at t = 0
    (the state itself finite); the others fly on, one of them to a tilt divergence."""
    params = quadlaw.preset("crazyflie")
    x0 = np.zeros((10, 12))
    x0[1, 10] = x0[1, 11] = 1e160  # rad/s
    x0[2, 10] = 1e3
    scalar = _fly(monkeypatch, False, params, "fl-pd", "hover", duration=0.05, initial_state=x0)
    vector = _fly(monkeypatch, True, params, "fl-pd", "hover", duration=0.05, initial_state=x0)
    assert vector.reason[1] == quadlaw.Reason.CONTROL and vector.t_diverged[1] == 0.0
    assert vector.reason[2] == quadlaw.Reason.TILT and vector.status[0] == "ok"
    assert np.array_equal(scalar.reason, vector.reason)
    assert np.array_equal(scalar.t_diverged, vector.t_diverged, equal_nan=True)
    assert scalar.message == vector.message
    _close(_arrays(scalar), _arrays(vector))


def test_a_lone_vehicle_flies_on_the_scalar_kernel(monkeypatch):
    """The routing rule: fewer than MIN_VEHICLES vehicles go to the scalar kernel."""
    monkeypatch.setattr(routing, "ENABLED", True)
    calls = []
    monkeypatch.setattr(VK, "run", lambda *a, **k: calls.append(a[6][0].shape[0]))
    assert routing.MIN_VEHICLES >= 2
    for n in range(1, routing.MIN_VEHICLES):
        quadlaw.simulate(quadlaw.preset("crazyflie"), "fl-pd", STEP, duration=0.05, n_vehicles=n)
    assert not calls
    quadlaw.simulate(quadlaw.preset("crazyflie"), "fl-pd", STEP, duration=0.05, n_vehicles=routing.MIN_VEHICLES)
    assert calls == [routing.MIN_VEHICLES]



def test_the_routing_threshold_is_this_cpus_and_a_lone_flight_leaves_the_vector_kernel_unimported():
    """MIN_VEHICLES is the entry of this CPU's vector width, and a flight below it never
    imports the vector kernel's modules (a warm start does not pay for them)."""
    assert routing.MIN_VEHICLES == routing.MIN_VEHICLES_BY_WIDTH[routing.vector_width()[0]]
    assert routing.MIN_VEHICLES_BY_WIDTH["zmm"] <= routing.MIN_VEHICLES_BY_WIDTH["ymm"] <= routing.MIN_VEHICLES_BY_WIDTH["xmm"]
    script = ("import sys, quadlaw\n"
              "quadlaw.simulate(quadlaw.preset('crazyflie'), 'fl-pd', 'hover', duration=0.01, save_every=0)\n"
              "print('quadlaw.sim.vector.kernel' in sys.modules)\n")
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False", out.stderr

def _flock(monkeypatch, x0, threads: int = 2, chunks: int = K.CHUNKS_PER_THREAD, serial: bool = False,
           controller: str = "se3", reference=CIRCLE, **kw):
    monkeypatch.setattr(routing, "ENABLED", True)
    monkeypatch.setattr(routing, "MIN_VEHICLES", 1)
    monkeypatch.setattr(numba.config, "NUMBA_NUM_THREADS", threads)
    monkeypatch.setattr(K, "_POOL", None)
    monkeypatch.setattr(K, "CHUNKS_PER_THREAD", chunks)
    monkeypatch.setattr(K, "SERIAL_WORK", 10**12 if serial else 0)
    monkeypatch.setattr(K, "SERIAL_WORK_ONE", 10**12 if serial else 0)
    try:
        return quadlaw.simulate(quadlaw.preset("crazyflie"), controller, reference, duration=0.6,
                                initial_state=x0, save_every=3, **kw)
    finally:
        if K._POOL is not None:
            K._POOL[1].shutdown(wait=True)


@pytest.mark.parametrize("controller", ["se3", "fl-pd", "pid"])
def test_a_vehicle_has_the_same_bits_alone_in_any_batch_at_any_threads_and_chunks(monkeypatch, controller):
    x0 = _tipped(21)
    runs = [
        _flock(monkeypatch, x0, threads=1, serial=True, controller=controller),
        _flock(monkeypatch, x0, threads=2, chunks=1, controller=controller),
        _flock(monkeypatch, x0, threads=2, chunks=8, controller=controller),
        _flock(monkeypatch, x0, threads=1, chunks=3, controller=controller),
    ]
    ref = _arrays(runs[0])
    for r in runs[1:]:
        other = _arrays(r)
        for name in ref:
            assert _same(ref[name], other[name]), name
    for i in (0, 2, 9, 20):  # alone (in lane 0 of a padded block) and in another lane of a smaller batch
        alone = _arrays(_flock(monkeypatch, x0[i : i + 1], serial=True, controller=controller))
        sub = _arrays(_flock(monkeypatch, x0[max(0, i - 5) : i + 1], serial=True, controller=controller))
        for name in ("state", "wrench_cmd", "attitude_cmd", "t_diverged", "metric_rmse", "metric_max_error"):
            assert _same(alone[name][0], ref[name][i]), (name, i)
            assert _same(sub[name][-1], ref[name][i]), (name, i)


def test_a_block_whose_lanes_all_fly_has_the_bits_of_a_block_with_a_padding_lane(monkeypatch):
    """The control sample skips the keeping of stopped lanes on a block whose lanes all fly
    (kernel._control_block): every array, the metrics included, as in a block that keeps."""
    x0 = np.zeros((16, 12))
    x0[:, 0] = 1.0
    x0[:, 2] = np.linspace(0.0, 0.3, 16)
    x0[:, 3] = np.linspace(-0.2, 0.2, 16)
    full = _arrays(_flock(monkeypatch, x0, serial=True, controller="fl-pd"))  # two blocks of 8 flying lanes
    padded = _arrays(_flock(monkeypatch, x0[:15], serial=True, controller="fl-pd"))  # the second one padded
    assert np.all(full["status"] == "ok") and np.ptp(full["final_state"][:, 3]) > 0
    assert np.all(full["metric_chattering_T"] > 0)  # the wrench's change, from u_prev, counted
    for name in full:
        if full[name].ndim and full[name].shape[0] == 16:
            assert _same(full[name][:15], padded[name]), name


@pytest.mark.parametrize("controller", ["fl-pd", "pid", "se3", "fl-smc"])  # fl-smc: the filter mode
def test_a_vehicle_alone_has_its_bits_in_a_batch_across_the_routing_boundary(monkeypatch, controller):
    """A vehicle alone (N = 1, 2: the scalar kernel) and the same vehicle in a batch of N >= 3
    (the vector kernel), at 1 and 2 threads: the same state log to the bit. Both kernels do the
    same operations: the scalar plant and controllers call the vector lanes' branch-free trig
    (quadlaw._trig)."""
    monkeypatch.setattr(K, "SERIAL_WORK", 0)  # chunks over threads even for these short flights
    monkeypatch.setattr(K, "SERIAL_WORK_ONE", 0)
    rng = np.random.default_rng(26)
    x0 = np.zeros((100, 12))
    x0[:, :3] = rng.uniform(-0.5, 0.5, (100, 3)) + (1.0, 0.0, 0.0)
    x0[:, 3:6] = rng.uniform(-0.3, 0.3, (100, 3))
    x0[:, 9:12] = rng.uniform(-1.0, 1.0, (100, 3))
    params = quadlaw.preset("crazyflie")
    runs = {}
    for threads in (1, 2):
        monkeypatch.setattr(numba.config, "NUMBA_NUM_THREADS", threads)
        monkeypatch.setattr(K, "_POOL", None)
        try:
            for n in (1, 2, 3, 8, 9, 100):
                runs[threads, n] = quadlaw.simulate(params, controller, CIRCLE, duration=0.5, initial_state=x0[:n]).state
        finally:
            if K._POOL is not None:
                K._POOL[1].shutdown(wait=True)
    alone = runs[1, 1][0]
    assert np.all(np.isfinite(alone)) and np.ptp(alone[:, 3]) > 0.1  # it flew, and rolled
    for (threads, n), state in runs.items():
        assert np.array_equal(state[0], alone), (threads, n)
        assert np.array_equal(state[n - 1], runs[1, 100][n - 1]), (threads, n)  # the last one as in N = 100


def test_stepping_in_chunks_gives_the_bits_of_one_call(monkeypatch):
    monkeypatch.setattr(routing, "ENABLED", True)
    params = quadlaw.preset("crazyflie")
    x0 = _tipped(11)
    one = quadlaw.simulate(params, "se3", CIRCLE, duration=0.5, initial_state=x0)
    sim = quadlaw.Simulation(params, "se3", CIRCLE, duration=0.5, initial_state=x0)
    while not sim.done:
        sim.step(7)
    stepped = sim.result()
    a, b = _arrays(one), _arrays(stepped)
    for name in a:
        assert _same(a[name], b[name]), name


def test_flights_it_does_not_cover_go_to_the_scalar_kernel(monkeypatch):
    params = quadlaw.preset("crazyflie")
    monkeypatch.setattr(routing, "ENABLED", True)
    calls = []
    monkeypatch.setattr(VK, "run", lambda *a, **k: calls.append(1))
    for controller, kw in (("se3", {"actuators": "rotors"}), ("se3", {"plant": "so3", "floor": True}),
                           ("se3", {"disturbance": quadlaw.disturbances.ConstantDelta()}),
                           ("se3", {"measurement": quadlaw.sim.Measurement(position_std=0.01)})):
        result = quadlaw.simulate(params, controller, STEP, duration=0.05, n_vehicles=routing.MIN_VEHICLES, **kw)
        assert not calls, (controller, kw)
        assert result.status[0] == "ok"
    covered = ("se3", "fl-pd", "pid", "pid-ff", "fl-smc",  # closed-loop small-angle; the filter mode
               quadlaw.make_controller("pid", angle_clamp="tilt"),  # the total-tilt clamp
               quadlaw.make_controller("fl-pd", ablate="A"))  # Remark 1's ablated map
    for controller in covered:
        quadlaw.simulate(params, controller, STEP, duration=0.05, n_vehicles=routing.MIN_VEHICLES)
    assert calls == [1] * len(covered)  # and the plain flights of these are its
    for controller in ("se3", "fl-pd", "pid"):  # on the SO(3) plant too (tests/test_vector_so3.py)
        quadlaw.simulate(params, controller, STEP, duration=0.05, n_vehicles=routing.MIN_VEHICLES, plant="so3")
    assert calls == [1] * (len(covered) + 3)


def test_one_kernel_for_every_family_and_one_sample_per_flight():
    """The kernel is one specialization for se3, fl and the PID (their samples are pointers of
    one type), and a flight's sample holds its own laws' and mode's stages only."""
    from quadlaw import _compile
    from quadlaw.sim import precompile
    from quadlaw.sim.vector import pipeline

    sigs, samples, gains = set(), {}, {}
    for controller in ("se3", "fl-pd", "pid", "fl-smc"):
        call = precompile.vector_call({"vehicle": quadlaw.preset("crazyflie"), "controller": controller,
                                       "reference": STEP, "duration": 0.01, "n_vehicles": routing.MIN_VEHICLES})
        sigs.add(_compile._signature(VK._run_chunk, call.args))
        samples[controller], gains[controller] = call.args[12], call.args[10].gains
    assert len(sigs) == 1
    assert samples["fl-pd"].names == ("position_inputs -> pd_position -> thrust_attitude -> closed_loop_inputs -> "
                                      "pd_jets -> closed_loop_rates -> bound_rates -> attitude_inputs -> pd_attitude "
                                      "-> torque")  # its default, bounded mode
    assert samples["fl-smc"].names == ("position_inputs -> smc_position -> thrust_attitude -> filter_rates -> "
                                       "attitude_inputs -> smc_attitude -> torque")
    assert samples["se3"].names == "se3_sample" and not samples["se3"].integrals and samples["pid"].integrals
    assert len({id(s.dispatcher) for s in samples.values()}) == 4  # a compiled function each
    assert pipeline.control_sample("fl", *VK.cascade_codes(gains["fl-pd"])) is samples["fl-pd"]


def test_the_rk4_stage_stays_vectorized():
    register, lanes = probes.vector_width()
    if lanes < 4:
        pytest.skip("no 256-bit vector unit on this CPU")
    for name, least in (("rk4 stage (plant eq. (7))", 120), ("trig of the stage state (sincos x3)", 150),
                        ("trig of the stage state, reduction-free (x3)", 95),
                        ("the stage trig (test, then either loop)", 250),
                        ("rk4 step (kernel: 4 stages + trig)", 800),
                        ("fl: closed-loop rates", 170), ("se3 control sample", 350),
                        ("after the sample (keep, check, metrics)", 40)):
        ops = probes.count_ops(probes.assembly(name))
        wide = ops[register]
        # eq. (7) is about 160 vector instructions, 3 sincos about 190 (117 without the
        # reduction), the stage trig with the block's test and both loops about 320, the
        # kernel's whole step (its stages' lane loops and both trig functions, which LLVM
        # inlines) about 980, the fl family's closed-loop rates about 215, se3's sample 435 on
        # zmm and 650 on ymm: a lane loop is one vector body, run 2 (zmm) or 4 (ymm) times
        # over a block's 16 lanes, so the counts hold at both widths (AVX-512, and a Zen 3
        # CPU's AVX2); a stage that falls back to xmm or scalar code shows its count here drop
        # and hundreds of ...pd on xmm or ...sd instead
        assert wide >= least, (name, ops)
        assert ops["scalar"] <= wide // 20, (name, ops)
    # the PD law's loop runs over block.lanes(w) (a small body over a known 8 lanes is unrolled
    # and stays scalar): 12 packed instructions for its three channels at either width, and a
    # scalar remainder loop that never runs
    ops = probes.count_ops(probes.assembly("pd: position law"))
    assert ops[register] >= 12, ops


def test_no_stage_keeps_a_field_by_a_masked_store():
    """A store that keeps a lane's old value where it does not fly (the SO(3) plant's end of
    step, the kept wrench and diagnostics, the metrics, pid's integrals) is a blend and a plain
    store: with ``blend`` instead of ``_blend.keep`` LLVM makes it a masked store (vmaskmovpd on
    AVX2, 60 of them in the SO(3) step; each many times a blend's cost on AMD's Zen 1-3)."""
    register, lanes = probes.vector_width()
    if lanes < 4:
        pytest.skip("no 256-bit vector unit on this CPU")
    for name in ("so3: rk4 step (kernel: T/m, 4 stages, end, monitor)", "so3: end of step (normalise, Euler view)",
                 "after the sample (keep, check, metrics)", "pid: integrals", "rk4 step (kernel: 4 stages + trig)"):
        asm = probes.assembly(name)
        assert probes.count_ops(asm)[register] > 0, name  # vectorized: the count below means something
        assert probes.masked_stores(asm) == 0, name
    # the counter itself, on AT&T lines: a masked store of each kind, and a masked load, which is not one
    assert probes.masked_stores("vmaskmovpd %ymm2, %ymm8, 29440(%r14,%rax,8)\nvmovupd %zmm0, 64(%rax) {%k1}") == 2
    assert probes.masked_stores("vmaskmovpd 29440(%r14,%rax,8), %ymm8, %ymm2\nvmovupd 64(%rax), %zmm0 {%k1}") == 0


def test_keep_is_blend_to_the_bit():
    """``_blend.keep(cond, new, old)`` is new where cond, else old, to the bit (signed zeros,
    nan payloads, infinities, integers): its freeze changes no value, in scalar code and in a
    vectorized lane loop that stores into the field it reads."""
    import numba

    from quadlaw._blend import keep

    @numba.njit(error_model="numpy", cache=False)
    def one(c, a, b):
        return keep(c, a, b)

    @numba.njit(error_model="numpy", cache=False)
    def lanes(on, new, old):
        for l in range(old.shape[0]):
            old[l] = keep(on[l], new[l], old[l])

    nan_payload = np.frombuffer(np.uint64(0x7FF8DEADBEEF0001).tobytes(), dtype=np.float64)[0]
    values = np.array([-0.0, 0.0, np.inf, -np.inf, nan_payload, 1.5, -2.25e-310])
    for a in values:
        for b in values:
            assert np.float64(one(True, a, b)).tobytes() == a.tobytes()
            assert np.float64(one(False, a, b)).tobytes() == b.tobytes()
    assert one(True, 3, 4) == 3 and one(False, 3, 4) == 4
    rng = np.random.default_rng(7)
    n = 64
    old = rng.choice(values, n)
    new = rng.choice(values, n)
    on = rng.random(n) < 0.5
    want = np.where(on, new, old)
    lanes(on, new, old)
    assert old.tobytes() == want.tobytes()


def test_a_block_starts_on_a_cache_line():
    """Every block the kernel allocates starts on a 64-byte boundary (numpy alone gives 16:
    a 512-bit access of a misaligned block straddles two cache lines), has BLOCK_SIZE zeros
    but its lanes field, and keeps its own storage."""
    from quadlaw.sim.vector.block import BLOCK_ALIGN, BLOCK_SIZE, F_LANES, LANES, new_block

    blocks = [new_block() for _ in range(32)]
    assert BLOCK_ALIGN == 64 and all(w.ctypes.data % 64 == 0 for w in blocks)
    for w in blocks:
        assert w.shape == (BLOCK_SIZE,) and w.flags.c_contiguous and w.flags.writeable
        lanes = w[F_LANES * LANES:(F_LANES + 1) * LANES]
        assert np.all(lanes == LANES) and np.count_nonzero(w) == LANES
    assert len({w.ctypes.data for w in blocks}) == len(blocks)


@pytest.mark.parametrize("controller", ["fl-pd", "se3", "fl-smc"])  # fl-smc: the filter mode
def test_a_block_in_the_first_ranges_has_the_bits_of_a_blended_block(monkeypatch, controller):
    """A block whose lanes all command angles in atan's (se3: and asin's) first range takes
    one loop of that range (pipeline.fl_angles, se3_attitude); a block with one lane beyond it
    the blended forms. A gentle vehicle alone (its padding lanes copies of it: the first
    ranges) and beside a vehicle that commands a large tilt (the blended forms at those
    samples): the same bits."""
    x0 = np.zeros((8, 12))
    x0[:, 0] = np.linspace(-0.02, 0.02, 8)  # m, near the hover point
    x0[:, 3] = np.linspace(-0.05, 0.05, 8)  # rad
    x0[3, 0], x0[5, 1] = 3.0, -3.0  # 3 m off it: a large commanded tilt
    batch = _arrays(_flock(monkeypatch, x0, serial=True, controller=controller, reference="hover"))
    edge = np.arctan(0.4375)  # rad: atan's first range
    tilt = np.max(np.abs(batch["attitude_cmd"][:, :, :2]), axis=(1, 2))
    gentle = [0, 1, 2, 4, 6, 7]
    assert np.all(tilt[[3, 5]] > edge) and np.all(tilt[gentle] < 0.5 * edge)
    for i in (*gentle[:2], 3):
        alone = _arrays(_flock(monkeypatch, x0[i : i + 1], serial=True, controller=controller, reference="hover"))
        for name in ("state", "wrench_cmd", "attitude_cmd", "metric_rmse"):
            assert _same(alone[name][0], batch[name][i]), (name, i)
