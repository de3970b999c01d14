"""V(t) of the Lyapunov-based laws on fig. 7/8's case (z'' += sin(x)), from the saved series,
each with the bounds its own analysis gives (the z channel, e1 = z - z_r, e2 = z' - z_r').

Backstepping (eqs. 20-26, errata E9-E11, generalised with slope c): zeta = e2 + c e1,
``V = (e1^2 + zeta^2) / 2``. Inside the layer ``V' <= -c e1^2 - kappa zeta^2 + eps/4`` (eq. 21
with eta inside the sat; errata, "(21) eta inside sat"), so:

* the rate line: V falls wherever ``W = c e1^2 + kappa zeta^2`` exceeds ``eps/4`` (eps/4 bounds
  what the layer adds to V', it is not a level of V);
* the level bound: ``V' <= -2 min(c, kappa) V + eps/4``, so V ends below ``eps / (8 min(c, kappa))``.

Sliding mode (eqs. 27-30, errata E12-E13; fl-smc and fl-smc-eq share S and the layer):
``S = alpha e1 + e2``, ``V = S^2 / 2``. Outside the layer ``|S| >= eps``, ``V' <= -beta_o |S|``,
so S enters the layer and stays:

* the level bound on V(S): ``eps^2 / 2`` (the layer's edge);
* the bound on the error: in the layer ``d/dt(e1^2 / 2) <= -alpha e1^2 + |e1| eps`` (the paper's
  last inequality of section 6), so ``|e1|`` ends below ``eps / alpha``: ``e1^2 / 2 <= eps^2 / (2 alpha^2)``.

No eps/4 line for sliding mode: eps/4 comes from backstepping's robust term ``eta sat(eta zeta /
eps)``; the sliding-mode analysis has no such term, and its eps is a rate (m/s), so eps/4 would not
even carry the units of its V (m^2/s^2).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from quadlaw.sim import SimResult

from . import definitions as D
from . import runner as R

CASES = ((D.FIG7_MAIN, ("fl-backstepping", "fl-backstepping-c1")), (D.FIG8_MAIN, ("fl-smc", "fl-smc-eq")))


@dataclasses.dataclass(frozen=True)
class Curve:
    """One quantity of a law's analysis on the z channel and the line its analysis gives."""

    name: str  # e.g. "V = (e1^2 + zeta^2) / 2"
    values: np.ndarray  # (n,) at the logged times
    line_name: str  # e.g. "ultimate bound eps / (8 min(c, kappa))"
    line: float
    kind: str  # "level": the curve ends below the line; "rate": V falls while the curve is above it


@dataclasses.dataclass(frozen=True)
class LyapunovSeries:
    """A law's V(t) and what its analysis bounds, on the logged times ``t`` (s)."""

    law: str
    experiment: str
    t: np.ndarray
    V: np.ndarray
    curves: tuple[Curve, ...]  # first the level bound of V, then the second quantity
    what: str  # the gains, for the title
    diverged: bool


def lyapunov_series(data_dir: Path, experiment: str, controller: str) -> LyapunovSeries | None:
    """The series of ``controller`` in ``experiment`` (ideal actuators), or None if not flown."""
    path = R.series_path(data_dir, experiment, controller, "ideal")
    if not path.exists():
        return None
    r = SimResult.load(path)
    ref = r.reference_of(0)
    ok = np.all(np.isfinite(r.state[0, :, [2, 8]]), axis=0)
    t = r.t[ok]
    e1 = r.state[0, ok, 2] - ref[ok, 2, 0]
    e2 = r.state[0, ok, 8] - ref[ok, 2, 1]
    g = R.make_controller(controller, None).gains_table(R.vehicle())
    eps = float(g["position eps"])
    if "position c" in g:
        c, kappa = float(g["position c"]), float(g["position kappa"])
        zeta = e2 + c * e1
        V = 0.5 * (e1**2 + zeta**2)
        curves = (Curve("V = (e1^2 + zeta^2) / 2", V, "ultimate bound eps / (8 min(c, kappa))",
                        eps / (8.0 * min(c, kappa)), "level"),
                  Curve("W = c e1^2 + kappa zeta^2", c * e1**2 + kappa * zeta**2, "eps / 4 (V falls while W is above)",
                        eps / 4.0, "rate"))
        what = f"c = {c:g}, kappa = {kappa:g}, eps = {eps:.3g}"
    else:
        alpha = float(g["position alpha"])
        V = 0.5 * (alpha * e1 + e2) ** 2
        curves = (Curve("V = S^2 / 2", V, "layer edge eps^2 / 2", 0.5 * eps**2, "level"),
                  Curve("e1^2 / 2", 0.5 * e1**2, "error bound eps^2 / (2 alpha^2)", 0.5 * (eps / alpha) ** 2, "level"))
        what = f"alpha = {alpha:g}, eps = {eps:.3g} m/s"
    return LyapunovSeries(controller, experiment, t, V, curves, what, bool(r.diverged[0]))


