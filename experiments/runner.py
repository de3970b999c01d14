"""Run the experiments in batches, save each one's time series, and compute the metrics rows.

One :func:`quadlaw.simulate` call flies every experiment that shares a controller, an actuator
model, the disturbances and the duration (the references and plants are the batch). Each
vehicle's series is then saved alone as ``data/<experiment>/<controller>__<actuators>.npz``
(:meth:`quadlaw.SimResult.save`); figures are drawn from those files (:mod:`.figures`).

Metrics (one row per experiment, controller and actuator model, see :data:`COLUMNS`):

* rmse, iae, max_error, effort, chattering, time_limited/saturated: the simulator's running
  metrics, accumulated at every control sample (1 kHz) on the true state, so nothing is lost
  to the 10 ms logging. Error = |position - reference position| (3-D).
* peak_effort / rms_effort: the commanded total thrust T (N); peak_torque / rms_torque: the
  norm of the commanded body torques (N m).
* chattering: total variation per second of the commanded wrench, summed over T and the
  three torques (N/s + N m/s), as :func:`quadlaw.metrics.chattering_index`.
* step metrics (overshoot %, rise 10-90 % s, settling 2 % s, steady-state error m): from the
  logged series, on the distance along the step direction.
* iae_first_3s, rms_last_5s (fig. 8) and growth (fig. 7: max |e| over the last reference
  period / over the one before) from the logged series with :mod:`quadlaw.metrics`.
* a diverged run has ``n/a`` for every error, RMS, chattering and step metric; it keeps the
  diagnostics that are well defined up to the divergence (:data:`KEPT_ON_DIVERGENCE`: time
  with a limit active, peak effort, max tilt and max commanded tilt) to show what happened;
  its peak thrust and torque are read from its logged series (every 10 ms, up to the last
  finite sample), since the simulator reports no running peak for a diverged vehicle.
"""

from __future__ import annotations

import dataclasses
import json
import math
import zlib
from collections import defaultdict
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from quadlaw.progress import Phase

import numpy as np

import quadlaw
from quadlaw import metrics as M
from quadlaw.studies import roc
from quadlaw.errors import UnknownNameError
from quadlaw.plant.params import QuadParams
from quadlaw.registry import CONTROLLERS, DISTURBANCES
from quadlaw.sim import Decimation, SimResult

from . import definitions as D

REQUIRED_COLUMNS = (
    "experiment",
    "controller",
    "actuators",
    "rmse",
    "iae",
    "max_error",
    "overshoot",
    "rise_time",
    "settling_time",
    "steady_state_error",
    "peak_effort",
    "rms_effort",
    "time_limited",
    "time_saturated",
    "chattering",
    "diverged",
    "t_diverged",
)
EXTRA_COLUMNS = (
    "group",
    "case",
    "scale",
    "step_size",
    "assumed_delta",
    "survived",
    "final_error",
    "peak_torque",
    "rms_torque",
    "iae_first_3s",
    "rms_last_5s",
    "iae_first_3s_z",
    "rms_last_5s_z",
    "growth",
    "max_tilt_deg",
    "max_tilt_cmd_deg",
    "message",
)
COLUMNS = REQUIRED_COLUMNS + EXTRA_COLUMNS
KEPT_ON_DIVERGENCE = (
    "time_limited",
    "time_saturated",
    "peak_effort",
    "peak_torque",
    "max_tilt_deg",
    "max_tilt_cmd_deg",
)
NAN = float("nan")


def vehicle() -> QuadParams:
    return quadlaw.preset(D.PRESET)


