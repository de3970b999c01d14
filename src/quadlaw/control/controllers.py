"""The controllers: feedback linearization with PD, backstepping and sliding-mode outer laws,
the paper's linearized-model PID baseline (and an LQR-tuned variant), and geometric SE(3).

A built-in controller is a frozen, validated dataclass. ``spec(params, dt)`` turns it into the
flat gains vector that the compiled loop runs, packed by name into its family's declared
layout (``layout.GAINS_LAYOUTS``), so built-ins stay on the fast path. A user's own controller subclasses :class:`PythonController` and runs on a slower path.
Defaults come from :mod:`quadlaw.control.gains`.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np

from ..errors import ParameterError, check_nonnegative, check_positive
from ..plant.params import QuadParams
from ..registry import CONTROLLERS
from . import gains as G
from . import layout as L
from .families import FAMILIES
from .families.fl import ABLATE_BITS
from .inversion import AccelerationLimits
from .laws import LAWS

DEFAULT_ATTITUDE_DERIVATIVES = "bounded"
"""Default source of the commanded-attitude derivatives of fl-pd, fl-backstepping and fl-smc-eq
(not in the paper; chosen by the step, tilt x speed and tracking maps of docs/controllers.md,
``benchmarks/feedforward_maps.py``)."""

SLIDING_MODE_ATTITUDE_DERIVATIVES = "filter"
"""Default of the paper's sliding-mode law as printed (fl-smc): its command has no feedforward
term, and with the jets (bounded or not) it leaves the 0.9 g circle and fails large steps
that the filtered derivatives fly (docs/controllers.md)."""

ANGLE_CLAMPS = ("axes", "tilt")
"""The small-angle PID's clamps: on each commanded angle, or on the norm of (roll, pitch)."""


class Controller(ABC):
    """Anything :func:`quadlaw.simulate` can fly."""

    name: ClassVar[str] = "controller"
    compiled: ClassVar[bool] = True

    def describe(self) -> str:
        """One line for reports."""
        return self.name


class CompiledController(Controller):
    """A built-in controller that runs inside the compiled loop."""

    @abstractmethod
    def spec(self, params: QuadParams, dt: float) -> np.ndarray:
        """Gains vector (G_SIZE,) for the controller's nominal vehicle and control period dt (s)."""

    def gains_table(self, params: QuadParams) -> dict[str, Any]:
        """Human-readable resolved gains for reports."""
        return {}


class PythonController(Controller):
    """Base for a user's controller in pure Python (the slow path).

    Override :meth:`compute`; it receives every running vehicle at once.
    """

    compiled: ClassVar[bool] = False
    name: ClassVar[str] = "python"

    def reset(self, n_vehicles: int, params: QuadParams) -> None:
        """Called once before a simulation (params: the controller's nominal vehicle)."""

    def set_references(self, references: Sequence[Any]) -> None:
        """Called by the simulator after :meth:`reset` with the flight's references (one per
        vehicle, or one for all), for a controller that looks ahead (``nmpc``); the default
        ignores them."""

    @abstractmethod
    def compute(self, t: float, state: np.ndarray, reference: np.ndarray) -> np.ndarray:
        """Wrench (N, 4) [T N, tau N m] for measured states (N, 12) and references (N, 4, 5)."""


class CommandOnly(PythonController):
    """No controller: a ``quadlaw.Simulation`` made with ``controller=None`` flies only the
    commands given to ``step(command=...)``; a period without one is refused."""

    name: ClassVar[str] = "commands"

    def compute(self, t: float, state: np.ndarray, reference: np.ndarray) -> np.ndarray:
        raise ParameterError(
            "this Simulation has no controller (controller=None): step() needs command= "
            "(a wrench [T (N), tau_B (N m)], or rotor speeds (rad/s) under actuators='rotors')"
        )


_DERIV_CODES = {name: code for code, name in enumerate(L.DERIV_NAMES)}


