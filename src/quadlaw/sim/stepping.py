"""``Simulation``: a batch of vehicles advanced step by step by the compiled kernel.

``simulate()`` is ``Simulation(...).run().result()``; a Gymnasium environment, a
hardware-in-the-loop bridge or a chunked sweep drive the same object with ``step()``.
Stepping period by period, or in uneven chunks, gives the same bits as one call.
"""

from __future__ import annotations

import dataclasses
import functools
import threading
from collections.abc import Callable, Sequence
from typing import Any, NamedTuple, TypeVar

import numpy as np

from .. import references as refs
from .._buffers import nan_arrays
from .._compile import kernel_variant
from ..control.controllers import CompiledController, Controller, PythonController
from ..control.families import FAMILIES
from ..control.layout import AUX_SIZE, C_SIZE, G_FAMILY
from ..control.user import UserController
from ..disturbances.base import Disturbance, combine
from ..disturbances.user import split_user
from ..errors import ConcurrentUseError, ParameterError
from ..plant.params import QuadParams
from ..plant.so3 import so3_state
from . import _kernel as K
from .assemble import Snapshot, build_result, status_array
from .events import pack_events
from .flight import Flight
from .groups import (
    KernelArgs, Logs, Measurement, ModelRows, Outcome, RangeArgs, RunArrays, Sensing, So3Group, UserDisturbanceRows,
)
from .memory import check_memory
from .plan import (
    Plan, as_real_array, check_initial_state, check_inside_bounds, controller_gains, reference_table, same_object,
)
from .result import SimResult, _vehicle_index
from .seeds import Generators, Seeds
from .vector import routing


def _vector_kernel(args: KernelArgs):
    """``sim.vector.kernel`` if it may fly this call (:func:`quadlaw.sim.vector.routing.may_fly`:
    imported then, at the first such call), None if the scalar kernel flies it."""
    if not routing.may_fly(args.run.k_start.shape[0]):
        return None
    from .vector import kernel

    return kernel


class KernelCall(NamedTuple):
    """One call of the compiled loop: its arguments and what that specialization is."""

    args: RangeArgs
    """``sim._kernel._run_range``'s arguments (:class:`quadlaw.sim.groups.RangeArgs`), the
    groups as :func:`quadlaw.sim._kernel.run_batch` documents."""
    what: str
    """The specialization in words (:func:`quadlaw._compile.kernel_variant`), for the compile notice."""


def as_flight(vehicle: Any, controller: Any, reference: Any, disturbance: Any, options: dict[str, Any],
              caller: str) -> Flight:
    """A :class:`Flight` given as one, or built from ``caller``'s arguments."""
    if isinstance(vehicle, Flight):
        if controller is not None or reference != "hover" or disturbance is not None or options:
            raise ParameterError(f"{caller}(flight) takes no other argument: change a Flight with "
                                 "dataclasses.replace(flight, ...)")
        return vehicle
    return Flight(vehicle, controller, reference, disturbance, **options)  # the Flight checks the controller


F = TypeVar("F", bound=Callable[..., Any])


def _one_thread(method: F) -> F:
    """Run method holding the Simulation's lock, taken without waiting: a second thread that
    calls while another steps gets :class:`ConcurrentUseError` instead of racing on the state."""

    @functools.wraps(method)
    def exclusive(self: Simulation, *args: Any, **kwargs: Any) -> Any:
        if not self._lock.acquire(blocking=False):
            raise ConcurrentUseError(
                f"Simulation.{method.__name__}() was called while another thread is using this Simulation; "
                "drive one Simulation from one thread at a time (give each thread its own)")
        try:
            return method(self, *args, **kwargs)
        finally:
            self._lock.release()

    return exclusive  # type: ignore[return-value]


def _readonly(a: np.ndarray) -> np.ndarray:
    v = a.view()
    v.flags.writeable = False
    return v


DEBUG_VEHICLES = 16  # vehicles whose first samples a debug UserController checks