# What the report reads of a saved series, kept bit for bit: the positions and the reference's
# (every figure: state columns x, y, z; reference outputs x, y, z, derivative 0) and, in the
# files V(t) reads (fig. 7/8's main experiment, ideal actuators), z's velocity and the
# reference's dz/dt. The other columns are stored as float32, packed (SimResult.save).
EXACT_COLUMNS = {"state": (0, 1, 2), "reference": (0, 5, 10)}
LYAPUNOV_COLUMNS = {"state": (0, 1, 2, 8), "reference": (0, 5, 10, 11)}
LYAPUNOV_FILES = frozenset({(D.FIG7_MAIN, "ideal"), (D.FIG8_MAIN, "ideal")})  # lyapunov.CASES' experiments


def exact_columns(experiment: str, actuators: str) -> dict[str, tuple[int, ...]]:
    """The columns of a saved series that the figures and REPORT.md read bit for bit."""
    return LYAPUNOV_COLUMNS if (experiment, actuators) in LYAPUNOV_FILES else EXACT_COLUMNS


# What else is read of a saved series at the log's rate (10 ms, as float32): the attitude (the
# metrics' max tilt, the page's attitude panels), the commanded roll and pitch (max commanded
# tilt), the applied wrench (the page's thrust and torque panels; under ideal actuators it is the
# commanded one, stored once) and, in a diverged run, the commanded wrench (its peaks are read
# from the log). Every other column no figure, metric or number reads is stored every
# COARSE_EVERY-th logged sample (100 ms): the velocities and rates, the yaw command, the rotor
# speeds, the reference's derivatives and yaw. A choice of this project, not the paper's.
FULL_RATE_COLUMNS = {"state": (3, 4, 5), "attitude_cmd": (0, 1), "wrench_applied": (0, 1, 2, 3)}
COARSE_EVERY = 10
_WIDTHS = {"state": 12, "wrench_cmd": 4, "wrench_applied": 4, "rotor_speed": 4, "attitude_cmd": 3, "reference": 20,
           "quaternion": 4, "body_rate": 3}  # columns of each series, trailing axes flattened


def read_columns(experiment: str, actuators: str, diverged: bool) -> dict[str, tuple[int, ...]]:
    """Every column of a saved series that a figure, a metric, REPORT.md or the page reads."""
    read = {k: set(v) for k, v in FULL_RATE_COLUMNS.items()}
    for name, cols in exact_columns(experiment, actuators).items():
        read.setdefault(name, set()).update(cols)
    if actuators == "ideal" or diverged:
        read["wrench_cmd"] = set(range(4))
    return {k: tuple(sorted(v)) for k, v in read.items()}


def decimation(experiment: str, actuators: str, diverged: bool) -> Decimation:
    """The columns of a saved series stored every COARSE_EVERY-th logged sample: all but
    :func:`read_columns`."""
    read = read_columns(experiment, actuators, diverged)
    return Decimation(COARSE_EVERY, {name: tuple(c for c in range(width) if c not in read.get(name, ()))
                                     for name, width in _WIDTHS.items()})


_COLUMN_TEXT = {  # a series' flattened column -> its name in data/README.md
    "state": ("x", "y", "z", "phi", "theta", "psi", "vx", "vy", "vz", "phi'", "theta'", "psi'"),
    "wrench_cmd": ("T", "tau_phi", "tau_theta", "tau_psi"), "wrench_applied": ("T", "tau_phi", "tau_theta", "tau_psi"),
    "rotor_speed": ("omega1", "omega2", "omega3", "omega4"), "attitude_cmd": ("phi_c", "theta_c", "psi_c"),
    "reference": tuple(f"{o}{chr(39) * d}" for o in ("x", "y", "z", "psi") for d in range(5)),
    "quaternion": ("qw", "qx", "qy", "qz"), "body_rate": ("p", "q", "r"),
}