def _derivative_code(mode: str) -> int:
    try:
        return _DERIV_CODES[mode]
    except KeyError:
        raise ParameterError(
            f"attitude_derivatives must be one of {', '.join(L.DERIV_NAMES)}, got {mode!r}"
        ) from None


@dataclasses.dataclass(frozen=True)
class _Cascade(CompiledController):
    """Common fields: design bandwidths (rad/s; None = the default rule), damping, the
    commanded-attitude derivative source (``attitude_derivatives``, a mode of
    ``layout.DERIV_NAMES``), the dirty-derivative bandwidth (rad/s), the limits, Remark 1's
    ablations, and the bounded mode's bounds (``feedforward_rate_max`` rad/s,
    ``feedforward_accel_max`` rad/s^2; None = the rule of :func:`quadlaw.control.gains.feedforward_bounds`)."""

    omega_position: float | None = None
    omega_attitude: float | None = None
    damping: float = G.DEFAULT_DAMPING
    attitude_derivatives: str = DEFAULT_ATTITUDE_DERIVATIVES
    filter_bandwidth: float = 40.0
    limits: AccelerationLimits = dataclasses.field(default_factory=AccelerationLimits)
    ablate: tuple[str, ...] = ()
    feedforward_rate_max: float | None = None
    feedforward_accel_max: float | None = None

    family: ClassVar[int] = L.FAMILY_FL
    position_law: ClassVar[int] = L.LAW_PD
    attitude_law: ClassVar[int] = L.LAW_PD

    def __post_init__(self) -> None:
        if self.omega_position is not None:
            check_positive("omega_position", self.omega_position, "rad/s")
        if self.omega_attitude is not None:
            check_positive("omega_attitude", self.omega_attitude, "rad/s")
        check_positive("damping", self.damping)
        _derivative_code(self.attitude_derivatives)
        check_positive("filter_bandwidth", self.filter_bandwidth, "rad/s")
        if self.feedforward_rate_max is not None:
            check_positive("feedforward_rate_max", self.feedforward_rate_max, "rad/s")
        if self.feedforward_accel_max is not None:
            check_positive("feedforward_accel_max", self.feedforward_accel_max, "rad/s^2")
        if isinstance(self.limits, dict):
            object.__setattr__(self, "limits", AccelerationLimits(**self.limits))
        if not isinstance(self.limits, AccelerationLimits):
            raise ParameterError(f"limits must be an AccelerationLimits, got {type(self.limits).__name__}")
        if isinstance(self.ablate, str):
            object.__setattr__(self, "ablate", (self.ablate,))
        object.__setattr__(self, "ablate", tuple(self.ablate))
        unknown = [a for a in self.ablate if a not in ABLATE_BITS]
        if unknown:
            raise ParameterError(
                f"ablate must name terms of eq. (11) among {', '.join(ABLATE_BITS)}, got {unknown!r}"
            )
        if self.ablate and self.family != L.FAMILY_FL:
            raise ParameterError(
                f"ablate removes terms of the exact torque map (eq. 11); {self.name} has none, got {self.ablate!r}"
            )

    def describe(self) -> str:
        return self.name + (f" without {'+'.join(self.ablate)}" if self.ablate else "")

    def bandwidths(self, params: QuadParams) -> G.Bandwidths:
        return G.Bandwidths.resolve(params, self.omega_position, self.omega_attitude, self.damping)

    def feedforward_bounds(self, params: QuadParams) -> tuple[float, float]:
        """(rate rad/s, acceleration rad/s^2) bounds of the ``bounded`` derivative mode: the
        fields, or the rule of :func:`quadlaw.control.gains.feedforward_bounds`."""
        rate, accel = G.feedforward_bounds(self.bandwidths(params).omega_attitude, math.radians(self.limits.tilt_max_deg))
        return (rate if self.feedforward_rate_max is None else self.feedforward_rate_max,
                accel if self.feedforward_accel_max is None else self.feedforward_accel_max)

    def _channel_params(self, params: QuadParams, group: str, omega: float) -> dict[str, float]:
        """Law parameters of one channel of ``group`` ('position'/'attitude'), by the names
        its law declares (``LAWS.by_code(law).params``)."""
        kp, kv = G.pd_gains(omega, self.damping)
        return {"kp": kp, "kv": kv}

    def _law(self, group: str):
        return LAWS.by_code(self.position_law if group == "position" else self.attitude_law)

    def spec(self, params: QuadParams, dt: float) -> np.ndarray:
        check_positive("dt", dt, "s")
        bw = self.bandwidths(params)
        if self.attitude_derivatives == "filter" and self.filter_bandwidth * dt >= 0.5:
            raise ParameterError(
                f"filter_bandwidth * control period must be < 0.5 for the sampled filter, got "
                f"{self.filter_bandwidth} rad/s * {dt} s"
            )
        vert_min, tan_tilt_max, accel_max = self.limits.resolve(params)
        values: dict[str, Any] = {
            "family": self.family,
            "dt": dt,
            "vert_min": vert_min,
            "tilt_max": tan_tilt_max,
            "accel_max": accel_max,
            "position_law": self.position_law,
            "attitude_law": self.attitude_law,
            "derivatives": _derivative_code(self.attitude_derivatives),
            "filter_wn": self.filter_bandwidth,
            "ki": 0.0,
            "i_max": 0.0,
            "i_band": 0.0,
            "angle_max": 0.0,
            "ablate": sum(ABLATE_BITS[a] for a in set(self.ablate)),
        }
        values["ff_rate_max"], values["ff_accel_max"] = self.feedforward_bounds(params)
        for group, omega, channels in (
            ("position", bw.omega_position, L.CHANNELS[:3]),
            ("attitude", bw.omega_attitude, L.CHANNELS[3:]),
        ):
            # the group's law packs its parameters by name; its three channels share them
            chan = self._law(group).params.pack(self._channel_params(params, group, omega), out=np.zeros(L.CHAN_SIZE))
            for channel in channels:
                values[channel] = chan
        self._extra_spec(params, bw, values)
        return FAMILIES.by_code(self.family).gains.pack(values, out=np.zeros(L.G_SIZE))

    def _extra_spec(self, params: QuadParams, bw: G.Bandwidths, values: dict[str, Any]) -> None:
        """Hook for subclasses (integrator gains): update the named gains ``values``."""

    def gains_table(self, params: QuadParams) -> dict[str, Any]:
        bw = self.bandwidths(params)
        out: dict[str, Any] = {
            "omega_position (rad/s)": bw.omega_position,
            "omega_attitude (rad/s)": bw.omega_attitude,
            "damping": bw.damping,
            "attitude derivatives": self.attitude_derivatives,
        }
        if self.attitude_derivatives == "bounded":
            rate, accel = self.feedforward_bounds(params)
            out["feedforward rate bound (rad/s)"] = round(rate, 6)
            out["feedforward acceleration bound (rad/s^2)"] = round(accel, 6)
        for group, omega in (("position", bw.omega_position), ("attitude", bw.omega_attitude)):
            vals = self._channel_params(params, group, omega)
            for n in self._law(group).params.names:  # the law's declared order
                out[f"{group} {n}"] = round(float(vals[n]), 6)
        return out


