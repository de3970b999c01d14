"""What a simulation will fly: every argument of ``simulate`` / ``Simulation`` checked once and
turned into a :class:`Plan` (no heavy work, nothing allocated per step)."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import numpy as np

from .. import _buffers
from .. import references as refs
from ..control.controllers import CommandOnly, CompiledController, Controller, PythonController
from ..control.user import UserController
from ..disturbances.base import Disturbance
from ..disturbances.user import split_user
from ..errors import ParameterError, check_positive
from ..plant.params import QuadParams
from ..registry import CONTROLLERS, REFERENCES
from .events import Event, as_events
from .options import DivergenceBounds, Floor, Measurement
from .seeds import Seeds

ACTUATORS = ("ideal", "rotors")
PLANTS = ("euler", "so3")
MAX_STEPS = 2**53  # step counts stay exact in float64 and far inside int64
MAX_VEHICLES = 10**9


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


def same_object(items: list) -> bool:
    """True if every entry is the first object (a shared row, not N copies)."""
    first = items[0]
    return all(x is first for x in items)


@dataclasses.dataclass(frozen=True)
class Plan:
    """A validated simulation: the parts, the time grid and the batch size.

    n_steps RK4 steps of dt; the controller every ctrl_every steps (n_samples samples at
    j ctrl_every dt, j < n_samples); logs every save_every steps (0: none).
    """

    plants: list[QuadParams]
    nominals: list[QuadParams]
    controller: Controller
    references: list[refs.Reference]
    disturbances: list[Disturbance]
    measurement: Measurement
    bounds: DivergenceBounds
    actuators: str
    dt: float
    duration: float
    n_steps: int
    ctrl_every: int
    save_every: int
    n: int
    initial_state: np.ndarray | None
    seed: Any
    floor: Floor | None = None
    plant: str = "euler"
    events: tuple[Event, ...] = ()

    @property
    def control_period(self) -> float:
        return self.dt * self.ctrl_every

    @property
    def n_samples(self) -> int:
        """Number of control samples (the last one before the end)."""
        return -(-self.n_steps // self.ctrl_every)

    @property
    def n_save(self) -> int:
        return self.n_steps // self.save_every + 1 if self.save_every > 0 else 0

    @property
    def external(self) -> bool:
        """The controller runs in Python (a PythonController)."""
        return isinstance(self.controller, PythonController)

    def plant_rows(self) -> list[QuadParams]:
        return self.plants if len(self.plants) == self.n else self.plants * self.n

    def seeds(self) -> Seeds:
        return Seeds(self.seed, self.n)


def make_plan(
    vehicle: QuadParams | Sequence[QuadParams],
    controller: Controller | str | None,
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
    floor: Floor | bool | None = None,
    plant: str = "euler",
    events: Any = None,
) -> Plan:
    """Check the arguments of :func:`quadlaw.simulate` (documented there) into a Plan."""
    plants = _as_list("vehicle", vehicle, QuadParams)
    nominals = plants if nominal is None else _as_list("nominal", nominal, QuadParams)
    if controller is None:  # a Simulation stepped by commands only
        controller = CommandOnly()
    if isinstance(controller, str):
        controller = CONTROLLERS.create(controller)
    if not isinstance(controller, Controller):
        raise ParameterError(f"controller must be a Controller or a registered name, got {type(controller).__name__}")
    if not isinstance(controller, (CompiledController, PythonController, UserController)):
        raise ParameterError(
            f"controller {type(controller).__name__} is neither built in, a UserController nor a PythonController"
        )
    if isinstance(reference, str):
        reference = REFERENCES.create(reference)
    references = _as_list("reference", reference, refs.Reference)
    disturbances = [] if disturbance is None else _as_list("disturbance", disturbance, Disturbance)
    split_user(disturbances)  # one UserDisturbance per flight
    measurement = Measurement() if measurement is None else measurement
    if not isinstance(measurement, Measurement):
        raise ParameterError(f"measurement must be a Measurement, got {type(measurement).__name__}")
    bounds = DivergenceBounds() if bounds is None else bounds
    if not isinstance(bounds, DivergenceBounds):
        raise ParameterError(f"bounds must be a DivergenceBounds, got {type(bounds).__name__}")
    if plant not in PLANTS:
        raise ParameterError(f"plant must be one of {', '.join(PLANTS)}, got {plant!r}")
    if actuators not in ACTUATORS:
        raise ParameterError(f"actuators must be one of {', '.join(ACTUATORS)}, got {actuators!r}")

    dt = check_positive("dt", dt, "s")
    if dt > 0.05:
        raise ParameterError(f"dt must be <= 0.05 s for RK4 on this model, got {dt}")
    if duration is None:
        duration = references[0].duration_hint()
    duration = check_positive("duration", duration, "s")
    steps = duration / dt
    if not steps <= MAX_STEPS:
        raise ParameterError(
            f"duration / dt must be at most {MAX_STEPS:.1e} steps, got {steps:.3g} (duration = {duration} s, dt = {dt} s)"
        )
    n_steps = int(round(steps))
    if abs(n_steps * dt - duration) > 1e-9 * max(1.0, duration):
        raise ParameterError(f"duration must be a whole number of steps dt = {dt} s, got {duration}")
    if n_steps < 1:
        raise ParameterError(f"duration must be at least one step dt = {dt} s, got {duration}")
    if 0.0 < measurement.delay < dt:  # rounds to whole steps: it would silently be no delay
        raise ParameterError(f"measurement.delay must be 0 or at least one step dt = {dt} s (it is rounded to "
                             f"whole steps), got {measurement.delay} s")
    if control_rate is None:
        ctrl_every = 1
    else:
        control_rate = check_positive("control_rate", control_rate, "Hz")
        with np.errstate(all="ignore"):  # a product that underflows to 0 is refused below
            ratio = float(np.float64(1.0) / (np.float64(control_rate) * dt))
        if not ratio <= MAX_STEPS:
            raise ParameterError(
                f"control_rate must give a control period of at most {MAX_STEPS:.1e} steps of dt = {dt} s, "
                f"got {control_rate} Hz"
            )
        ctrl_every = int(round(ratio))
        if ctrl_every < 1 or abs(ctrl_every - ratio) > 1e-9 * ratio:
            raise ParameterError(
                f"control_rate must divide the simulation rate {1 / dt:g} Hz into whole steps, got {control_rate} Hz"
            )
    if not isinstance(save_every, (int, np.integer)) or isinstance(save_every, bool) or save_every < 0:
        raise ParameterError(f"save_every must be an int >= 0, got {save_every!r}")
    if save_every > MAX_STEPS:
        raise ParameterError(f"save_every must be <= {MAX_STEPS:.1e} steps, got {save_every!r}")
    if n_vehicles is not None and (
        not isinstance(n_vehicles, (int, np.integer)) or isinstance(n_vehicles, bool) or not 1 <= n_vehicles <= MAX_VEHICLES
    ):
        raise ParameterError(f"n_vehicles must be an int in [1, {MAX_VEHICLES}], got {n_vehicles!r}")

    x0 = None if initial_state is None else check_initial_state(initial_state, bounds=bounds, plant=plant)
    n = _batch_size(
        vehicle=len(plants), nominal=len(nominals), reference=len(references),
        initial_state=1 if x0 is None else x0.shape[0], n_vehicles=n_vehicles or 1,
    )
    if n_vehicles is not None and n_vehicles != n and n != 1:
        raise ParameterError(f"n_vehicles = {n_vehicles} contradicts a batched argument of length {n}")
    if actuators == "rotors":
        lagged = [p.motor_time_constant > 0 for p in plants]
        if any(lagged) and not all(lagged):
            raise ParameterError("a batch must not mix motor_time_constant = 0 and > 0 vehicles")
    Seeds(seed, n)  # checks the seed's type before anything runs
    evs = as_events(events)
    for e in evs:  # refused now, by name, rather than at the first reset
        if e.rotor is not None and actuators != "rotors":
            raise ParameterError(f"event {e.label!r}: a rotor's thrust (rotor=) needs actuators='rotors'")
        for vehicle in plants:
            e.changed(vehicle)
    if floor is True:
        floor = Floor()
    elif floor is False:
        floor = None
    if floor is not None:
        if not isinstance(floor, Floor):
            raise ParameterError(f"floor must be True, False, None or a Floor, got {type(floor).__name__}")
        if floor.contact_frequency * dt > 0.5:
            raise ParameterError(
                f"floor contact_frequency * dt must be <= 0.5 for RK4 on the contact, got "
                f"{floor.contact_frequency} rad/s * {dt} s"
            )
    return Plan(
        plants=plants, nominals=nominals, controller=controller, references=references,
        disturbances=disturbances, measurement=measurement, bounds=bounds, actuators=actuators,
        dt=dt, duration=duration, n_steps=n_steps, ctrl_every=ctrl_every, save_every=int(save_every),
        n=n, initial_state=x0, seed=seed, floor=floor, plant=plant, events=evs,
    )


def as_real_array(name: str, value: object) -> np.ndarray:
    """``value`` as a float array if it holds real numbers only (no bool, complex, str, None)."""
    raw = np.asarray([value]) if isinstance(value, (str, bytes)) else np.asarray(value)
    if raw.dtype.kind == "O" and all(
        isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_)) for v in raw.ravel()
    ):
        raw = raw.astype(float)
    if raw.dtype.kind not in "iuf":
        kind = {"b": "bool", "c": "complex", "O": "object", "U": "str", "S": "bytes"}.get(raw.dtype.kind, str(raw.dtype))
        shown = " ".join(repr(value).split())
        raise ParameterError(f"{name} must be an array of real numbers, got dtype {kind}: {shown:.80}")
    return raw.astype(float)


def check_initial_state(
    state: object, n: int | None = None, bounds: DivergenceBounds | None = None, plant: str = "euler"
) -> np.ndarray:
    """(N, 12) float array from a (12,) or (N, 12) state of real numbers; finite; N = n if
    given (or 1); inside ``bounds`` on ``plant`` if given (a start outside would stop at once)."""
    x0 = as_real_array("initial_state", state)
    if x0.ndim == 1:
        x0 = x0[None, :]
    if x0.ndim != 2 or x0.shape[1] != 12:
        raise ParameterError(f"initial_state must have shape (12,) or (N, 12), got {np.shape(state)}")
    if n is not None and x0.shape[0] not in (1, n):
        raise ParameterError(f"initial_state must have shape (12,) or ({n}, 12), got {np.shape(state)}")
    if not np.all(np.isfinite(x0)):
        raise ParameterError("initial_state must be finite")
    if bounds is not None:
        check_inside_bounds(x0, bounds, plant)
    return x0


def check_inside_bounds(x0: np.ndarray, bounds: DivergenceBounds, plant: str = "euler") -> None:
    """Refuse an (N, 12) initial state already outside the divergence bounds: the kernel's
    tests in its order (the Z-X-Y singularity only on the Euler plant)."""
    cos_tilt, cos_phi_min, speed, distance = bounds.packed()
    if plant != "euler":
        cos_phi_min = 0.0
    cphi, ctheta = np.cos(x0[:, 3]), np.cos(x0[:, 4])
    with np.errstate(all="ignore"):  # squares overflow to inf, as in the kernel
        speed2, dist2 = np.sum(x0[:, 6:9] ** 2, axis=1), np.sum(x0[:, 0:3] ** 2, axis=1)
        speed_max2, dist_max2 = np.float64(speed) ** 2, np.float64(distance) ** 2
    tilt_deg = np.degrees(np.arccos(np.clip(cphi * ctheta, -1.0, 1.0)))
    rules = (
        (np.abs(cphi) < cos_phi_min, "|cos phi| >= bounds.cos_phi_min", lambda i: f"|cos phi| = {abs(cphi[i]):.3g}"),
        (cphi * ctheta < cos_tilt, f"a tilt <= bounds.tilt_deg = {bounds.tilt_deg:g} deg",
         lambda i: f"a tilt of {tilt_deg[i]:.3g} deg"),
        (speed2 > speed_max2, f"a speed <= bounds.speed = {speed:g} m/s",
         lambda i: f"{np.sqrt(speed2[i]):.3g} m/s"),
        (dist2 > dist_max2, f"a distance from the origin <= bounds.distance = {distance:g} m",
         lambda i: f"{np.sqrt(dist2[i]):.3g} m"),
    )
    for bad, rule, got in rules:
        if np.any(bad):
            i = int(np.flatnonzero(bad)[0])
            raise ParameterError(f"initial_state of vehicle {i} must be inside the divergence bounds ({rule}), "
                                 f"got {got(i)}")


# -- derived tables: computed once by Simulation, and by the scenario loader to check a file ------
def check_reference_table(table: np.ndarray, times: np.ndarray, plan: Plan) -> None:
    """Refuse a reference whose values or derivatives are not finite at a control sample, or
    whose position leaves MAX_POSITION (its error, squared and integrated, would overflow)."""
    with np.errstate(over="ignore", invalid="ignore"):  # the sum first (no mask); it may overflow
        total = table.sum()
    if not np.isfinite(total) and not np.all(np.isfinite(table)):
        v, j, a, b = (int(q[0]) for q in np.nonzero(~np.isfinite(table)))
        ref = plan.references[v if len(plan.references) > 1 else 0]
        what = ("value", "1st derivative", "2nd derivative", "3rd derivative", "4th derivative")[b]
        raise ParameterError(
            f"reference {ref.describe()}: its {what} of {('x', 'y', 'z', 'psi')[a]} is not finite at "
            f"t = {times[j]:g} s (its parameters overflow float64)"
        )
    # x, y, z of every sample gathered into one small array (a strided view reduces slower)
    positions = table.reshape(-1, table.shape[-2] * table.shape[-1])[:, [0, table.shape[-1], 2 * table.shape[-1]]]
    if positions.max() > refs.MAX_POSITION or positions.min() < -refs.MAX_POSITION:
        far = np.abs(table[:, :, :3, 0]) > refs.MAX_POSITION
        v, j, a = (int(q[0]) for q in np.nonzero(far))
        ref = plan.references[v if len(plan.references) > 1 else 0]
        raise ParameterError(
            f"reference {ref.describe()}: its {'xyz'[a]} must stay within {refs.MAX_POSITION:g} m of the "
            f"origin, got {table[v, j, a, 0]:.3g} m at t = {times[j]:g} s"
        )


def reference_table(plan: Plan) -> tuple[np.ndarray, np.ndarray]:
    """(times (S + 1,), table (R, S + 1, 4, 5)): each reference at the control samples, then at
    the end (closes the error integral); refused unless finite and within MAX_POSITION."""
    tc = np.append(np.arange(plan.n_samples) * plan.control_period, plan.n_steps * plan.dt)
    with np.errstate(all="ignore"):  # an overflow is refused by name
        if len(plan.references) == 1:
            one = plan.references[0].evaluate(tc)
            # no stacked copy of an evaluation nothing else holds (the result owns the table)
            table = one[None] if _buffers.POOL.sole(one) and one.flags.c_contiguous else np.stack([one])
        else:
            table = np.ascontiguousarray(np.stack([r.evaluate(tc) for r in plan.references]))
    check_reference_table(table, tc, plan)
    return tc, table


def controller_gains(plan: Plan) -> np.ndarray:
    """(V, G) gains for each distinct nominal vehicle (one row if they are one object);
    refused unless finite. A PythonController has none: (1, 1) zeros."""
    ctrl = plan.controller
    unique = plan.nominals[:1] if same_object(plan.nominals) else plan.nominals
    if not isinstance(ctrl, (UserController, CompiledController)):
        return np.zeros((1, 1))
    with np.errstate(all="ignore"):  # an overflow is refused below, by name
        gains = np.ascontiguousarray(np.stack([ctrl.spec(p, plan.control_period) for p in unique]))
    if not np.all(np.isfinite(gains)):
        row = int(np.flatnonzero(~np.all(np.isfinite(gains), axis=1))[0])
        culprits = _overflowing_fields(ctrl, unique[row], plan.control_period)
        named = ("; " + ", ".join(f"{k} = {v!r}" for k, v in culprits) + " overflows (at its default the gains are "
                 "finite)") if culprits else f"; got {gains[row].tolist()}"
        raise ParameterError(
            f"controller {getattr(ctrl, 'registry_name', ctrl.name)}: its gains for vehicle "
            f"{unique[row].name!r} are not finite (a parameter overflows){named}"
        )
    return gains


def _overflowing_fields(ctrl: Any, vehicle: QuadParams, period: float) -> list[tuple[str, Any]]:
    """The controller's fields that make its gains overflow: each field that, put back to its
    default alone, gives finite gains (empty if none does, or the controller has no fields)."""
    if not dataclasses.is_dataclass(ctrl):
        return []
    found = []
    for f in dataclasses.fields(ctrl):
        if not f.init or f.default is dataclasses.MISSING or getattr(ctrl, f.name) == f.default:
            continue
        try:
            with np.errstate(all="ignore"):
                trial = dataclasses.replace(ctrl, **{f.name: f.default})
                ok = np.all(np.isfinite(trial.spec(vehicle, period)))
        except Exception:  # noqa: BLE001 - a default that does not combine with the other fields
            continue
        if ok:
            found.append((f.name, getattr(ctrl, f.name)))
    return found