def data_readme() -> str:
    """data/README.md: what the saved series hold and at which period, from the rules above."""
    log = D.DT * D.SAVE_EVERY
    coarse = log * COARSE_EVERY

    def cols(table: dict[str, tuple[int, ...]]) -> str:
        return "; ".join(f"`{k}` {', '.join(_COLUMN_TEXT[k][c] for c in v)}" for k, v in table.items() if v)

    full = read_columns("", "rotors", False)
    return "\n".join([
        "# data/",
        "",
        "One file per flight: `<experiment>/<controller>__<actuators>.npz`, read with",
        "`quadlaw.SimResult.load(path)` (format `quadlaw.SimResult/5`). Each file's `meta_json`",
        "holds `sample_period`: every series' period per column, in seconds.",
        "",
        f"- Every {log * 1e3:g} ms, bit for bit (float64): {cols(EXACT_COLUMNS)}; in the files V(t) is drawn",
        f"  from ({', '.join(f'{e}/*__{a}' for e, a in sorted(LYAPUNOV_FILES))}) also "
        f"{cols({k: tuple(sorted(set(v) - set(EXACT_COLUMNS[k]))) for k, v in LYAPUNOV_COLUMNS.items()})}.",
        f"- Every {log * 1e3:g} ms as float32: {cols(FULL_RATE_COLUMNS)}; `wrench_cmd` under ideal",
        "  actuators (it is the applied wrench, stored once) and in a run that diverged.",
        f"- Every {coarse * 1e3:g} ms (every {COARSE_EVERY}th logged sample and the last one) as float32:",
        "  every other column (the velocities and rates, the yaw command, the rotor speeds, the commanded",
        "  wrench under the rotor model, the reference's derivatives and its yaw). No figure, metric,",
        "  number of REPORT.md or panel of report.html reads them; `SimResult.load` gives them at every",
        "  logged time, on the straight line between two stored samples, and `result.decimation` names",
        "  them.",
        "",
        "The metrics (metrics.csv) come from the flights themselves, not from these files: the",
        "running metrics at every 1 ms control sample, the windowed ones from the 10 ms log.",
        "",
    ])


def series_path(data_dir: Path, experiment: str, controller: str, actuators: str) -> Path:
    return Path(data_dir) / experiment / f"{controller}__{actuators}.npz"


def accepts(controller: str, keyword: str) -> bool:
    """True if the controller (a registry name or a :data:`definitions.VARIANTS` label) takes
    ``keyword`` (e.g. the robust laws' delta_position)."""
    return keyword in CONTROLLERS.entry(D.registry_name(controller)).parameters()


def flies(controller: str, actuators: str) -> bool:
    """Variants and ablations fly only with the paper's ideal actuators."""
    return actuators == "ideal" or controller not in D.IDEAL_ONLY


# ----------------------------------------------------------------------------- building
@dataclasses.dataclass
class Prepared:
    """An experiment resolved into library objects (or skipped, with the reason)."""

    exp: D.Experiment
    disturbances: list[Any]
    plant: QuadParams
    nominal: QuadParams
    delta: float | None  # the Delta given to robust laws (None: controller default)
    skipped: str | None = None


def prepare(exp: D.Experiment) -> Prepared:
    nominal = vehicle()
    plant = (
        nominal.scaled(mass=exp.mass_factor, inertia=exp.inertia_factor)
        if (exp.mass_factor != 1.0 or exp.inertia_factor != 1.0)
        else nominal
    )
    dists = []
    for spec in exp.disturbances:
        try:
            dists.append(DISTURBANCES.create(spec.name, **dict(spec.params)))
        except UnknownNameError as err:
            return Prepared(
                exp, [], plant, nominal, None, skipped=f"disturbance {spec.name!r} is not available ({err})"
            )
    delta: float | None
    if exp.assumed_delta in ("3sigma", "3sigma+mean"):
        robust = [d for d in dists if hasattr(d, "robust_delta")]
        if not robust:
            return Prepared(
                exp, dists, plant, nominal, None, skipped="no disturbance provides robust_delta (3 sigma)"
            )
        kw = {"include_mean": True} if exp.assumed_delta == "3sigma+mean" else {}
        delta = float(max(np.max(np.asarray(d.robust_delta(nominal, **kw), dtype=float)[:3]) for d in robust))
    elif exp.assumed_delta == "mass":
        delta = mass_delta(nominal, exp.mass_factor)
    else:
        delta = None if exp.assumed_delta is None else float(exp.assumed_delta)
    return Prepared(exp, dists, plant, nominal, delta)