@dataclasses.dataclass(frozen=True)
class FeedbackLinearizationPD(_Cascade):
    """Feedback linearization (eqs. 10-11) with PD outer laws (eqs. 13-15)."""

    name: ClassVar[str] = "fl-pd"


@dataclasses.dataclass(frozen=True)
class FeedbackLinearizationBackstepping(_Cascade):
    """Feedback linearization with backstepping + Lyapunov redesign (eqs. 20-26, E9-E11).

    delta_* : assumed disturbance bounds Delta (m/s^2, rad/s^2); eta_o_* : margins;
    eps_* : boundary layers (None: ``eps = eta_default^2 / kappa`` with the default Delta, see
    gains). c : the slope of rho(e1) = -c e1 on every channel; None: the pole rule (c the
    larger root, 3.5 and 13.5 on the paper preset); 1.0 is the paper's own law (rho = -e1),
    with kappa still from the rule.
    """

    delta_position: float = G.DEFAULT_DELTA_POSITION
    delta_attitude: float = G.DEFAULT_DELTA_ATTITUDE
    eta_o_position: float = G.DEFAULT_MARGIN_POSITION
    eta_o_attitude: float = G.DEFAULT_MARGIN_ATTITUDE
    eps_position: float | None = None
    eps_attitude: float | None = None
    c: float | None = None

    name: ClassVar[str] = "fl-backstepping"
    position_law: ClassVar[int] = L.LAW_BACKSTEPPING
    attitude_law: ClassVar[int] = L.LAW_BACKSTEPPING

    def __post_init__(self) -> None:
        super().__post_init__()
        for f in ("delta_position", "delta_attitude"):
            check_nonnegative(f, getattr(self, f))
        for f in ("eta_o_position", "eta_o_attitude"):
            check_positive(f, getattr(self, f))
        for f in ("eps_position", "eps_attitude"):
            if getattr(self, f) is not None:
                check_positive(f, getattr(self, f))
        if self.c is not None:
            check_positive("c", self.c)

    def describe(self) -> str:
        return super().describe() + ("" if self.c is None else f" (c = {self.c:g})")

    def _channel_params(self, params: QuadParams, group: str, omega: float) -> dict[str, float]:
        kp, kv = G.pd_gains(omega, self.damping)
        c, kappa = G.backstepping_constants(kp, kv)
        if self.c is not None:
            c = self.c
        delta = getattr(self, f"delta_{group}")
        eta_o = getattr(self, f"eta_o_{group}")
        eps = getattr(self, f"eps_{group}")
        if eps is None:  # fixed by the default bound, so that a larger Delta really adds gain
            eta_default = getattr(G, f"DEFAULT_DELTA_{group.upper()}") + eta_o
            eps = eta_default * eta_default / kappa
        return {"c": c, "kappa": kappa, "Delta": delta, "eta_o": eta_o, "eps": eps}


