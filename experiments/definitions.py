"""The paper's experiments as data: what to fly, with which controllers, for how long.

Nothing here runs a simulation. :func:`paper_experiments` lists every figure's cases as
:class:`Experiment` records; :func:`paper_sweep` defines the step-size sweep of claim C3;
:data:`FIGURES` says which experiments make which figure. ``quick=True`` gives the same
structure (every figure, every claim) with fewer controllers, shorter runs and a coarser sweep.

Common setup (the paper's): vehicle preset ``paper``, hover start at rest, psi = 0,
dt = 1 ms, control at 1 kHz, ideal actuators; every experiment is repeated with
``actuators="rotors"``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

from quadlaw import references as refs

from .rules import RULES

# What the text of the paper this project holds (/work/shared/paper at the time of writing) says
# of itself: its title and keywords. It names no authors, affiliation, venue or year and has no
# reference list; the newest work it cites (author-year, in the text) is Joukhadar et al. (2019).
PAPER_TITLE = "Control System Analysis and Design of Quadcopter in the Presence of Unmodelled Dynamics and Disturbances"
PAPER_KEYWORDS = ("Nonlinear Control", "Feedback Linearization", "Quadcopter", "Unmodelled Dynamics and Disturbances")
PAPER_NEWEST_CITATION = "Joukhadar et al. (2019)"
PAPER_NOT_IN_TEXT = "authors, affiliation, venue or year"

PRESET = "paper"
DT = 1e-3  # s, RK4 step
CONTROL_RATE = 1000.0  # Hz
ACTUATORS = ("ideal", "rotors")
SAVE_EVERY = 10  # log every 10th step (10 ms) for the figures and the windowed metrics
SEED = 20240607  # root of the per-experiment seeds (only the wind is random)

ALL_CONTROLLERS = ("pid", "fl-pd", "fl-backstepping", "fl-smc", "fl-smc-eq", "pid-lqr", "se3")
QUICK_CONTROLLERS = ("pid", "fl-pd", "fl-backstepping", "fl-smc", "fl-smc-eq")

# Controllers flown under a label of their own: a registered name and its keywords. The
# baseline's variants (each claim is judged again with each in place of pid), the paper's
# literal backstepping law, and Remark 1's ablations of eq. (11).
VARIANTS: dict[str, tuple[str, dict[str, Any]]] = {
    "pid-ff": ("pid-ff", {}),  # the earlier baseline: closed-loop derivative feedforward, no clamp, band
    "pid-ff-zero": ("pid-ff", {"attitude_derivatives": "zero"}),  # ... without the feedforward
    "pid-noclamp": ("pid", {"angle_limit": None}),  # pid without the 30 deg clamp
    "pid-band": ("pid", {"integrator_band": 0.1}),  # pid integrating only while |e| < 0.1 m
    "fl-backstepping-c1": ("fl-backstepping", {"c": 1.0}),  # the paper's rho(e1) = -e1
    "fl-pd-noA": ("fl-pd", {"ablate": ("A",)}),
    "fl-pd-noRw": ("fl-pd", {"ablate": ("R_w",)}),
    "fl-pd-nocoriolis": ("fl-pd", {"ablate": ("coriolis",)}),
    "pid-tilt": ("pid", {"angle_clamp": "tilt"}),  # pid clamping the total tilt (norm of roll, pitch) at 30 deg
}
BASELINE = "pid"
BASELINE_VARIANTS = ("pid-ff", "pid-ff-zero", "pid-noclamp", "pid-band", "pid-tilt")

# The FL laws' attitude-derivative modes (the library's, quadlaw.control.families.cascade.
# DERIV_NAMES): every FL law of the claims is flown again with each mode other than its own
# default, under the label "<law>@<mode>", so that each claim's sensitivity row shows every mode
# whatever the defaults are (they differ per law).
MODE_SEP = "@"
MODE_LAWS = ("fl-pd", "fl-backstepping", "fl-backstepping-c1", "fl-smc", "fl-smc-eq",
             "fl-pd-noA", "fl-pd-noRw", "fl-pd-nocoriolis")


def modes() -> tuple[str, ...]:
    """Every attitude-derivative mode the library knows."""
    from quadlaw.control.families.cascade import DERIV_NAMES

    return tuple(DERIV_NAMES)


MODES = modes()


def default_mode(label: str = "fl-pd") -> str:
    """A law's default attitude-derivative mode (the library's, read at run time)."""
    from quadlaw.registry import CONTROLLERS

    name, kwargs = VARIANTS.get(label, (label, {}))
    return str(kwargs.get("attitude_derivatives", CONTROLLERS.entry(name).parameters()["attitude_derivatives"]))


def with_modes(labels: tuple[str, ...]) -> tuple[str, ...]:
    """The labels and, for each FL law among them, its label with every mode but its default."""
    return labels + tuple(f"{c}{MODE_SEP}{m}" for c in labels if c in MODE_LAWS for m in MODES
                          if m != default_mode(c))


def _mode_variant(label: str) -> tuple[str, dict[str, Any]]:
    base, _, mode = label.rpartition(MODE_SEP)
    name, kwargs = VARIANTS.get(base, (base, {}))
    return name, {**kwargs, "attitude_derivatives": mode}


VARIANTS.update({f"{c}{MODE_SEP}{m}": _mode_variant(f"{c}{MODE_SEP}{m}") for c in MODE_LAWS for m in MODES})
# Per claim, (flown label, stands in for): the paper's literal backstepping (c = 1) in place of
# the generalised one, and the generalised sliding mode (equivalent control) in place of the
# printed law that C6 scores.
LITERAL_SWAPS = {
    "C5": (("fl-backstepping-c1", "fl-backstepping"),),
    "C6": (("fl-backstepping-c1", "fl-backstepping"), ("fl-smc-eq", "fl-smc")),
}
ABLATIONS = ("fl-pd-noA", "fl-pd-noRw", "fl-pd-nocoriolis")
IDEAL_ONLY = BASELINE_VARIANTS + ABLATIONS + tuple(k for k in VARIANTS if MODE_SEP in k)  # ideal actuators only


def registry_name(label: str) -> str:
    """The registered controller a label flies."""
    return VARIANTS[label][0] if label in VARIANTS else label


# What --quick leaves out, by claim: its verdict there is not the paper's verdict.
QUICK_CANNOT_JUDGE = {
    "C1": "no diagonal step (x and y only)",
    "C2": "no diagonal step (x and y only), 6 s runs",
    "C3": "a coarse step sweep (sizes x4, one bisection round)",
    "C4": "three of the six tracking cases; 12 s runs (the last-5 s window starts at 7 s)",
    "C5": "20 s of the disturbed sinusoid (two reference periods), no sin(t) case",
    "C6": "20 s of the disturbed sinusoid, no sin(t) case",
    "C7": "a 4 s wind run (no last-5 s window) and a 6 s mismatch step",
    "sensitivity": "no baseline variants, literal laws or ablations are flown",
    "R1": "no ablations are flown (its verdict row is empty of data)",
    "eps": "no boundary-layer sweep (Lyapunov bound, chattering) and no eps step maps (near-global stability)",
    "ROC": "an 8 x 12 step map at azimuth 0 for pid and fl-pd only, no bisection, no initial-condition map",
    "Monte Carlo": "2 samples (no verdict can be shown robust; 0 of 2 already reads fragile), C8 on 4 x 6 maps of "
                   "pid and fl-pd, no E1 or E2 row",
}

SMALL_STEP = 0.5  # m (fig. 4)
LARGE_STEP = 5.0  # m (fig. 5)
DIRECTIONS = {
    "x": (1.0, 0.0, 0.0),
    "y": (0.0, 1.0, 0.0),  # roll: phi heads for the Z-X-Y singularity at 90 deg
    "diagonal": (math.sqrt(0.5), math.sqrt(0.5), 0.0),  # horizontal diagonal x = y
}
G = 9.81

# fig. 7/8: the paper's z'' += sin(x), with x driven by a sinusoid reference (our reading).
FIG7_REFERENCE = {"amplitude": (2.0, 0.0, 0.0), "frequency": (0.1, 0.1, 0.1)}  # m, Hz
FIG7_PERIOD = 10.0  # s, period of that reference
TRUE_BOUND = 1.0  # m/s^2, |sin(.)| <= 1: the disturbance's true bound
LOW_DELTA = 0.3  # m/s^2, an assumed Delta below the true bound

# Experiment names the claims refer to.
FIG7_MAIN = "fig7_sin_x"
FIG7_LOW_DELTA = "fig7_sin_x_delta_0.3"
FIG7_SIN_T = "fig7_sin_t"
FIG8_MAIN = "fig8_sin_x"
FIG8_LOW_DELTA = "fig8_sin_x_delta_0.3"
FIG8_SIN_T = "fig8_sin_t"
TRANSIENT_WINDOW = 3.0  # s, fig. 8 transient = IAE over [0, 3] s
STEADY_WINDOW = 5.0  # s, fig. 8 steady state = RMS error over the last 5 s


@dataclasses.dataclass(frozen=True)
class DisturbanceSpec:
    """A registered disturbance by name (``quadlaw.registry.DISTURBANCES``) and its keywords."""

    name: str
    params: Mapping[str, Any] = dataclasses.field(default_factory=dict)

    def key(self) -> tuple:
        return (self.name, tuple(sorted((k, repr(v)) for k, v in self.params.items())))


@dataclasses.dataclass(frozen=True)
class Experiment:
    """One case of one figure, flown by each of ``controllers`` with each actuator model.

    name : unique; names the data folder and the metrics rows.
    group : the figure it belongs to (``fig4`` ... ``mismatch``); case : panel title.
    reference : a quadlaw reference (the vehicle starts at rest on it, "hover start").
    controllers : registry names. disturbances : DisturbanceSpecs (they add up).
    duration : s. scale : ``small``/``large`` for the claims, or "".
    plot : what the panel shows: ``axis`` (distance along ``step_axis``), ``x``/``y``/``z``
        (one coordinate), ``xy`` (ground track) or ``error`` (|position error|), all against t
        except ``xy``.
    step_axis : unit direction of a step (step metrics use the distance along it), or None.
    step_size : m, for steps. assumed_delta : the Delta (m/s^2) the robust laws assume on the
        position channels: a number, ``"3sigma"`` (the wind's ``robust_delta``),
        ``"3sigma+mean"`` (plus the mean wind's steady drag) or None (the controller default,
        1.0 = the true bound of sin()) or ``"mass"`` (g |dm| / m of the plant's mass error, the
        acceleration the mismatch leaves unexplained).
    mass_factor, inertia_factor : plant = nominal scaled by these; the controller believes
        the nominal preset. period : s, reference period for the growth measure (fig. 7).
    seed_name : the name the random parts' seed is drawn from (None: ``name``): cases that
        differ only in the robust laws' Delta fly the same wind.
    """

    name: str
    group: str
    case: str
    reference: refs.Reference
    controllers: tuple[str, ...]
    disturbances: tuple[DisturbanceSpec, ...] = ()
    duration: float = 10.0
    scale: str = ""
    plot: str = "axis"
    step_axis: tuple[float, float, float] | None = None
    step_size: float | None = None
    assumed_delta: float | str | None = None
    mass_factor: float = 1.0
    inertia_factor: float = 1.0
    period: float | None = None
    start: str = "rest"
    seed_name: str | None = None

    @property
    def seed_key(self) -> str:
        return self.seed_name or self.name

    def __post_init__(self) -> None:
        if self.start not in STARTS:
            raise ValueError(f"start must be one of {', '.join(STARTS)}, got {self.start!r}")


STARTS = ("rest", "on reference")
ON_REFERENCE_SUFFIX = "_onref"  # the experiment name of a start on the reference


def on_reference(exps: list[Experiment], controllers: tuple[str, ...]) -> list[Experiment]:
    """The same experiments started on the reference (group ``<group>-onref``, name suffixed)."""
    return [
        dataclasses.replace(e, name=e.name + ON_REFERENCE_SUFFIX, group=e.group + "-onref", start="on reference",
                            case=e.case + ", start on the reference", controllers=controllers)
        for e in exps
    ]


@dataclasses.dataclass(frozen=True)
class Sweep:
    """Step-size sweep along ``direction``: sizes ``base * 2**k`` up to ``max_size``, then
    ``bisect_rounds`` rounds of ``bisect_points`` evenly spaced sizes between the last
    survived and the first failed size. Survive = not diverged and |error| < ``tolerance`` m
    at ``duration`` s."""

    name: str
    direction: tuple[float, float, float]
    controllers: tuple[str, ...]
    base: float = 0.25
    max_size: float = 64.0
    ratio: float = 2.0
    duration: float = 20.0
    tolerance: float = RULES.tolerance
    bisect_rounds: int = 2
    bisect_points: int = 7

    def grid(self) -> list[float]:
        out, s = [], self.base
        while s <= self.max_size * (1 + 1e-12):
            out.append(s)
            s *= self.ratio
        return out


@dataclasses.dataclass(frozen=True)
class FigureSpec:
    """A figure: its file stem, title, the experiment group it draws and a caption."""

    stem: str
    group: str
    title: str
    caption: str
    controllers: tuple[str, ...] | None = None  # drawn (None: every controller flown but the mode variants)
    xlim: tuple[float, float] | None = None  # s, a zoom on the time axis (None: the whole run)


PAIR = ("pid", "fl-pd")
_SUPP = (
    " Supplementary: every controller flown, the baseline's variants included (ideal actuators only for "
    "the variants)."
)

FIGURES = (
    FigureSpec(
        "fig4_small_steps",
        "fig4",
        "Fig. 4: small position steps (0.5 m), FL+PD vs PID",
        "Distance along the step direction after a 0.5 m step along x, along y and along the horizontal "
        "diagonal; reference dashed. Look at the overshoot (pid's always-on integrator winds up during the "
        "rise: 16 %, fl-pd none) and the settling (C1 scores overshoot, 2 % settling time and RMSE).",
        PAIR,
    ),
    FigureSpec(
        "fig4_supplementary",
        "fig4",
        "Fig. 4 (supplementary): small steps, every controller",
        "As fig. 4." + _SUPP,
    ),
    FigureSpec(
        "fig5_large_steps",
        "fig5",
        "Fig. 5: large position steps (5 m), FL+PD vs PID",
        "As fig. 4 with 5 m steps (C2 scores the RMSE). A cross marks where a run diverged (the simulator "
        "stops a vehicle that leaves the divergence bounds, e.g. tilt > 85 deg), a dotted stub follows it and "
        "the panel's legend gives the divergence time.",
        PAIR,
    ),
    FigureSpec(
        "fig5_supplementary",
        "fig5",
        "Fig. 5 (supplementary): large steps, every controller",
        "As fig. 5. `pid-ff` (the earlier baseline, no angle clamp) diverges along x and y." + _SUPP,
    ),
    FigureSpec(
        "sweep_step_size",
        "sweep",
        "Step-size sweep along x (claim C3), FL+PD vs PID",
        "RMSE over 20 s divided by the step size, against the step size (log x). Crosses: runs that diverged "
        "(RMSE up to the divergence); star: largest survived step (not diverged and |error| < 5 cm at 20 s).",
        PAIR,
    ),
    FigureSpec(
        "sweep_supplementary",
        "sweep",
        "Step-size sweep along x (supplementary): every controller",
        "As the sweep figure." + _SUPP,
    ),
    FigureSpec(
        "fig6_sinusoid_circle",
        "fig6",
        "Fig. 6: sinusoid and circle tracking, FL+PD vs PID",
        "Sinusoids in x (x against t) and horizontal circles (ground track) at small and large "
        "amplitude/frequency; circles of 0.02 g, 0.9 g (scored) and 1 g (the limit case: exactly the 45 deg tilt "
        "limit, not scored). C4 scores the RMS error over the last 5 s, once the vehicle is on the trajectory.",
        PAIR,
    ),
    FigureSpec(
        "fig6_supplementary",
        "fig6",
        "Fig. 6 (supplementary): tracking, every controller",
        "As fig. 6." + _SUPP,
    ),
    FigureSpec(
        "fig6_on_reference",
        "fig6-onref",
        "Fig. 6 started on the reference (C4's second reading), FL+PD vs PID",
        "The cases of fig. 6 flown again from the reference's own state at t = 0 (position, velocity and the "
        "attitude of its acceleration, `quadlaw.control.state_on_reference`), so no catch-up from rest: what is "
        "left is each law's tracking error on the trajectory. Look at the 1 g sinusoid (pid lags and loses "
        "amplitude) and the 0.9 g circle (pid's 30 deg clamp cannot give the 42 deg tilt it needs, so pid leaves the "
        "circle from the first second); fl-pd stays on the reference line in every scored case. The 1 g circle is "
        "the limit case (not scored).",
        PAIR,
    ),
    FigureSpec(
        "fig7_on_reference",
        "fig7-onref",
        "Fig. 7 started on the reference (C5's second reading), backstepping vs PID",
        "z against t under z'' += sin(x), started on the 2 m, 0.1 Hz sinusoid in x. Look at the steady "
        "amplitude of z: both stay bounded from the first period on (pid about +-0.15 m, backstepping about "
        "+-0.085 m); C5 scores the growth and the RMS error over the last 5 s.",
        ("pid", "fl-backstepping"),
    ),
    FigureSpec(
        "fig7_disturbance_pid_vs_backstepping",
        "fig7",
        "Fig. 7: z'' += sin(x), backstepping vs PID",
        "Altitude z against t (reference z = 0 dashed; z is what C5 scores) while x follows a 2 m, 0.1 Hz "
        "sinusoid; rows: the true bound as Delta, an assumed Delta of 0.3 < 1, and z'' += sin(t). Light green: "
        "the paper's own backstepping (c = 1), slower than the generalised law (c = 3.5) and with a 3x larger "
        "error; neither pid nor backstepping diverges.",
        ("pid", "fl-backstepping", "fl-backstepping-c1"),
    ),
    FigureSpec(
        "fig7_supplementary",
        "fig7",
        "Fig. 7 (supplementary): z'' += sin(x), the baseline's variants",
        "As fig. 7 with the baseline's variants (ideal actuators only). `pid-noclamp` nearly overlays `pid`: pid's 30 "
        "deg clamp is active only for a fraction of a second at the start, in the catch-up from rest (its "
        "`time_limited` in metrics.csv).",
    ),
    FigureSpec(
        "fig8_disturbance_smc_vs_backstepping",
        "fig8",
        "Fig. 8: z'' += sin(x), sliding mode vs backstepping",
        "z against t (C6 scores z, the disturbed channel; the 3-D error is its second reading). Sliding mode as "
        "printed (fl-smc) and with equivalent control (fl-smc-eq; it overlays fl-smc when Delta = 1) against "
        "backstepping, generalised and as printed (c = 1). With Delta = 0.3 fl-smc-eq ramps: outside the "
        "boundary layer its reaching speed |S'| is bounded by (Delta + beta_o), so S, and with it the error "
        "(S = e' + alpha e), changes at most (Delta + beta_o) / alpha per unit time. fl-smc-eq is dashed and the "
        "paper's backstepping (c = 1) dotted, so that a law overlaying another stays visible; the next figure "
        "zooms on the first 3 s that C6 scores as the transient.",
    ),
    FigureSpec(
        "fig8_transient",
        "fig8",
        "Fig. 8, the transient C6 scores (0-3 s)",
        "As fig. 8 on t = 0-3 s, the window of C6's transient (IAE of the z error): look at which law reaches z = 0 "
        "first and how far each overshoots.",
        xlim=(0.0, 3.0),
    ),
    FigureSpec(
        "wind_dryden",
        "wind",
        "Every controller in Dryden wind",
        "Position error norm while hovering in a 5 m/s mean wind along x with Dryden turbulence (same "
        "realization for every controller and every row; C7 scores the RMS error over the last 5 s). Top: the "
        "robust laws assume Delta = the mean wind's steady drag plus 3 sigma of the turbulence (the disturbance "
        "flown, C7's headline); below (full mode only): the robust laws again with Delta = 3 sigma only and with "
        "Delta = 1 (the default).",
    ),
    FigureSpec(
        "mismatch_30pct",
        "mismatch",
        "Every controller with 30 % mass and inertia mismatch",
        "Position error norm for a step to (2, 0, 1) m when the plant is 30 % heavier (mass and inertia) than "
        "the model the controller uses; the robust laws assume Delta = g |dm| / m = 2.26 m/s^2 (the acceleration the "
        "mass error leaves unexplained; full mode: again with Delta = 1 below), and the last row has the inertia "
        "error only. C7 scores the RMS error over the last 5 s: pid's integrator removes the offset the FL laws keep.",
    ),
    FigureSpec(
        "ablation_eq11",
        "ablation",
        "Remark 1: fl-pd with one term of eq. (11) removed",
        "Position error norm (log) of fl-pd and of fl-pd without A, with R_w = I and without the Coriolis term "
        "(R1); the terms vanish on an x-step, so the manoeuvres move several Euler angles. Look at the tracking "
        "phase (t > 5 s): each ablation lifts the error floor from 1e-5-1e-4 m to 1e-3-5e-3 m, about what the "
        "rotor model's 20 ms motor lag alone costs the full law (right column; the ablations fly ideal "
        "actuators only); the steps are unaffected.",
    ),
)


def _steps(
    group: str,
    size: float,
    controllers: tuple[str, ...],
    duration: float,
    scale: str,
    directions: tuple[str, ...],
) -> list[Experiment]:
    out = []
    for case in directions:
        u = DIRECTIONS[case]
        out.append(
            Experiment(
                name=f"{group}_step_{case}_{size:g}m",
                group=group,
                case=f"{size:g} m step along {case}",
                reference=refs.Step(start=(0.0, 0.0, 0.0), end=tuple(size * c for c in u)),
                controllers=controllers,
                duration=duration,
                scale=scale,
                plot="axis",
                step_axis=u,
                step_size=size,
            )
        )
    return out


def _fig6(controllers: tuple[str, ...], duration: float, keys: tuple[str, ...] | None) -> list[Experiment]:
    f_1g = math.sqrt(G / 5.0) / (2 * math.pi)  # r w^2 = g at r = 5 m
    f_09g = math.sqrt(0.9 * G / 5.0) / (2 * math.pi)  # 0.9 g: inside the 45 deg tilt limit
    f_sin_1g = math.sqrt(G / 0.5) / (2 * math.pi)  # A w^2 = g at A = 0.5 m
    cases = [
        (
            "sin_small",
            "sinusoid 0.5 m, 0.1 Hz (peak 0.02 g)",
            "small",
            refs.Sinusoid(amplitude=(0.5, 0, 0), frequency=(0.1, 0.1, 0.1)),
            "x",
        ),
        (
            "sin_large_amplitude",
            "sinusoid 5 m, 0.1 Hz (peak 0.2 g)",
            "large",
            refs.Sinusoid(amplitude=(5.0, 0, 0), frequency=(0.1, 0.1, 0.1)),
            "x",
        ),
        (
            "sin_large_frequency",
            f"sinusoid 0.5 m, {f_sin_1g:.3g} Hz (peak 1 g)",
            "large",
            refs.Sinusoid(amplitude=(0.5, 0, 0), frequency=(f_sin_1g, 0.1, 0.1)),
            "x",
        ),
        (
            "circle_small",
            "circle r = 0.5 m, 0.1 Hz (0.02 g)",
            "small",
            refs.Circle(radius=0.5, frequency=0.1),
            "xy",
        ),
        (
            "circle_large",
            f"circle r = 5 m, {f_09g:.3g} Hz (0.9 g)",
            "large",
            refs.Circle(radius=5.0, frequency=f_09g),
            "xy",
        ),
        (  # exactly on the 45 deg tilt limit: no margin left for any law; reported, not scored
            "circle_1g",
            f"circle r = 5 m, {f_1g:.3g} Hz (1 g, limit case)",
            "limit",
            refs.Circle(radius=5.0, frequency=f_1g),
            "xy",
        ),
    ]
    return [
        Experiment(
            name=f"fig6_{key}",
            group="fig6",
            case=case,
            reference=ref,
            controllers=controllers,
            duration=duration,
            scale=scale,
            plot=plot,
        )
        for key, case, scale, ref, plot in cases
        if keys is None or key in keys
    ]


def _disturbed(
    group: str, controllers: tuple[str, ...], duration: float, with_sin_t: bool, main_only: tuple[str, ...] = ()
) -> list[Experiment]:
    """The fig. 7/8 cases; ``main_only``: controllers flown in the scored case (sin x, Delta = 1) only."""
    ref = refs.Sinusoid(**FIG7_REFERENCE)
    sin_x = DisturbanceSpec(
        "state-sine", {"channel": "z", "variable": "x", "amplitude": 1.0, "wavenumber": 1.0}
    )
    sin_t = DisturbanceSpec("sinusoid", {"channel": "z", "amplitude": 1.0, "frequency": 1.0 / (2 * math.pi)})
    cases = [
        (f"{group}_sin_x", "z'' += sin(x), Delta = 1 (the true bound)", (sin_x,), None),
        (f"{group}_sin_x_delta_0.3", "z'' += sin(x), Delta = 0.3 < true bound 1", (sin_x,), LOW_DELTA),
        (f"{group}_sin_t", "z'' += sin(t), Delta = 1", (sin_t,), None),
    ]
    return [
        Experiment(
            name=name,
            group=group,
            case=case,
            reference=ref,
            controllers=controllers + (main_only if name == f"{group}_sin_x" else ()),
            disturbances=dist,
            duration=duration,
            plot="z",
            assumed_delta=delta,
            period=FIG7_PERIOD,
        )
        for name, case, dist, delta in cases
        if with_sin_t or not name.endswith("_sin_t")
    ]


def paper_experiments(quick: bool = False) -> list[Experiment]:
    """Every experiment of the report (figures 4-8, wind, mismatch)."""
    every = QUICK_CONTROLLERS if quick else ALL_CONTROLLERS
    step_t = 6.0 if quick else 10.0
    track_t = 12.0 if quick else 20.0
    # fig. 7/8: six reference periods, so that the growth measure (last period against the one
    # before) sees the steady periodic error, not the slow start of pid's integrator.
    dist_t = 20.0 if quick else 60.0
    pair = ("pid", "fl-pd")
    variants = () if quick else BASELINE_VARIANTS
    every_v = every + variants
    directions = ("x", "y") if quick else tuple(DIRECTIONS)
    fig6_keys = ("sin_small", "sin_large_frequency", "circle_large") if quick else None
    literal_bs = () if quick else ("fl-backstepping-c1",)
    out: list[Experiment] = []
    fl_modes = () if quick else with_modes(("fl-pd",))[1:]  # C1-C4 read fl-pd only
    out += _steps("fig4", SMALL_STEP, pair if quick else every_v + fl_modes, step_t, "small", directions)
    # quick: the earlier baseline pid-ff beside the pair, a run that diverges (on the 5 m steps at 0.36 s)
    out += _steps("fig5", LARGE_STEP, (*pair, "pid-ff") if quick else every_v + fl_modes, step_t, "large", directions)
    out += _fig6(pair if quick else every_v + fl_modes, track_t, fig6_keys)
    out += on_reference(_fig6(pair, track_t, fig6_keys), pair)  # C4's second reading
    fig7 = ("pid", "fl-backstepping", "fl-backstepping-c1", *variants)
    fig7_modes = () if quick else with_modes(("fl-backstepping", "fl-backstepping-c1"))[2:]  # C5 reads these
    out += _disturbed("fig7", fig7, dist_t, not quick, fig7_modes)
    out += on_reference([e for e in _disturbed("fig7", (), dist_t, False) if e.name == FIG7_MAIN],
                        ("pid", "fl-backstepping", "fl-backstepping-c1"))  # C5's second reading
    fig8 = ("fl-backstepping", *literal_bs, "fl-smc", "fl-smc-eq")
    fig8_modes = () if quick else with_modes(("fl-backstepping", "fl-smc"))[2:]  # C6 reads these two
    out += _disturbed("fig8", fig8, dist_t, not quick, fig8_modes)
    c7 = every_v if quick else with_modes(every_v)
    robust = ("fl-backstepping", "fl-smc", "fl-smc-eq")
    wind = DisturbanceSpec("dryden", {"mean": (5.0, 0.0, 0.0)})
    wind_t = 4.0 if quick else 20.0
    out.append(Experiment(
        name="wind_dryden_hover", group="wind",
        case="hover, Dryden wind 5 m/s along x, Delta = mean-wind drag + 3 sigma",
        reference=refs.Hover(), controllers=c7, disturbances=(wind,), duration=wind_t, plot="error",
        assumed_delta="3sigma+mean"))
    if not quick:  # the robust laws again in the same wind with the Delta of the earlier rules, and the default
        for suffix, case, delta in (("_delta_3sigma", "same wind, robust laws' Delta = 3 sigma only", "3sigma"),
                                    ("_delta_1", "same wind, robust laws' Delta = 1 (default)", 1.0)):
            out.append(Experiment(
                name="wind_dryden_hover" + suffix, group="wind", case=case, reference=refs.Hover(),
                controllers=robust, disturbances=(wind,), duration=wind_t, plot="error", assumed_delta=delta,
                seed_name="wind_dryden_hover"))
    mismatch = {"group": "mismatch", "reference": refs.Step(end=(2.0, 0.0, 1.0)), "duration": step_t, "plot": "error"}
    out.append(Experiment(name="mismatch_step", case="step to (2, 0, 1) m, plant mass and inertia x 1.3, "
                          "Delta = g |dm| / m", controllers=c7, mass_factor=1.3, inertia_factor=1.3,
                          assumed_delta="mass", **mismatch))
    if not quick:
        out.append(Experiment(name="mismatch_step_delta_1", case="the same, robust laws' Delta = 1 (default)",
                              controllers=robust, mass_factor=1.3, inertia_factor=1.3, assumed_delta=1.0, **mismatch))
    out.append(Experiment(name="mismatch_inertia_step", case="the same step, plant inertia x 1.3 only",
                          controllers=c7, inertia_factor=1.3, **mismatch))
    if not quick:
        out += ablation_experiments()
    return out


def ablation_experiments() -> list[Experiment]:
    """Remark 1: fl-pd against fl-pd with one term of eq. (11) removed, on manoeuvres that move
    more than one Euler angle (on an x-step only theta moves and the three terms vanish)."""
    ctrls = with_modes(("fl-pd", *ABLATIONS))
    d = DIRECTIONS["diagonal"]
    cases = [
        ("ablation_diagonal_5m", "5 m diagonal step", refs.Step(end=(5 * d[0], 5 * d[1], 0.0)), 10.0),
        (
            "ablation_diagonal_yaw",
            "5 m diagonal step with a 90 deg yaw turn",
            refs.Step(end=(5 * d[0], 5 * d[1], 0.0), yaw=0.0, yaw_end=math.pi / 2),
            10.0,
        ),
        ("ablation_circle_yaw", "circle r = 2 m, 0.3 Hz (0.72 g), yaw 60 deg", refs.Circle(radius=2.0, frequency=0.3, yaw=math.pi / 3), 20.0),
        (
            "ablation_figure_eight",
            "figure-eight 4 x 1 m, 0.2 Hz (peaks 0.64 g in x and in y)",
            refs.FigureEight(amplitude_x=4.0, amplitude_y=1.0, frequency=0.2),
            20.0,
        ),
    ]
    return [
        Experiment(name=n, group="ablation", case=c, reference=r, controllers=ctrls, duration=t, plot="error")
        for n, c, r, t in cases
    ]


def paper_sweep(quick: bool = False) -> Sweep:
    """The step-size sweep along x of claim C3."""
    if quick:
        return Sweep(
            "sweep_x", DIRECTIONS["x"], ("pid", "fl-pd"), ratio=4.0, bisect_rounds=1, bisect_points=3
        )
    return Sweep("sweep_x", DIRECTIONS["x"], ALL_CONTROLLERS + BASELINE_VARIANTS + with_modes(("fl-pd",))[1:])