def mass_delta(nominal: QuadParams, mass_factor: float) -> float:
    """m/s^2, the acceleration a mass error leaves unexplained: the controller's thrust T = m a
    on a plant of mass f m accelerates by a / f, off by about g |f - 1| / f at hover (g |dm| / m,
    m the plant's mass); 1e-3 when there is no mass error (a robust law needs Delta > 0)."""
    return max(nominal.g * abs(mass_factor - 1.0) / mass_factor, 1e-3)


def initial_state(p: Prepared) -> np.ndarray:
    """(12,) start of an experiment: at rest at its reference's start, or on its reference."""
    if p.exp.start == "on reference":
        from quadlaw.control import state_on_reference

        return state_on_reference(p.exp.reference, p.nominal)
    return p.exp.reference.initial_state()


def make_controller(label: str, delta: float | None):
    """The controller a label names (a registry name or a VARIANTS label), with Delta if it takes one."""
    name, kwargs = D.VARIANTS.get(label, (label, {}))
    kwargs = dict(kwargs)
    if delta is not None and accepts(name, "delta_position"):
        kwargs["delta_position"] = delta
    return CONTROLLERS.create(name, **kwargs)


def experiment_seeds(names: Sequence[str]) -> list[np.random.SeedSequence]:
    """One SeedSequence per experiment, from its name (its ``seed_key``): the same wind for
    every controller."""
    return [np.random.SeedSequence(D.SEED, spawn_key=(zlib.crc32(n.encode()),)) for n in names]


def take(result: SimResult, i: int, experiment: str) -> SimResult:
    """Vehicle i of a batched result as a result of its own."""

    def sl(a):
        return None if a is None else a[i : i + 1]

    cfg = dict(result.config)
    for key in ("vehicle", "reference"):
        v = cfg.get(key)
        if isinstance(v, list) and len(v) > 1:
            cfg[key] = [v[i]]
    cfg["n_vehicles"] = 1
    cfg["experiment"] = experiment
    return SimResult(
        t=result.t,
        state=sl(result.state),
        wrench_cmd=sl(result.wrench_cmd),
        wrench_applied=sl(result.wrench_applied),
        rotor_speed=sl(result.rotor_speed),
        attitude_cmd=sl(result.attitude_cmd),
        limit_flags=sl(result.limit_flags),
        reference=None if result.reference is None else result.reference_of(i),
        final_state=sl(result.final_state),
        status=sl(result.status),
        message=[result.message[i]],
        t_diverged=sl(result.t_diverged),
        metrics={k: v[i : i + 1] for k, v in result.metrics.items()},
        config=cfg,
        seed_entropy=result.seed_entropy,
        spawn_keys=result.spawn_keys[i : i + 1],
    )


# ----------------------------------------------------------------------------- metrics
def _running(result: SimResult, i: int) -> dict[str, float]:
    m = {k: float(v[i]) for k, v in result.metrics.items()}
    return {
        "rmse": m["rmse"],
        "iae": m["iae"],
        "max_error": m["max_error"],
        "final_error": m["final_error"],
        "peak_effort": m["peak_thrust"],
        "rms_effort": m["rms_thrust"],
        "peak_torque": m["peak_torque"],
        "rms_torque": m["rms_torque"],
        "time_limited": m["time_limited"],
        "time_saturated": m["time_saturated"],
        "chattering": m["chattering_T"] + m["chattering_tau"],
    }