@dataclasses.dataclass(frozen=True)
class FeedbackLinearizationSlidingMode(_Cascade):
    """Feedback linearization with sliding-mode outer laws (eqs. 27-30, E12).

    ``equivalent_control=False`` is the paper's law (no feedforward, state-dependent beta);
    True adds the equivalent-control term (``fl-smc-eq``). Sampled-loop rule: the in-layer gain
    ``(Delta + beta_o) / eps`` times the control period must stay <= 0.5. The default
    attitude derivatives are the filter's (:data:`SLIDING_MODE_ATTITUDE_DERIVATIVES`), also
    with ``equivalent_control=True`` here; ``fl-smc-eq`` itself defaults to bounded.
    """

    attitude_derivatives: str = SLIDING_MODE_ATTITUDE_DERIVATIVES

    delta_position: float = G.DEFAULT_DELTA_POSITION
    delta_attitude: float = G.DEFAULT_DELTA_ATTITUDE
    beta_o_position: float = G.DEFAULT_MARGIN_POSITION
    beta_o_attitude: float = G.DEFAULT_MARGIN_ATTITUDE
    eps_position: float | None = None
    eps_attitude: float | None = None
    equivalent_control: bool = False

    name: ClassVar[str] = "fl-smc"
    position_law: ClassVar[int] = L.LAW_SMC
    attitude_law: ClassVar[int] = L.LAW_SMC

    def __post_init__(self) -> None:
        super().__post_init__()
        for f in ("delta_position", "delta_attitude"):
            check_nonnegative(f, getattr(self, f))
        for f in ("beta_o_position", "beta_o_attitude"):
            check_positive(f, getattr(self, f))
        for f in ("eps_position", "eps_attitude"):
            if getattr(self, f) is not None:
                check_positive(f, getattr(self, f))
        if self.equivalent_control:
            object.__setattr__(self, "position_law", L.LAW_SMC_EQ)
            object.__setattr__(self, "attitude_law", L.LAW_SMC_EQ)

    def describe(self) -> str:
        return "fl-smc-eq" if self.equivalent_control else "fl-smc"

    @property
    def registry_name(self) -> str:
        return self.describe()

    def _channel_params(self, params: QuadParams, group: str, omega: float) -> dict[str, float]:
        delta = getattr(self, f"delta_{group}")
        beta_o = getattr(self, f"beta_o_{group}")
        eps = getattr(self, f"eps_{group}")
        if eps is None:  # fixed by the default bound, so that a larger Delta really adds gain
            eps = (getattr(G, f"DEFAULT_DELTA_{group.upper()}") + beta_o) / (4.0 * omega)
        return {"alpha": omega, "Delta": delta, "beta_o": beta_o, "eps": eps}

    def spec(self, params: QuadParams, dt: float) -> np.ndarray:
        g = super().spec(params, dt)
        bw = self.bandwidths(params)
        for group, omega in (("position", bw.omega_position), ("attitude", bw.omega_attitude)):
            prm = self._channel_params(params, group, omega)
            delta, beta_o, eps = prm["Delta"], prm["beta_o"], prm["eps"]
            if (delta + beta_o) / eps * dt > 0.5:
                raise ParameterError(
                    f"sliding mode {group}: (Delta + beta_o) / eps * dt must be <= 0.5 for the "
                    f"sampled loop, got ({delta} + {beta_o}) / {eps:.4g} * {dt} = "
                    f"{(delta + beta_o) / eps * dt:.3g}"
                )
        return g


