"""``simulate``: one entry point composed of orthogonal parts.

Any vehicle (or a batch of them), any controller, any reference, any disturbances, ideal or
rotor actuators, fixed-step RK4 with the controller sampled at its own rate (zero-order hold).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from .. import references as refs
from ..control.controllers import CompiledController, Controller, PythonController
from ..control.layout import AUX_SIZE, C_SIZE, FAMILY_EXTERNAL, FAMILY_SE3, G_FAMILY, G_SIZE
from ..disturbances.base import Disturbance, combine
from ..errors import ParameterError, check_positive
from ..params import QuadParams
from ..registry import CONTROLLERS, REFERENCES
from . import _kernel as K
from .options import DivergenceBounds, Measurement
from .result import REASON_TEXT, SimResult

ACTUATORS = ("ideal", "rotors")
MAX_LOG_BYTES = 4 * 2**30


def _as_list(name: str, value: Any, kind: type) -> list:
    items = list(value) if isinstance(value, (list, tuple)) else [value]
    for v in items:
        if not isinstance(v, kind):
            raise ParameterError(f"{name} must be a {kind.__name__} or a sequence of them, got {type(v).__name__}")
    if not items:
        raise ParameterError(f"{name} must not be empty")
    return items


def _batch_size(**lengths: int) -> int:
    n = max(lengths.values())
    for name, m in lengths.items():
        if m not in (1, n):
            raise ParameterError(f"{name} has {m} entries; every batched argument must have 1 or N = {n}")
    return n


class _Seeds(Sequence):
    """Per-vehicle SeedSequences, made only when asked for (a batch of 100 000 would spend a
    second spawning them). Child i equals ``SeedSequence(seed).spawn(n)[i]``."""

    def __init__(self, seed: Any, n: int) -> None:
        self.n = n
        self.explicit: list[np.random.SeedSequence] | None = None
        if isinstance(seed, (list, tuple)):
            seqs = list(seed)
            if len(seqs) != n or not all(isinstance(q, np.random.SeedSequence) for q in seqs):
                raise ParameterError(f"seed as a list must hold N = {n} SeedSequence objects")
            self.explicit = seqs
            self.entropy = int(seqs[0].entropy)
            return
        if isinstance(seed, np.random.SeedSequence):
            if n == 1 and seed.spawn_key:
                self.explicit, self.entropy = [seed], int(seed.entropy)
                return
            root = seed
        elif seed is None or isinstance(seed, (int, np.integer)):
            root = np.random.SeedSequence(seed)
        else:
            raise ParameterError(f"seed must be an int, a SeedSequence or a list of them, got {type(seed).__name__}")
        self.entropy = int(root.entropy)
        self.base = tuple(root.spawn_key)
        self.first = root.n_children_spawned

    def __len__(self) -> int:
        return self.n

    def __getitem__(self, i: int) -> np.random.SeedSequence:  # type: ignore[override]
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(self.n))]
        if self.explicit is not None:
            return self.explicit[i]
        return np.random.SeedSequence(self.entropy, spawn_key=self.base + (self.first + i,))

    def spawn_keys(self) -> np.ndarray:
        if self.explicit is not None:
            return np.array([q.spawn_key for q in self.explicit], dtype=np.int64).reshape(self.n, -1)
        idx = self.first + np.arange(self.n, dtype=np.int64)[:, None]
        return np.hstack([np.tile(np.array(self.base, dtype=np.int64), (self.n, 1)), idx])


class _Generators(Sequence):
    """One numpy Generator per vehicle, created on first use."""

    def __init__(self, seeds: _Seeds) -> None:
        self.seeds = seeds
        self.cache: dict[int, np.random.Generator] = {}

    def __len__(self) -> int:
        return len(self.seeds)

    def __getitem__(self, i: int) -> np.random.Generator:  # type: ignore[override]
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(len(self)))]
        if i not in self.cache:
            self.cache[i] = np.random.default_rng(self.seeds[i])
        return self.cache[i]


def _same(items: list) -> bool:
    first = items[0]
    return all(x is first for x in items)


def simulate(
    vehicle: QuadParams | Sequence[QuadParams],
    controller: Controller | str,
    reference: refs.Reference | str | Sequence[refs.Reference] = "hover",
    disturbance: Disturbance | Sequence[Disturbance] | None = None,
    *,
    duration: float | None = None,
    dt: float = 1e-3,
    control_rate: float | None = None,
    initial_state: object | None = None,
    n_vehicles: int | None = None,
    actuators: str = "ideal",
    nominal: QuadParams | Sequence[QuadParams] | None = None,
    measurement: Measurement | None = None,
    save_every: int = 1,
    bounds: DivergenceBounds | None = None,
    seed: Any = 0,
) -> SimResult:
    """Fly ``controller`` on ``vehicle`` along ``reference`` under ``disturbance``.

    vehicle : QuadParams, or a sequence of N (the plant; batched).
    controller : a Controller or a registered name (``fl-pd``, ``pid``, ...). Built-ins run in
        the compiled loop; a :class:`PythonController` runs on the slower Python path.
    reference : a Reference, a registered name, or a sequence of N references.
    disturbance : one Disturbance, a sequence of them (they add up) or None.
    duration : s (default: the reference's ``duration_hint()``); dt : RK4 step, s (1 ms).
    control_rate : Hz, must divide 1/dt (default 1/dt); the command is held in between.
    initial_state : (12,) or (N, 12) (default: at rest at the reference's start).
    n_vehicles : batch size when nothing else sets it.
    actuators : ``"ideal"`` (wrench applied as commanded, as in the paper) or ``"rotors"``
        (priority allocation, rotor-speed saturation and first-order motor lag).
    nominal : what the controller believes the vehicle is (default: the plant itself);
        differs from ``vehicle`` for parametric-mismatch studies.
    measurement : noise and delay on the state the controller sees (default: exact).
    save_every : log every k-th step (1 = every step); 0 keeps only the final state and the
        running metrics (for large batches).
    bounds : DivergenceBounds; seed : int, SeedSequence, or a list of N SeedSequences.

    Same seed, same result, bit for bit. A vehicle that diverges is stopped and reported in
    ``result.status`` / ``result.message``; the rest of the batch goes on.
    """
    plants = _as_list("vehicle", vehicle, QuadParams)
    nominals = plants if nominal is None else _as_list("nominal", nominal, QuadParams)
    if isinstance(controller, str):
        controller = CONTROLLERS.create(controller)
    if not isinstance(controller, Controller):
        raise ParameterError(f"controller must be a Controller or a registered name, got {type(controller).__name__}")
    if isinstance(reference, str):
        reference = REFERENCES.create(reference)
    references = _as_list("reference", reference, refs.Reference)
    disturbances = [] if disturbance is None else _as_list("disturbance", disturbance, Disturbance)
    measurement = Measurement() if measurement is None else measurement
    if not isinstance(measurement, Measurement):
        raise ParameterError(f"measurement must be a Measurement, got {type(measurement).__name__}")
    bounds = DivergenceBounds() if bounds is None else bounds
    if not isinstance(bounds, DivergenceBounds):
        raise ParameterError(f"bounds must be a DivergenceBounds, got {type(bounds).__name__}")
    if actuators not in ACTUATORS:
        raise ParameterError(f"actuators must be one of {', '.join(ACTUATORS)}, got {actuators!r}")

    dt = check_positive("dt", dt, "s")
    if dt > 0.05:
        raise ParameterError(f"dt must be <= 0.05 s for RK4 on this model, got {dt}")
    if duration is None:
        duration = references[0].duration_hint()
    duration = check_positive("duration", duration, "s")
    n_steps = int(round(duration / dt))
    if abs(n_steps * dt - duration) > 1e-9 * max(1.0, duration):
        raise ParameterError(f"duration must be a whole number of steps dt = {dt} s, got {duration}")
    if control_rate is None:
        ctrl_every = 1
    else:
        check_positive("control_rate", control_rate, "Hz")
        ratio = 1.0 / (control_rate * dt)
        ctrl_every = int(round(ratio))
        if ctrl_every < 1 or abs(ctrl_every - ratio) > 1e-9 * ratio:
            raise ParameterError(
                f"control_rate must divide the simulation rate {1 / dt:g} Hz into whole steps, got {control_rate} Hz"
            )
    if not isinstance(save_every, (int, np.integer)) or save_every < 0:
        raise ParameterError(f"save_every must be an int >= 0, got {save_every!r}")

    x0 = None if initial_state is None else np.asarray(initial_state, dtype=float)
    if x0 is not None:
        if x0.ndim == 1:
            x0 = x0[None, :]
        if x0.ndim != 2 or x0.shape[1] != 12:
            raise ParameterError(f"initial_state must have shape (12,) or (N, 12), got {np.shape(initial_state)}")
        if not np.all(np.isfinite(x0)):
            raise ParameterError("initial_state must be finite")
    n = _batch_size(
        vehicle=len(plants), nominal=len(nominals), reference=len(references),
        initial_state=1 if x0 is None else x0.shape[0], n_vehicles=n_vehicles or 1,
    )
    if n_vehicles is not None and n_vehicles != n and n != 1:
        raise ParameterError(f"n_vehicles = {n_vehicles} contradicts a batched argument of length {n}")
    if x0 is None:
        x0 = np.stack([r.initial_state() for r in references])
    x = np.ascontiguousarray(np.broadcast_to(x0, (n, 12))).copy()

    seeds = _Seeds(seed, n)
    rngs = _Generators(seeds)
    noise = measurement.noise_std()
    # per-vehicle counters of the compiled noise generator, from each vehicle's own seed
    counters = np.zeros(n, dtype=np.uint64)
    if np.any(noise > 0):
        counters[:] = [seeds[i].generate_state(1, np.uint64)[0] for i in range(n)]
    plants_n = plants if len(plants) == n else plants * n
    kinds, offsets, dprm = combine(disturbances, n, rngs, plants_n)

    # reference at the control samples
    dtc = dt * ctrl_every
    n_ctrl = n_steps // ctrl_every + 1
    tc = np.arange(n_ctrl) * dtc
    ref_table = np.ascontiguousarray(np.stack([r.evaluate(tc) for r in references]))

    if isinstance(controller, CompiledController):
        unique = nominals[:1] if _same(nominals) else nominals
        gains = np.ascontiguousarray(np.stack([controller.spec(p, dtc) for p in unique]))
    elif isinstance(controller, PythonController):
        if measurement.delay > 0:
            raise ParameterError("measurement delay is supported for built-in controllers only")
        gains = np.zeros((1, G_SIZE))
        gains[0, G_FAMILY] = FAMILY_EXTERNAL
        controller.reset(n, nominals[0])
    else:
        raise ParameterError(f"controller {type(controller).__name__} is neither compiled nor a PythonController")

    plant_p = np.ascontiguousarray(np.stack([p.packed for p in (plants[:1] if _same(plants) else plants)]))
    ctrl_p = np.ascontiguousarray(np.stack([p.packed for p in (nominals[:1] if _same(nominals) else nominals)]))
    mode = K.MODE_IDEAL
    if actuators == "rotors":
        lagged = [p.motor_time_constant > 0 for p in plants]
        if all(lagged):
            mode = K.MODE_ROTORS
        elif not any(lagged):
            mode = K.MODE_ROTORS_INSTANT
        else:
            raise ParameterError("a batch must not mix motor_time_constant = 0 and > 0 vehicles")

    # per-vehicle running state
    wrot = np.zeros((n, 4))
    if actuators == "rotors":
        for i in range(n):
            wrot[i] = plants_n[i].hover_rotor_speed
    wcmd = wrot.copy()
    ucmd = np.zeros((n, 4))
    cstate = np.zeros((n, C_SIZE))
    aux = np.zeros((n, AUX_SIZE))
    sat_flags = np.zeros(n, dtype=np.int64)
    status = np.zeros(n, dtype=np.int64)
    reason = np.zeros(n, dtype=np.int64)
    t_div = np.full(n, np.nan)
    metrics = np.zeros((n, K.M_SIZE))
    delay = measurement.delay_steps(dt)
    meas_buf = np.zeros((n, delay + 1, 12))
    ext = np.zeros((n if isinstance(controller, PythonController) else 0, 4))

    n_save = n_steps // save_every + 1 if save_every > 0 else 0
    rows = n if n_save else 0
    log_bytes = rows * n_save * (12 + 4 * 4) * 8
    if log_bytes > MAX_LOG_BYTES:
        raise ParameterError(
            f"save_every={save_every} would log {log_bytes / 2**30:.1f} GiB for {n} vehicles x "
            f"{n_save} samples (limit {MAX_LOG_BYTES / 2**30:.0f} GiB); use save_every=0 or a larger k"
        )
    log_x = np.full((rows, n_save, 12), np.nan)
    log_ucmd = np.full((rows, n_save, 4), np.nan)
    log_uapp = np.full((rows, n_save, 4), np.nan)
    log_w = np.full((rows, n_save, 4), np.nan)
    log_aux = np.full((rows, n_save, AUX_SIZE), np.nan)

    groups = dict(
        run=(x, wrot, wcmd, ucmd, cstate, aux, sat_flags, metrics),
        outcome=(status, reason, t_div),
        model=(plant_p, ctrl_p, gains, ref_table, bounds.packed()),
        sensing=(delay, meas_buf, noise, counters, ext),
        logs=(log_x, log_ucmd, log_uapp, log_w, log_aux),
        # optional groups: None compiles their code out of the loop
        dist=(kinds, offsets, dprm) if kinds.shape[0] > 0 else None,
        rotors=None if mode == K.MODE_IDEAL else mode,
        se3=True if int(gains[0, G_FAMILY]) == FAMILY_SE3 else None,
    )
    if isinstance(controller, PythonController):
        for j in range(n_ctrl):
            k0 = j * ctrl_every
            if k0 >= n_steps:
                break
            run = status == K.STATUS_OK
            if not run.any():
                break
            meas = x.copy()
            if np.any(noise > 0):
                for i in np.flatnonzero(run):
                    meas[i] += noise * rngs[i].standard_normal(12)
            r_now = ref_table[:, j] if ref_table.shape[0] == n else np.broadcast_to(ref_table[:, j], (n, 4, 5))
            w = np.asarray(controller.compute(k0 * dt, meas[run], np.ascontiguousarray(r_now[run])), dtype=float)
            if w.shape != (int(run.sum()), 4):
                raise ParameterError(
                    f"{type(controller).__name__}.compute must return shape ({int(run.sum())}, 4), got {w.shape}"
                )
            ext[run] = w
            K.run_batch(k0, min(k0 + ctrl_every, n_steps), n_steps, dt, ctrl_every, save_every, **groups)
    else:
        K.run_batch(0, n_steps, n_steps, dt, ctrl_every, save_every, **groups)

    messages = []
    btxt = {"tilt": bounds.tilt_deg, "cos_phi": bounds.cos_phi_min, "speed": bounds.speed, "distance": bounds.distance}
    for i in range(n):
        if status[i] == K.STATUS_OK:
            messages.append("ok")
        else:
            messages.append(f"diverged at t = {t_div[i]:.3f} s because {REASON_TEXT[int(reason[i])].format(**btxt)}")

    T = np.maximum(metrics[:, K.M_TIME], 1e-300)
    span = duration
    met = {
        "rmse": np.sqrt(metrics[:, K.M_SSE] / T),
        "iae": metrics[:, K.M_IAE],
        "max_error": metrics[:, K.M_MAXE],
        "final_error": metrics[:, K.M_LAST_E],
        "time_limited": metrics[:, K.M_T_LIMITED],
        "time_saturated": metrics[:, K.M_T_SATURATED],
        "chattering_T": metrics[:, K.M_TV] / span,
        "chattering_tau": metrics[:, K.M_TV + 1 : K.M_TV + 4].sum(axis=1) / span,
        "peak_thrust": metrics[:, K.M_PEAK_T],
        "rms_thrust": np.sqrt(metrics[:, K.M_SS_T] / T),
        "peak_torque": np.sqrt(metrics[:, K.M_PEAK_TAU]),
        "rms_torque": np.sqrt(metrics[:, K.M_SS_TAU] / T),
        "n_limited": metrics[:, K.M_N_LIMITED].astype(np.int64),
    }
    if n_save:
        t_log = np.arange(n_save) * (dt * save_every)
        if save_every == ctrl_every:  # the log times are the control samples
            reference_log = ref_table
        else:
            reference_log = np.stack([r.evaluate(t_log) for r in references])
        reference_log = reference_log[0] if len(references) == 1 else reference_log
        attitude = log_aux[:, :, 0:3]
        flags = np.where(np.isnan(log_aux[:, :, 3]), -1, log_aux[:, :, 3]).astype(np.int64)
    else:
        t_log = np.zeros(0)
        reference_log = attitude = flags = None
    config = {
        "vehicle": [p.name for p in plants],
        "controller": getattr(controller, "registry_name", controller.name),
        "controller_repr": repr(controller),
        "reference": [r.describe() for r in references],
        "disturbances": [d.describe() for d in disturbances],
        "duration": duration, "dt": dt, "control_period": dtc, "actuators": actuators,
        "n_vehicles": n, "save_every": int(save_every), "measurement": repr(measurement),
        "bounds": repr(bounds),
    }
    return SimResult(
        t=t_log,
        state=log_x if n_save else None,
        wrench_cmd=log_ucmd if n_save else None,
        wrench_applied=log_uapp if n_save else None,
        rotor_speed=log_w if (n_save and actuators == "rotors") else None,
        attitude_cmd=attitude,
        limit_flags=flags,
        reference=reference_log,
        final_state=x,
        status=np.where(status == K.STATUS_OK, "ok", "diverged"),
        message=messages,
        t_diverged=t_div,
        metrics=met,
        config=config,
        seed_entropy=seeds.entropy,
        spawn_keys=seeds.spawn_keys(),
    )