def _logged(exp: D.Experiment, r: SimResult) -> dict[str, float]:
    """Metrics from the logged series of a single-vehicle, not diverged result."""
    out = _tilts(r)
    t = r.t
    e = r.position_error(0)
    x = r.state[0]
    T = t[-1]
    ez = e[:, 2:3]  # the channel the fig. 7/8 disturbance enters
    if T >= D.TRANSIENT_WINDOW:
        out["iae_first_3s"] = M.iae(t, e, 0.0, D.TRANSIENT_WINDOW)
        out["iae_first_3s_z"] = M.iae(t, ez, 0.0, D.TRANSIENT_WINDOW)
    if T >= D.STEADY_WINDOW:
        out["rms_last_5s"] = M.rmse(t, e, T - D.STEADY_WINDOW, T)
        out["rms_last_5s_z"] = M.rmse(t, ez, T - D.STEADY_WINDOW, T)
    if exp.period is not None and T >= 2 * exp.period:
        last = M.max_error(t, e, T - exp.period, T)
        prev = M.max_error(t, e, T - 2 * exp.period, T - exp.period)
        out["growth"] = last / prev if prev > 0 else NAN
    if exp.step_axis is not None:
        start = np.asarray(exp.reference.start)
        u = np.asarray(exp.step_axis)
        y = (x[:, 0:3] - start) @ u
        target = float((np.asarray(exp.reference.end) - start) @ u)
        info = M.step_info(t, y, y_final=target, y_initial=0.0)
        out.update(
            overshoot=info.overshoot,
            rise_time=info.rise_time,
            settling_time=info.settling_time,
            steady_state_error=info.steady_state_error,
        )
    return out


def _logged_peaks(r: SimResult) -> dict[str, float]:
    """Peak commanded thrust (N) and torque norm (N m) of the logged series up to its last finite
    sample: a diverged run's peaks (the simulator's running peaks are NaN past a divergence)."""
    w = r.wrench_cmd[0] if r.wrench_cmd is not None else np.zeros((0, 4))
    ok = np.all(np.isfinite(w), axis=1)
    if not ok.any():
        return {}
    return {"peak_effort": float(np.max(w[ok, 0])), "peak_torque": float(np.max(np.linalg.norm(w[ok, 1:4], axis=1)))}


def _tilts(r: SimResult) -> dict[str, float]:
    """Max tilt acos(cos phi cos theta) of the vehicle and of the command, deg (NaN-safe)."""
    out = {}
    for key, ang in (("max_tilt_deg", r.state[0, :, 3:5]), ("max_tilt_cmd_deg", r.attitude_cmd[0, :, 0:2])):
        ok = np.all(np.isfinite(ang), axis=1)
        if ok.any():
            c = np.clip(np.cos(ang[ok, 0]) * np.cos(ang[ok, 1]), -1.0, 1.0)
            out[key] = float(np.degrees(np.max(np.arccos(c))))
    return out


def metrics_row(
    exp: D.Experiment | None,
    controller: str,
    actuators: str,
    result: SimResult,
    i: int,
    single: SimResult | None,
    **extra: Any,
) -> dict[str, Any]:
    """One metrics.csv row for vehicle i of ``result`` (``single``: its logged series, or None)."""
    row: dict[str, Any] = {c: NAN for c in COLUMNS}
    row.update(
        experiment=extra.pop("experiment", exp.name if exp else ""),
        controller=controller,
        actuators=actuators,
    )
    if exp is not None:
        row.update(group=exp.group, case=exp.case, scale=exp.scale, step_size=exp.step_size)
    row.update(extra)
    diverged = bool(result.diverged[i])
    row["diverged"] = diverged
    row["t_diverged"] = float(result.t_diverged[i]) if diverged else NAN
    row["message"] = result.message[i]
    if not diverged:
        row.update(_running(result, i))
        if single is not None and exp is not None:
            row.update(_logged(exp, single))
    else:
        run = _running(result, i)
        row.update({k: run[k] for k in KEPT_ON_DIVERGENCE if k in run and math.isfinite(run[k])})
        if single is not None:
            row.update(_tilts(single))
            for k, v in _logged_peaks(single).items():
                if not math.isfinite(row.get(k, NAN)):
                    row[k] = v
    return row