@dataclasses.dataclass(frozen=True)
class SmallAnglePID(_Cascade):
    """The conventional cascade PID designed on the small-angle linearized model (the baseline),
    as a practitioner builds it.

    Position loops placed on the linearized model: fl-pd's hover poles plus the integrator's
    pole at -omega_pos / integrator_ratio (:meth:`_position_pid`); fl-pd's attitude gains and
    acceleration feedforward; no feedforward of the
    commanded attitude's derivatives (``attitude_derivatives="zero"``); the commanded roll and
    pitch clamped at ``angle_limit`` deg (None: no clamp; ``angle_clamp="axes"`` clamps roll and
    pitch each, so a diagonal command tilts up to acos(cos^2 30 deg) = 41.4 deg; ``"tilt"`` clamps
    the norm of (roll, pitch), the total tilt, keeping its direction; the acceleration limits of ``limits``
    stay as well); a position integrator with its zero at omega_pos / integrator_ratio that
    always runs (``integrator_band=None``; a number: only while ``|e| <`` that many m), with
    clamping anti-windup: it holds while any limit (acceleration or angle) is active, and
    ki * I_max = 0.3 g. Small-angle laws phi_d = (ux s - uy c)/g, theta_d = (ux c + uy s)/g,
    T = m (g + uz), tau = J u_eta.
    """

    attitude_derivatives: str = "zero"
    integrator_ratio: float = 5.0
    integrator_band: float | None = None
    angle_limit: float | None = 30.0  # deg
    integrator_design: str = "poles"
    angle_clamp: str = "axes"  # "axes": roll and pitch each; "tilt": the norm of (roll, pitch)

    name: ClassVar[str] = "pid"
    family: ClassVar[int] = L.FAMILY_SMALL_ANGLE

    def __post_init__(self) -> None:
        super().__post_init__()
        check_positive("integrator_ratio", self.integrator_ratio)
        if self.integrator_design not in ("poles", "zero"):
            raise ParameterError(f"integrator_design must be 'poles' or 'zero', got {self.integrator_design!r}")
        if self.integrator_band is not None:
            check_positive("integrator_band", self.integrator_band, "m")
        if self.angle_limit is not None:
            check_positive("angle_limit", self.angle_limit, "deg")
            if not self.angle_limit < 90.0:
                raise ParameterError(f"angle_limit must be < 90 deg, got {self.angle_limit}")
        if self.angle_clamp not in ANGLE_CLAMPS:
            raise ParameterError(f"angle_clamp must be one of {', '.join(ANGLE_CLAMPS)}, got {self.angle_clamp!r}")

    def _position_pid(self, params: QuadParams, omega: float) -> tuple[float, float, float]:
        """(kp, kv, ki) of the position loops. ``integrator_design="poles"``: the closed loop
        s^3 + kv s^2 + kp s + ki at hover has fl-pd's poles (s^2 + 2 zeta w s + w^2) and the
        integrator's pole at -w / integrator_ratio; "zero": fl-pd's kp, kv and
        ki = kp w / integrator_ratio (the integrator's zero near w / ratio; it moves the poles)."""
        kp, kv = self._position_pd(params, omega)
        p = omega / self.integrator_ratio
        if self.integrator_design == "poles":
            return kp + kv * p, kv + p, kp * p
        return kp, kv, kp * p

    def _channel_params(self, params: QuadParams, group: str, omega: float) -> dict[str, float]:
        if group == "position":
            kp, kv, _ = self._position_pid(params, omega)
            return {"kp": kp, "kv": kv}
        return super()._channel_params(params, group, omega)

    def _position_pd(self, params: QuadParams, omega: float) -> tuple[float, float]:
        return G.pd_gains(omega, self.damping)

    def _extra_spec(self, params: QuadParams, bw: G.Bandwidths, values: dict[str, Any]) -> None:
        ki = self._position_pid(params, bw.omega_position)[2]
        values["ki"] = ki
        values["i_max"] = 0.3 * params.g / ki
        values["i_band"] = 0.0 if self.integrator_band is None else self.integrator_band  # 0: always
        # a negative angle_max clamps the total tilt (the kernel's encoding, families/cascade.py)
        sign = -1.0 if self.angle_clamp == "tilt" else 1.0
        values["angle_max"] = 0.0 if self.angle_limit is None else sign * math.radians(self.angle_limit)

    def gains_table(self, params: QuadParams) -> dict[str, Any]:
        out = super().gains_table(params)
        bw = self.bandwidths(params)
        out["position ki"] = round(self._position_pid(params, bw.omega_position)[2], 6)
        out["integrator band (m)"] = "always" if self.integrator_band is None else self.integrator_band
        out["angle limit (deg)"] = "none" if self.angle_limit is None else (
            f"{self.angle_limit:g} (total tilt)" if self.angle_clamp == "tilt" else self.angle_limit)
        return out