class Simulation:
    """N vehicles flown by one controller, advanced by whole control periods.

    Arguments are those of :func:`quadlaw.simulate` (vehicle(s), controller, reference,
    disturbance, and the keyword options). The object starts reset (``t = 0``).

    * ``reset(seed=None, state=None)``: back to t = 0 (the construction seed unless ``seed``;
      the reference's start at rest unless ``state`` (12,) or (N, 12)); returns ``state``.
    * ``step(periods=1, command=None)``: advance every running vehicle by ``periods`` control
      periods in one compiled call (fewer at the end of ``duration``); ``command`` (N, 4)
      overrides the controller for those periods with a wrench [T (N), tau_B (N m)], or with
      rotor-speed commands (rad/s) under ``actuators="rotors"``; returns ``state``.
      ``controller=None`` makes a command-only simulation: every ``step`` needs ``command``.
    * ``run()``: to the end of ``duration``; ``result()``: a :class:`SimResult` of what has run.
    * read-only ``t`` (s), ``state`` (N, 12), ``status`` (N,), ``done``.

    For callers that keep one clock per vehicle (``quadlaw.gym``'s vector environment), with
    ``save_every=0`` and a compiled controller: ``reset_rows(rows, seed=None, state=None)``
    restarts some vehicles (each then keeps its own clock) and leaves the others running;
    ``rewind()`` sets the batch clock back to t = 0 keeping every vehicle as it is.

    One thread at a time: ``reset``, ``reset_rows``, ``rewind``, ``step``, ``run`` and
    ``result`` hold a lock taken without waiting, so a call from a second thread while one of
    them runs raises :class:`quadlaw.ConcurrentUseError` (the kernel releases the GIL, and two
    threads stepping one state would each advance it from the same start). Threads that fly in
    parallel each build their own Simulation.
    """

    def __init__(
        self,
        vehicle: QuadParams | Sequence[QuadParams] | Flight,
        controller: Controller | str | None = None,
        reference: refs.Reference | str | Sequence[refs.Reference] = "hover",
        disturbance: Disturbance | Sequence[Disturbance] | None = None,
        **options: Any,
    ) -> None:
        self._lock = threading.RLock()  # see _one_thread
        self.flight: Flight = as_flight(vehicle, controller, reference, disturbance, options, "Simulation")
        self.plan: Plan = self.flight.plan
        self._pack_model()
        self.reset()
        ctrl = self.plan.controller
        if isinstance(ctrl, UserController) and ctrl.debug:  # bounds-checked samples before the flight
            m = min(self.plan.n, DEBUG_VEHICLES)
            refs0 = np.broadcast_to(self._ref_table[:, 0], (self.plan.n, 4, 5))[:m]
            ctrl.check_bounds(self.plan.nominals[0], np.array(self.state[:m]), np.array(refs0),
                              dt=self.plan.control_period)

    # -- packing (once) -----------------------------------------------------------------------
    def _pack_model(self) -> None:
        """Parameters, gains, reference table and bounds: what does not change on reset."""
        plan, n = self.plan, self.plan.n
        ctrl = plan.controller
        dtc = plan.control_period
        check_memory(plan, ctrl.state_size if isinstance(ctrl, UserController) else C_SIZE)
        self._ref_times, self._ref_table = reference_table(plan)
        unique = plan.nominals[:1] if same_object(plan.nominals) else plan.nominals
        gains = controller_gains(plan)
        self._step_fn = None
        self._c_size = C_SIZE
        if isinstance(ctrl, UserController):
            self._step_fn = ctrl.function
            self._c_size = max(1, int(ctrl.state_size))
        elif isinstance(ctrl, CompiledController):
            family = FAMILIES.by_code(int(gains[0, G_FAMILY]))
            self._step_fn = family.step_function(gains)  # through a pointer: one loop for every family
        self._gains = np.ascontiguousarray(gains)
        self._plant_p = np.ascontiguousarray(
            np.stack([p.packed for p in (plan.plants[:1] if same_object(plan.plants) else plan.plants)])
        )
        self._ctrl_p = np.ascontiguousarray(np.stack([p.packed for p in unique]))
        self._bounds = plan.bounds.packed()
        if plan.plant == "so3":  # the Z-X-Y singularity is the Euler plant's, not the motion's
            self._bounds[K.B_COS_PHI] = 0.0
        # the rotor plant's group: its mode here, its mixers and their inverses (compiled code)
        # at the first kernel call (_rotor_group), so that kernel_call() compiles nothing
        self._rotor_mode: int | None = None
        self._rotors: tuple | None = None
        if plan.actuators == "rotors":
            lagged = plan.plants[0].motor_time_constant > 0
            self._rotor_mode = K.MODE_ROTORS if lagged else K.MODE_ROTORS_INSTANT
        self._floor = None if plan.floor is None else plan.floor.packed()
        self._noise = plan.measurement.noise_std()
        self._delay = plan.measurement.delay_steps(plan.dt)
    # -- state ----------------------------------------------------------------------------------
    @_one_thread
    def reset(self, seed: Any = None, state: object | None = None) -> np.ndarray:
        """Back to t = 0; see the class docstring. Returns the (read-only) state (N, 12)."""
        plan, n = self.plan, self.plan.n
        if seed is not None:
            Seeds(seed, n)  # checks the seed's type
            self.plan = plan = dataclasses.replace(plan, seed=seed)
        x0 = plan.initial_state if state is None else check_initial_state(state, n, plan.bounds, plan.plant)
        if x0 is None:
            x0 = np.stack([r.initial_state() for r in plan.references])
            check_inside_bounds(x0, plan.bounds, plan.plant)
        self._seeds = plan.seeds()
        rngs = Generators(self._seeds)
        self._dist = combine(plan.disturbances, n, rngs, plan.plant_rows())
        user = split_user(plan.disturbances)[1]  # drawn after the built-ins, from the same generators
        self._dist_fn, self._udist = None, None
        if user is not None:
            self._dist_fn = user.function
            self._udist = UserDisturbanceRows(user.rows(n, rngs, plan.plant_rows()),
                                              np.zeros((n, int(user.state_size))))
        self._events = pack_events(plan.events, plan.plants, n, plan.actuators == "rotors")
        self._mode = None  # the kernel's rotors group unless the rotor plant's (_rotor_group)
        # One kernel serves every flight with disturbances or the rotor plant: the one that has
        # both groups, a group the flight does not use empty at run time (no terms; ideal
        # actuators). Only the plain flight, the one most flown, has a kernel of its own: the
        # groups' code in its loop would slow it at N = 10 000 (docs/architecture.md).
        if self._dist.kinds.shape[0] == 0 and self._rotor_mode is None:
            self._dist = None
        elif self._rotor_mode is None:
            self._mode = K.rotor_group(K.MODE_IDEAL, self._plant_p)
        counters = np.zeros(n, dtype=np.uint64)
        noisy = bool(np.any(self._noise > 0))
        if noisy:
            counters[:] = [self._seeds[i].generate_state(1, np.uint64)[0] for i in range(n)]

        self._x = np.ascontiguousarray(np.broadcast_to(x0, (n, 12))).copy()
        rotor_speed = np.zeros((n, 4))
        if plan.actuators == "rotors":
            for i, p in enumerate(plan.plant_rows()):
                rotor_speed[i] = p.hover_rotor_speed
        self._status = np.zeros(n, dtype=np.int64)
        self._reason = np.zeros(n, dtype=np.int64)
        self._t_div = np.full(n, np.nan)
        self._metrics = np.zeros((n, K.M_SIZE))
        self._ext = np.zeros((n, 4))
        self._pending = np.zeros(n, dtype=np.int64)
        self._meas = np.zeros((n, 12))
        self._k_start = np.zeros(n, dtype=np.int64)  # batch step at which each row's own clock is 0
        self._run = RunArrays(
            x=self._x, rotor_speed=rotor_speed, rotor_cmd=rotor_speed.copy(), u_cmd=np.zeros((n, 4)),
            ctrl_state=np.zeros((n, self._c_size)), aux=np.zeros((n, AUX_SIZE)),
            sat_flags=np.zeros(n, dtype=np.int64), metrics=self._metrics, k_start=self._k_start,
        )
        self._outcome = Outcome(self._status, self._reason, self._t_div, cancel=np.zeros(1, dtype=np.int64))
        self._interrupted = False
        self._model = ModelRows(self._plant_p, self._ctrl_p, self._gains, self._ref_table, self._bounds)
        self._meas_buf = np.zeros((n, self._delay + 1, 12))
        # what the controller sees when it is not the state (else the kernel compiles no sensor)
        self._measurement = (Measurement(self._delay, self._meas_buf, self._noise, counters)
                             if self._delay or noisy else None)
        rows, n_save = (n if plan.n_save else 0), plan.n_save
        # one pooled buffer for every log: its pages stay mapped from flight to flight (_buffers.py)
        widths = (12, 4, 4, 4, AUX_SIZE) + ((4, 3) if plan.plant == "so3" else ())
        log_x, log_ucmd, log_uapp, log_w, log_aux, *log_so3 = nan_arrays([(rows, n_save, w) for w in widths])
        self._logs = Logs(state=log_x, u_cmd=log_ucmd, u_applied=log_uapp, rotor_speed=log_w, aux=log_aux)
        self._counters = counters
        self._plant = None
        if plan.plant == "so3":
            self._plant = So3Group(
                state=np.ascontiguousarray(so3_state(self._x)), log_q=log_so3[0], log_w=log_so3[1],
            )
        self._k = 0
        # per SOURCE_*: None after one call, then its PreparedCall, or False (_kernel_repeated)
        self._prepared: dict[int, K.PreparedCall | bool | None] = {}
        self._measured_k = -1  # the sample at which the Python path holds a measurement
        self._counters_before = counters.copy()  # the noise counters before that measurement
        self._state_view = _readonly(self._x)
        self._shared_ref = np.empty((n, 4, 5))  # one reference sample for every vehicle
        if isinstance(plan.controller, PythonController):
            plan.controller.reset(n, plan.nominals[0])
            plan.controller.set_references(plan.references)
        return self.state

    def _check_row_api(self, what: str) -> None:
        if self.plan.n_save:
            raise ParameterError(f"{what} needs save_every=0 (the log is indexed by the batch clock), "
                                 f"got save_every={self.plan.save_every}")
        if self.plan.external:
            raise ParameterError(f"{what} needs a compiled controller (a PythonController resets all vehicles)")

    @_one_thread
    def reset_rows(self, rows: object, seed: Sequence[Any] | None = None, state: object | None = None) -> np.ndarray:
        """Restart the vehicles ``rows`` (an (N,) bool mask or indices), leave the others and the
        batch clock as they are; returns the state (N, 12).

        A restarted vehicle is in the state a one-vehicle ``Simulation`` is after ``reset``:
        ``state`` (12,) or (len(rows), 12) (default: at rest at its reference's start), hover
        rotor speeds, zero controller state, status ok, metrics zero, and, with ``seed`` (one
        int or SeedSequence per row, each the seed of that one-vehicle simulation), the random
        draws of its disturbances and noise; without ``seed`` it draws as at its last reset.
        (Disturbances draw vehicle i's parameters from vehicle i's generator only.) A restarted
        vehicle keeps its own clock from 0 (its reference, disturbances and duration are read at
        its own time, so a gust meets it as it meets a fresh one-vehicle flight) and stands still
        once its own clock reaches ``duration``; the batch clock ``t`` goes on.
        """
        self._check_row_api("reset_rows")
        plan, n = self.plan, self.plan.n
        idx = _vehicle_index(rows, n)  # an int, a slice, an (N,) bool mask or an index array
        if idx.size == 0:
            return self.state
        if seed is not None:
            seeds = list(seed)
            if len(seeds) != idx.size:
                raise ParameterError(f"seed must hold one seed per restarted row ({idx.size}), got {len(seeds)}")
            if self._seeds.explicit is None:  # one SeedSequence per row from now on
                self._seeds = Seeds([self._seeds[i] for i in range(n)], n)
            for i, s in zip(idx, seeds):
                self._seeds.explicit[i] = Seeds(s, 1)[0]
        if state is None:
            x0 = np.stack([plan.references[i if len(plan.references) > 1 else 0].initial_state() for i in idx])
        else:
            x0 = np.broadcast_to(check_initial_state(state, idx.size, plan.bounds, plan.plant), (idx.size, 12))
        rngs = [np.random.default_rng(self._seeds[i]) for i in idx]
        if self._dist is not None:  # terms to redraw for the restarted rows
            rows_p = plan.plant_rows()
            kinds, offsets, prm = combine(plan.disturbances, idx.size, rngs, [rows_p[i] for i in idx])
            full = self._dist.prm
            if full.shape[0] != n:
                full = np.ascontiguousarray(np.broadcast_to(full, (n, full.shape[1])))
                self._dist = self._dist._replace(prm=full)
            full[idx] = prm
        user = split_user(plan.disturbances)[1]
        if user is not None:  # its rows redrawn, its own state zero
            rows_p = plan.plant_rows()
            uprm = user.rows(idx.size, rngs, [rows_p[i] for i in idx])
            if callable(user.params):
                self._udist.prm[idx] = uprm
            self._udist.state[idx] = 0.0
        if self._events is not None:
            self._events.times[idx] = np.nan  # fired again on the new flight
        if np.any(self._noise > 0):
            self._counters[idx] = [self._seeds[i].generate_state(1, np.uint64)[0] for i in idx]
        self._x[idx] = x0
        if self._plant is not None:
            self._plant.state[idx] = so3_state(x0)
        x, rotor_speed, rotor_cmd, ucmd, cstate, aux, sat, metrics, _ = self._run
        self._k_start[idx] = self._k
        hover = 0.0
        if plan.actuators == "rotors":
            rows_p = plan.plant_rows()
            hover = np.array([rows_p[i].hover_rotor_speed for i in idx])[:, None]
        rotor_speed[idx] = hover
        rotor_cmd[idx] = hover
        for a in (ucmd, cstate, aux, sat, metrics, self._status, self._reason, self._ext, self._pending, self._meas):
            a[idx] = 0
        self._t_div[idx] = np.nan
        self._meas_buf[idx] = x0[:, None, :]  # before t = delay dt the measurement is the new state
        self._measured_k = -1
        self._prepared.clear()  # the rows' clocks (which kernel flies them) and the terms' rows change
        return self.state

    @_one_thread
    def rewind(self) -> None:
        """Set the batch clock back to t = 0 and keep every vehicle as it is, its own clock
        included (callers that restart rows with :meth:`reset_rows` step on past ``duration``)."""
        self._check_row_api("rewind")
        self._k_start -= self._k
        self._k = 0
        self._measured_k = -1
        self._prepared.clear()  # which kernel flies the rows may change with their clocks

    # -- read-only views --------------------------------------------------------------------------
    @property
    def t(self) -> float:
        """Time of the current state, s."""
        return self._k * self.plan.dt

    @property
    def state(self) -> np.ndarray:
        """(N, 12) current true state (read-only view)."""
        return self._state_view

    @property
    def status(self) -> np.ndarray:
        """(N,) :class:`Status` per vehicle (``== "ok"`` holds)."""
        return status_array(self._status)

    @property
    def reason(self) -> np.ndarray:
        """(N,) int64 :class:`Reason` codes (0 while a vehicle runs)."""
        return _readonly(self._reason)

    @property
    def so3_state(self) -> np.ndarray | None:
        """(N, 13) [p, q_WB, v, w_B] on the SO(3) plant (read-only view), else None."""
        return None if self._plant is None else _readonly(self._plant.state)

    @property
    def event_times(self) -> np.ndarray | None:
        """(N, E) s on each vehicle's own clock, when each of the flight's ``events`` fired
        (NaN: not yet; read-only view), or None for a flight without events."""
        return None if self._events is None else _readonly(self._events.times)

    @property
    def done(self) -> bool:
        """The duration is flown, or every vehicle has stopped."""
        return self._k >= self.plan.n_steps or not np.any(self._status == K.STATUS_OK)

    @property
    def n_vehicles(self) -> int:
        return self.plan.n

    # -- stepping ----------------------------------------------------------------------------------
    def _sensing(self, source: int) -> tuple | None:
        """run_batch's sensing group: None for the controller's step (its kernel has no other source)."""
        return None if source == K.SOURCE_CONTROLLER else Sensing(self._ext, self._pending, self._meas, source)

    def _rotor_group(self, values: bool = True) -> tuple | None:
        """run_batch's rotors group: the rotor plant's, its mixers computed on first use; with
        ``values`` False and none computed yet, arrays of its types only (nothing compiles)."""
        if self._rotor_mode is None:
            return self._mode
        if self._rotors is None:
            if not values:
                shape = (self._plant_p.shape[0], 4, 4)
                return K.Rotors(self._rotor_mode, np.zeros(shape), np.zeros(shape))
            self._rotors = K.rotor_group(self._rotor_mode, self._plant_p)
        return self._rotors

    def _kernel_args(self, k0: int, k1: int, source: int, values: bool = True) -> KernelArgs:
        """run_batch's arguments for steps k0 to k1 with the command from ``source``
        (``values``: see _rotor_group)."""
        plan = self.plan
        return KernelArgs(
            k0, k1, plan.n_steps, plan.dt, plan.ctrl_every, plan.save_every,
            self._run, self._outcome, self._model, self._sensing(source), self._logs,
            self._dist, self._rotor_group(values), self._step_fn if source == K.SOURCE_CONTROLLER else None,
            self._floor, self._plant, self._measurement, self._dist_fn, self._udist, self._events,
        )

    def _kernel(self, k0: int, k1: int, source: int, work: int | None = None) -> None:
        """One kernel call."""
        args = self._kernel_args(k0, k1, source)
        try:
            # the struct-of-arrays kernel flies the plain flights it covers, the scalar one the rest
            vector = _vector_kernel(args)
            if vector is None or not vector.run_batch_if_covered(args, work=work):
                K.run_batch(*args, work=work)
        except BaseException:
            self._interrupted = True  # the vehicles may stand at different steps now
            raise

    def _kernel_repeated(self, k0: int, k1: int, source: int, work: int) -> None:
        """One kernel call of those made again and again (a step a period, the Python path,
        commands): the first one through :meth:`_kernel` (it compiles or loads, and a flight
        flown in one call prepares nothing), the next ones through a prepared call of this
        simulation's arguments (:class:`quadlaw.sim._kernel.PreparedCall`: no argument records,
        no type lookup) when the scalar kernel flies them."""
        call = self._prepared.get(source)
        if call is None:
            self._kernel(k0, k1, source, work=work)
            if source in self._prepared:  # the second call: prepared from now on
                args = self._kernel_args(k0, k1, source)
                vector = _vector_kernel(args)
                self._prepared[source] = False if vector is not None and vector.accepts(args) else K.prepare(args)
            else:
                self._prepared[source] = None
            return
        if call is False:  # the struct-of-arrays kernel flies them
            self._kernel(k0, k1, source, work=work)
            return
        try:
            K.run_prepared(call, k0, k1, work)
        except BaseException:
            self._interrupted = True  # as in _kernel
            raise

    @_one_thread
    def step(self, periods: int = 1, command: object | None = None) -> np.ndarray:
        """Advance by ``periods`` control periods; see the class docstring."""
        if not isinstance(periods, (int, np.integer)) or isinstance(periods, bool) or periods < 1:
            raise ParameterError(f"periods must be an int >= 1, got {periods!r}")
        plan = self.plan
        if self._interrupted:
            raise ParameterError("the simulation was interrupted part-way through a step; reset() it")
        if self._k >= plan.n_steps:
            raise ParameterError(f"the simulation has reached its duration ({plan.duration} s); reset() it")
        k1 = min(self._k + int(periods) * plan.ctrl_every, plan.n_steps)
        if command is not None:
            cmd = as_real_array("command", command)
            if cmd.shape == (4,):
                cmd = np.broadcast_to(cmd, (plan.n, 4))
            if cmd.shape != (plan.n, 4):
                raise ParameterError(f"command must have shape ({plan.n}, 4) or (4,), got {np.shape(command)}")
            if not np.all(np.isfinite(cmd)):
                raise ParameterError("command must be finite")
            self._ext[:] = cmd
            if self._measured_k == self._k and self._measurement is not None:
                self._counters[:] = self._counters_before  # the Python path's measurement ahead, undone
            self._pending[:] = 0
            self._measured_k = -1
            source = K.SOURCE_COMMAND_ROTORS if plan.actuators == "rotors" else K.SOURCE_COMMAND_WRENCH
            self._kernel_repeated(self._k, k1, source, plan.n * (k1 - self._k))
        elif plan.external:
            self._step_python(k1)
        else:
            self._kernel_repeated(self._k, k1, K.SOURCE_CONTROLLER, plan.n * (k1 - self._k))
        self._k = k1
        return self.state

    def _step_python(self, k1: int) -> None:
        """Python controller: the kernel pauses at each sample with the measurement.

        One kernel call and one ``compute`` per period, also when stepped period by period: a
        call runs to the next sample and measures there (the last one of a step too, unless
        the duration ends there; a command that follows undoes its noise draws). While every
        vehicle runs, the arrays handed over are the simulator's own buffers (no fancy
        indexing per period)."""
        plan, ctrl = self.plan, self.plan.controller
        assert isinstance(ctrl, PythonController)
        ce, n, tab, n_steps = plan.ctrl_every, plan.n, self._ref_table, plan.n_steps
        run_kernel, compute = self._kernel_repeated, ctrl.compute
        shared_ref = self._shared_ref
        external = K.SOURCE_EXTERNAL
        k = self._k
        while k < k1:
            if self._measured_k != k:  # take the measurement at sample k
                run_kernel(k, k1, external, 0)
            everyone = not self._status.any()  # STATUS_OK is 0
            j = k // ce
            if everyone:
                if tab.shape[0] > 1:
                    ref_now = tab[:, j]
                else:
                    shared_ref[:] = tab[0, j]
                    ref_now = shared_ref
                w = compute(k * plan.dt, self._meas, ref_now)
                m = n
            else:
                idx = np.flatnonzero(self._status == K.STATUS_OK)
                m = idx.size
                if m == 0:
                    return
                ref_now = tab[idx, j] if tab.shape[0] > 1 else np.broadcast_to(tab[0, j], (m, 4, 5)).copy()
                w = compute(k * plan.dt, self._meas[idx], ref_now)
            w = np.asarray(w, dtype=float)
            if w.shape != (m, 4):
                raise ParameterError(f"{type(ctrl).__name__}.compute must return shape ({m}, 4), got {w.shape}")
            if everyone:
                self._ext[:] = w
            else:
                self._ext[idx] = w
            # applies the wrench from sample k and pauses at the next sample with its
            # measurement: at k1 too (a call to k1 + 1 stops there), unless the flight ends
            nxt = min(k + ce, k1)
            if nxt == k1 and self._measurement is not None:
                self._counters_before[:] = self._counters
            run_kernel(k, min(k1 + 1, n_steps), external, m * (nxt - k))
            k = nxt
            self._measured_k = k if k < n_steps else -1

    @_one_thread
    def run(self) -> Simulation:
        """Fly to the end of the duration (or until every vehicle has stopped)."""
        if self._k < self.plan.n_steps and not self.done:
            remaining = -(-(self.plan.n_steps - self._k) // self.plan.ctrl_every)
            self.step(remaining)
        elif self._k < self.plan.n_steps:  # every vehicle stopped early: the clock still ends
            self._k = self.plan.n_steps
        return self

    # -- compiling ahead -----------------------------------------------------------------------------
    def kernel_call(self) -> KernelCall:
        """The arguments with which ``run()`` calls the compiled loop next, and what that
        specialization is; nothing runs. The compile planner (:mod:`quadlaw.sim.precompile`)
        compiles the loop for their types before a flight."""
        plan = self.plan
        source = K.SOURCE_EXTERNAL if plan.external else K.SOURCE_CONTROLLER
        args = self._kernel_args(self._k, plan.n_steps, source, values=False)
        return KernelCall(
            RangeArgs(0, plan.n, *args, K.make_scratch(self._run, self._model, self._dist)),
            kernel_variant(self._dist, args.rotors, args.step_fn, self._floor, self._plant, self._measurement,
                           self._dist_fn, self._events),
        )

    def vector_call(self) -> KernelCall | None:
        """The arguments with which ``run()`` calls the struct-of-arrays kernel
        (``sim.vector.kernel._run_chunk``, over all vehicles) next, and what that specialization
        is, if that kernel flies this simulation (None: the scalar kernel does); nothing runs."""
        plan = self.plan
        source = K.SOURCE_EXTERNAL if plan.external else K.SOURCE_CONTROLLER
        args = self._kernel_args(self._k, plan.n_steps, source, values=False)
        vector = _vector_kernel(args)
        found = None if vector is None else vector.chunk_call(args)
        return None if found is None else KernelCall(*found)

    # -- results -------------------------------------------------------------------------------------
    def snapshot(self) -> Snapshot:
        """What has run, as the simulator's own arrays (not copies: read, do not keep across a
        ``step``); :meth:`result` builds a :class:`SimResult` from it."""
        plant = self._plant
        return Snapshot(
            plan=self.plan, steps=min(self._k, self.plan.n_steps), state=self._x, status=self._status,
            reason=self._reason, t_diverged=self._t_div, metrics=self._metrics, logs=self._logs,
            reference_table=self._ref_table, seeds=self._seeds,
            so3_logs=None if plant is None else (plant.log_q, plant.log_w),
            event_times=None if self._events is None else self._events.times,
        )

    @_one_thread
    def result(self) -> SimResult:
        """A :class:`SimResult` of what has run: samples logged at times before ``t`` (and at
        ``t`` once the duration is flown), the final state at ``t``, metrics up to ``t``."""
        return build_result(self.snapshot())