# ----------------------------------------------------------------------------- experiments
def _write_meta(data_dir: Path, p: Prepared) -> None:
    exp = p.exp
    meta = {
        "name": exp.name,
        "group": exp.group,
        "case": exp.case,
        "plot": exp.plot,
        "reference": exp.reference.describe(),
        "controllers": list(exp.controllers),
        "disturbances": [d.describe() for d in p.disturbances],
        "duration": exp.duration,
        "step_axis": exp.step_axis,
        "step_start": list(getattr(exp.reference, "start", (0.0, 0.0, 0.0))),
        "assumed_delta": p.delta,
        "mass_factor": exp.mass_factor,
        "inertia_factor": exp.inertia_factor,
        "skipped": p.skipped,
        "start": exp.start,
    }
    path = Path(data_dir) / exp.name / "experiment.json"
    from quadlaw.report import write_text_atomic

    write_text_atomic(path, json.dumps(meta, indent=1, default=list))


def run_experiments(
    experiments: Sequence[D.Experiment],
    data_dir: Path,
    actuators: Sequence[str] = D.ACTUATORS,
    progress: Phase | None = None,
    save: bool = True,
) -> tuple[list[dict[str, Any]], list[Prepared]]:
    """Fly every experiment, save its series and return (metrics rows, prepared experiments);
    ``progress`` counts the batched flights (one per controller, batch and actuator model).
    save=False writes nothing (the Monte Carlo samples: only their metrics rows are kept)."""
    prepared = [prepare(e) for e in experiments]
    if save:
        for p in prepared:
            _write_meta(data_dir, p)
    # batch key: everything simulate() shares across a batch
    batches: dict[tuple, list[Prepared]] = defaultdict(list)
    for p in prepared:
        if p.skipped:
            continue
        for c in p.exp.controllers:
            key = (
                c,
                p.delta if accepts(c, "delta_position") else None,
                tuple(s.key() for s in p.exp.disturbances),
                p.exp.duration,
            )
            batches[key].append(p)
    if progress:
        progress.total = sum(flies(key[0], act) for key in batches for act in actuators)
    precompile_kernels(batches, actuators)
    rows: list[dict[str, Any]] = []
    for (ctrl_name, delta, _dist, duration), members in batches.items():
        controller = make_controller(ctrl_name, delta)
        for act in actuators:
            if not flies(ctrl_name, act):
                continue
            res = quadlaw.simulate(
                [m.plant for m in members],
                controller,
                [m.exp.reference for m in members],
                members[0].disturbances or None,
                duration=duration,
                dt=D.DT,
                control_rate=D.CONTROL_RATE,
                actuators=act,
                nominal=[m.nominal for m in members],
                save_every=D.SAVE_EVERY,
                seed=experiment_seeds([m.exp.seed_key for m in members]),
                initial_state=np.stack([initial_state(m) for m in members]),
            )
            for i, m in enumerate(members):
                single = take(res, i, m.exp.name)
                if save and D.MODE_SEP not in ctrl_name:  # the mode variants are sensitivity rows, not lines
                    single.save(series_path(data_dir, m.exp.name, ctrl_name, act), float32=True,
                                exact=exact_columns(m.exp.name, act), packed=True,
                                decimate=decimation(m.exp.name, act, bool(single.diverged[0])))
                rows.append(
                    metrics_row(
                        m.exp,
                        ctrl_name,
                        act,
                        res,
                        i,
                        single,
                        assumed_delta=delta if delta is not None else (_default_delta(ctrl_name)),
                    )
                )
            if progress:
                n_div = int(res.diverged.sum())
                progress.advance(detail=f"{ctrl_name} ({act}): {len(members)} experiment(s), {duration:g} s"
                                 + (f", {n_div} diverged" if n_div else ""))
    order = {e.name: k for k, e in enumerate(experiments)}
    ctrl_order = {c: k for k, c in enumerate(D.ALL_CONTROLLERS + tuple(D.VARIANTS))}
    rows.sort(key=lambda r: (order[r["experiment"]], ctrl_order.get(r["controller"], 99), r["actuators"]))
    return rows, prepared