@dataclasses.dataclass(frozen=True)
class SmallAnglePIDFeedforward(SmallAnglePID):
    """The earlier baseline, kept for comparison: the small-angle PID with the closed-loop
    attitude-derivative feedforward, no clamp on the commanded angles (the 45 deg acceleration
    limit becomes up to 57 deg through the small-angle map) and an integrator that runs only
    while |e| < 0.1 m."""

    attitude_derivatives: str = "closed-loop"
    integrator_band: float | None = 0.1
    angle_limit: float | None = None
    integrator_design: str = "zero"

    name: ClassVar[str] = "pid-ff"


@functools.lru_cache(maxsize=256)
def _lqr_block(block: tuple[float, float, float, float], b: tuple[float, float],
               weights: tuple[float, float, float]) -> tuple[float, float]:
    """(kp, kv) in acceleration units of the LQR (python-control) on a 2-state block.

    block : the block's A, row-major; b : its input column (``b[1]``, s'' = b[1] * input);
    weights : (Q_00, Q_11, R) of the Bryson cost. Remembered: every ``spec``, jet and gains
    table asks again for the same few blocks, and each Riccati solve costs milliseconds (more
    on a loaded machine, where BLAS's threads wait for a core); the answer is the same bits.
    """
    import control

    K, _, _ = control.lqr(np.array(block).reshape(2, 2), np.array(b).reshape(2, 1),
                          np.diag(weights[:2]), np.array([[weights[2]]]))
    return float(K[0, 0]) * b[1], float(K[0, 1]) * b[1]