def _all(data_dir: Path) -> list[LyapunovSeries]:
    return [s for e, cs in CASES for c in cs if (s := lyapunov_series(data_dir, e, c)) is not None]


def draw(data_dir: Path):
    """One column per law: V(t) with its level bound (top), the second quantity of its analysis
    with its line (bottom), log axes, lines dashed."""
    import matplotlib.pyplot as plt

    from quadlaw.report import controller_color

    panels = _all(data_dir)
    if not panels:
        return None
    fig, axes = plt.subplots(2, len(panels), figsize=(3.3 * len(panels), 6.4), squeeze=False, constrained_layout=True)
    for col, s in enumerate(panels):
        color = controller_color(s.law.removesuffix("-c1"))
        for row, cv in enumerate(s.curves):
            ax = axes[row, col]
            ax.semilogy(s.t, np.maximum(cv.values, 1e-12), color=color, lw=0.9, label=cv.name)
            ax.axhline(cv.line, color="k", ls="--" if cv.kind == "level" else ":", lw=0.9,
                       label=f"{cv.line_name} = {cv.line:.3g}")
            ax.set_ylim(max(1e-7, cv.line * 1e-4), None)  # the start from rest (V = 0) would stretch the axis
            ax.set_xlabel("t (s)", fontsize=8)
            ax.tick_params(labelsize=7)
            ax.legend(fontsize=6.5, loc="lower right")
            if row == 0:
                ax.set_title(f"{s.law} on {s.experiment}\n({s.what})" + (" diverged" if s.diverged else ""),
                             fontsize=8)
        axes[0, col].set_ylabel("V on z (level bound dashed)", fontsize=8)
        axes[1, col].set_ylabel("rate line (dotted) or error bound (dashed)", fontsize=7.5)
    fig.suptitle("Lyapunov functions on z under z'' += sin(x) and the bounds of each law's analysis (ideal actuators)",
                 fontsize=10)
    return fig


def _falls_while_above(s: LyapunovSeries, cv: Curve, last: np.ndarray) -> str:
    """Over the last 5 s: the share of logged samples with the curve above its rate line at which
    V falls (dV/dt < 0 by central differences of the 10 ms log)."""
    dV = np.gradient(s.V, s.t)
    above = last & (cv.values > cv.line)
    if not above.any():
        return "never above"
    return f"{np.mean(dV[above] < 0):.0%} of {int(above.sum())} samples"


def section(png: Path | None, out_dir: Path, data_dir: Path) -> list[str]:
    if png is None:
        return []
    from quadlaw.report import markdown_table

    rows = []
    for s in _all(data_dir):
        last = s.t >= s.t[-1] - D.STEADY_WINDOW
        row = {"law": s.law, "experiment": s.experiment}
        for cv in s.curves:
            vmax = float(np.max(cv.values[last])) if last.any() else float("nan")
            if cv.kind == "level":
                row[f"{cv.name}: max over the last 5 s / {cv.line_name}"] = (
                    f"{vmax:.3g} / {cv.line:.3g} ({'within' if vmax <= cv.line else 'above'})")
            else:
                row[f"{cv.name} above {cv.line_name.split(' (')[0]}: V falls at"] = _falls_while_above(s, cv, last)
        rows.append(row)
    return ["## Lyapunov functions V(t)", "",
            ("Each law with the bounds its own analysis gives, on z (e1 = z - z_r). Backstepping: V = (e1^2 + "
             "zeta^2)/2, zeta = e1' + c e1; inside the layer V' <= -c e1^2 - kappa zeta^2 + eps/4 (eq. 21, eta inside "
             "the sat), so eps/4 is a line for the *rate*: V falls wherever W = c e1^2 + kappa zeta^2 is above it "
             "(bottom row, dotted), and V itself ends below eps / (8 min(c, kappa)) (top row, dashed). Sliding mode "
             "(fl-smc and fl-smc-eq, the same S and layer): V = S^2/2, S = alpha e1 + e1'; outside the layer |S| >= "
             "eps, V' <= -beta_o |S|, so V ends below the layer edge eps^2/2 (top, dashed), and inside it |e1| ends "
             "below eps/alpha (bottom: e1^2/2 against eps^2/(2 alpha^2), dashed). eps/4 is not drawn for sliding "
             "mode: it comes from backstepping's robust term eta sat(eta zeta/eps), which sliding mode does not "
             "have (its eps is a rate, m/s). Look at whether each curve settles below its dashed line, and whether "
             "backstepping's W stays below the dotted one once V is small: the disturbance sin(x) keeps feeding "
             "both laws, and the cascade's attitude lag adds to what Delta bounds."), "",
            f"![Lyapunov functions]({png.relative_to(out_dir).as_posix()})", "",
            f"([SVG]({png.with_suffix('.svgz').relative_to(out_dir).as_posix()}))", "", markdown_table(rows), ""]