def precompile_kernels(
    batches: dict[tuple, list[Prepared]], actuators: Sequence[str], workers: int | None = None
) -> int:
    """Compile the simulation kernels these batches will need and the disk cache lacks, all at
    once in ``workers`` processes (:func:`quadlaw.sim.precompile.precompile`): one short flight with a
    batch's controller, disturbances and actuators stands for every batch of the same kind.
    Returns how many were missing."""
    from quadlaw.control.families import FAMILIES
    from quadlaw.control.layout import G_FAMILY
    from quadlaw.sim.precompile import precompile

    flights, seen = [], set()
    for (ctrl_name, delta, _dist, _duration), members in batches.items():
        m = members[0]
        controller = make_controller(ctrl_name, delta)
        gains = controller.spec(m.nominal, D.DT)
        family = FAMILIES.by_code(int(gains[G_FAMILY]))
        step = (family.code, family.variant_of(gains) if family.variant_of else "")
        for act in actuators:
            # what selects the compiled parts: the family's step (family and variant: fl,
            # fl with ablations, small-angle, se3), disturbances, actuators (one cheap probe
            # each; the probe itself tells kernels and steps apart, this only skips), and the
            # batch's size: the struct-of-arrays kernel flies batches, not one vehicle
            key = (step, bool(m.disturbances), act, len(members))
            if key in seen:
                continue
            seen.add(key)
            flights.append(
                dict(
                    vehicle=m.plant, controller=controller, reference=m.exp.reference,
                    disturbance=m.disturbances or None, duration=0.01, dt=D.DT, control_rate=D.CONTROL_RATE,
                    actuators=act, nominal=m.nominal, save_every=D.SAVE_EVERY, n_vehicles=len(members),
                )
            )
    return precompile(flights, workers=workers, calls=(f"{__name__}:warm_batch_functions",))


def warm_batch_functions() -> None:
    """Compile (or load) the batch functions quadlaw paper calls after its flights: the
    rotations of the flight plots, the thrust-attitude inversion and the batch evaluation of a
    controller's step (the report's checks). On an empty cache they would compile there one
    after the other; as a job of the up-front compile (:func:`precompile_kernels`) they compile
    beside the kernels. Each takes its inputs as C-contiguous float64 batches, so one small call
    compiles what every later call uses."""
    from quadlaw.control.evaluate import compile_batch_step
    from quadlaw.control.inversion import invert_thrust_attitude
    from quadlaw.plant.model import rotation

    rotation(np.zeros(1), np.zeros(1), np.zeros(1))
    invert_thrust_attitude(np.zeros((1, 3)), np.zeros(1), vehicle())
    compile_batch_step()  # without compiling a step: the workers compile those


def _default_delta(controller: str) -> float:
    if accepts(controller, "delta_position"):
        return float(CONTROLLERS.entry(D.registry_name(controller)).parameters()["delta_position"])
    return NAN


# ----------------------------------------------------------------------------- sweep
def _sweep_batch(sweep: D.Sweep, controller: str, act: str, sizes: Sequence[float]):
    """The sweep's steps as a one-column step map of :mod:`quadlaw.studies.roc` (one batched call)."""
    el, az = roc.direction_angles(sweep.direction)
    m = roc.step_map(
        vehicle(), make_controller(controller, None), controller, sizes=sizes, elevations=[el], azimuth=az,
        duration=sweep.duration, tolerance=sweep.tolerance, dt=D.DT, control_rate=D.CONTROL_RATE, actuators=act,
    )
    return m.extra["result"], m.survived[:, 0]