@dataclasses.dataclass(frozen=True)
class LQRTunedPID(SmallAnglePID):
    """The small-angle cascade with PD gains from LQR (python-control) on blocks of
    ``linearize_hover``: cost ``(e / e_max)^2 + (e' / v_max)^2 + (u / u_max)^2`` (Bryson).
    Otherwise as ``pid`` (no derivative feedforward, angle clamp, integrator always on), with the
    integrator added to the LQR gains (``integrator_design="zero"``).
    """

    integrator_design: str = "zero"
    position_error_max: float = 0.25  # m
    velocity_error_max: float = 1.0  # m/s
    acceleration_max: float = 2.0  # m/s^2
    attitude_error_max: float = 0.05  # rad
    rate_error_max: float = 0.5  # rad/s
    angular_acceleration_max: float = 30.0  # rad/s^2

    name: ClassVar[str] = "pid-lqr"

    def __post_init__(self) -> None:
        super().__post_init__()
        for f in (
            "position_error_max", "velocity_error_max", "acceleration_max",
            "attitude_error_max", "rate_error_max", "angular_acceleration_max",
        ):
            check_positive(f, getattr(self, f))

    def _lqr(self, group: str, params: QuadParams) -> tuple[float, float]:
        """(kp, kv) in acceleration units from LQR on a block of ``linearize_hover``.

        Position: the (x, x') block with the pitch angle as its input (x'' = g theta); attitude:
        the (theta, theta') block with tau_theta as input (theta'' = tau / Jyy). Bryson weights
        with the acceleration limits converted to the block's input (theta_max = u_max / g,
        tau_max = Jyy alpha_max); the gains are then rescaled to u = s''.
        """
        from ..plant.model import linearize_hover

        A, B = linearize_hover(params)
        if group == "position":
            e, v, u = self.position_error_max, self.velocity_error_max, self.acceleration_max
            idx, b = [0, 6], A[[0, 6], 4:5]  # input: theta (rad)
        else:
            e, v, u = self.attitude_error_max, self.rate_error_max, self.angular_acceleration_max
            idx, b = [4, 10], B[[4, 10], 2:3]  # input: tau_theta (N m)
        gain = float(b[1, 0])  # s'' = gain * input
        block = tuple(float(a) for a in A[np.ix_(idx, idx)].ravel())
        return _lqr_block(block, (float(b[0, 0]), gain), (1 / e**2, 1 / v**2, (gain / u) ** 2))

    def _channel_params(self, params: QuadParams, group: str, omega: float) -> dict[str, float]:
        kp, kv = self._lqr(group, params)
        return {"kp": kp, "kv": kv}

    def _position_pd(self, params: QuadParams, omega: float) -> tuple[float, float]:
        return self._lqr("position", params)

    def closed_loop_poles(self, params: QuadParams) -> dict[str, np.ndarray]:
        """Poles of the LQR-designed loops s'' = u, per group (rad/s)."""
        out = {}
        for group in ("position", "attitude"):
            kp, kv = self._lqr(group, params)
            out[group] = np.roots([1.0, kv, kp])
        return out

    def gains_table(self, params: QuadParams) -> dict[str, Any]:
        out = super().gains_table(params)
        for group, poles in self.closed_loop_poles(params).items():
            out[f"{group} LQR poles"] = ", ".join(f"{p:.3g}" for p in poles)
        return out


@dataclasses.dataclass(frozen=True)
class GeometricSE3(CompiledController):
    """Geometric tracking on SE(3) (Lee, Leok & McClamroch 2010): the default of RotorPy and the
    "geometric nonlinear control" the paper names as future work. Same pole-placement rule:
    kx = omega_pos^2, kv = 2 zeta omega_pos (per unit mass), kR = omega_att^2,
    kw = 2 zeta omega_att (per unit inertia); same explicit acceleration limits.
    """

    omega_position: float | None = None
    omega_attitude: float | None = None
    damping: float = G.DEFAULT_DAMPING
    limits: AccelerationLimits = dataclasses.field(default_factory=AccelerationLimits)

    name: ClassVar[str] = "se3"

    def __post_init__(self) -> None:
        for f in ("omega_position", "omega_attitude"):
            if getattr(self, f) is not None:
                check_positive(f, getattr(self, f), "rad/s")
        check_positive("damping", self.damping)
        if isinstance(self.limits, dict):
            object.__setattr__(self, "limits", AccelerationLimits(**self.limits))

    def spec(self, params: QuadParams, dt: float) -> np.ndarray:
        check_positive("dt", dt, "s")
        bw = G.Bandwidths.resolve(params, self.omega_position, self.omega_attitude, self.damping)
        vert_min, tan_tilt_max, accel_max = self.limits.resolve(params)
        kx, kv = G.pd_gains(bw.omega_position, bw.damping)
        kr, kw = G.pd_gains(bw.omega_attitude, bw.damping)
        return FAMILIES.by_code(L.FAMILY_SE3).gains.pack(
            family=L.FAMILY_SE3, dt=dt, vert_min=vert_min, tilt_max=tan_tilt_max, accel_max=accel_max,
            kx=kx, kv=kv, kR=kr, kw=kw, out=np.zeros(L.G_SIZE),
        )

    def gains_table(self, params: QuadParams) -> dict[str, Any]:
        bw = G.Bandwidths.resolve(params, self.omega_position, self.omega_attitude, self.damping)
        kx, kv = G.pd_gains(bw.omega_position, bw.damping)
        kr, kw = G.pd_gains(bw.omega_attitude, bw.damping)
        return {"kx (1/s^2)": kx, "kv (1/s)": kv, "kR (1/s^2)": kr, "kw (1/s)": kw}


@dataclasses.dataclass(frozen=True)
class FeedbackLinearizationSlidingModeEq(FeedbackLinearizationSlidingMode):
    """Sliding mode with the equivalent-control term (errata section 3, Slotine & Li ch. 7):
    u = s_d'' - alpha e2 - (Delta + beta_o) sat(S / eps). Default attitude derivatives: bounded."""

    attitude_derivatives: str = DEFAULT_ATTITUDE_DERIVATIVES
    equivalent_control: bool = True

    name: ClassVar[str] = "fl-smc-eq"

CONTROLLERS.register("fl-pd", FeedbackLinearizationPD, "feedback linearization + PD (eqs. 10-15)")
CONTROLLERS.register(
    "fl-backstepping", FeedbackLinearizationBackstepping,
    "feedback linearization + backstepping/Lyapunov redesign (eqs. 20-26)",
)
CONTROLLERS.register(
    "fl-smc", FeedbackLinearizationSlidingMode, "feedback linearization + sliding mode as printed (eqs. 27-30)"
)
CONTROLLERS.register("fl-smc-eq", FeedbackLinearizationSlidingModeEq, "feedback linearization + sliding mode with equivalent control")
CONTROLLERS.register("pid", SmallAnglePID, "conventional cascade PID on the small-angle linearized model")
CONTROLLERS.register(
    "pid-ff", SmallAnglePIDFeedforward,
    "small-angle PID with attitude-derivative feedforward and a band-limited integrator (the earlier baseline)",
)
CONTROLLERS.register("pid-lqr", LQRTunedPID, "small-angle cascade with LQR-designed gains")
CONTROLLERS.register("se3", GeometricSE3, "geometric tracking controller on SE(3) (Lee et al. 2010)")


def make_controller(name: str, **kwargs: Any) -> Controller:
    """The registered controller ``name`` built with ``kwargs``."""
    return CONTROLLERS.create(name, **kwargs)