def run_sweep(
    sweep: D.Sweep,
    data_dir: Path,
    actuators: Sequence[str] = D.ACTUATORS,
    progress: Phase | None = None,
) -> list[dict[str, Any]]:
    """Coarse grid then bisection per controller and actuator model; rows for metrics.csv.

    Also writes ``data/<sweep.name>/sweep.csv`` (every point with its raw RMSE, also for
    diverged runs up to the divergence) that the sweep figure is drawn from.
    """
    rows: list[dict[str, Any]] = []
    points: list[dict[str, Any]] = []
    if progress:  # one unit per controller and actuator model
        progress.total = sum(flies(c, act) for act in actuators for c in sweep.controllers)
    for act in actuators:
        for ctrl in sweep.controllers:
            if not flies(ctrl, act):
                continue
            evaluated: list[tuple[float, str, SimResult, int, bool]] = []
            calls = [0]

            def survive(cells: np.ndarray, ctrl=ctrl, act=act, evaluated=evaluated, calls=calls) -> np.ndarray:
                """One batched call for a round's sizes (cells: size, elevation); records every flight."""
                sizes = [float(v) for v in cells[:, 0]]
                res, surv = _sweep_batch(sweep, ctrl, act, sizes)
                phase = f"bisect {calls[0]}" if calls[0] else "grid"
                calls[0] += 1
                evaluated.extend((s, phase, res, k, bool(surv[k])) for k, s in enumerate(sizes))
                return surv

            grid = np.asarray(sweep.grid(), dtype=float)
            el, _az = roc.direction_angles(sweep.direction)
            surv = survive(np.stack([grid, np.full(len(grid), el)], axis=-1))
            # the sweep is a one-column step map: the first edge from the small end, bisected by
            # quadlaw.studies.roc with bisect_points evenly spaced sizes per round
            roc.bisect_edges(grid, [el], surv[:, None], survive, rounds=sweep.bisect_rounds,
                             points=sweep.bisect_points, pairs=roc.edge_pairs(surv[:, None], first_only=True))
            for s, phase, r, k, ok in evaluated:
                name = f"{sweep.name}_{s:.6g}m"
                row = metrics_row(None, ctrl, act, r, k, None, experiment=name)
                row.update(group="sweep", case=phase, step_size=float(s), survived=ok)
                rows.append(row)
                points.append(
                    {
                        "controller": ctrl,
                        "actuators": act,
                        "step_size": float(s),
                        "phase": phase,
                        "diverged": bool(r.diverged[k]),
                        "survived": ok,
                        "rmse": float(r.metrics["rmse"][k]),
                        "final_error": float(r.metrics["final_error"][k]),
                        "message": r.message[k],
                    }
                )
            if progress:
                best = max([s for s, *_rest, ok in evaluated if ok], default=NAN)
                progress.advance(
                    detail=f"{ctrl} ({act}): largest survived {best:.4g} m ({len(evaluated)} runs)")
    import pandas as pd

    from quadlaw.report import write_text_atomic

    df = pd.DataFrame(points).sort_values(["actuators", "controller", "step_size"], kind="stable")
    write_text_atomic(Path(data_dir) / sweep.name / "sweep.csv", df.to_csv(index=False, na_rep="n/a"))
    meta = {
        "name": sweep.name,
        "group": "sweep",
        "plot": "sweep",
        "controllers": list(sweep.controllers),
        "direction": list(sweep.direction),
        "duration": sweep.duration,
        "tolerance": sweep.tolerance,
    }
    write_text_atomic(Path(data_dir) / sweep.name / "experiment.json", json.dumps(meta, indent=1))
    return rows


def is_finite(v: Any) -> bool:
    try:
        return math.isfinite(float(v))
    except (TypeError, ValueError):
        return False
