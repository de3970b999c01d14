"""Regenerate the paper's results from scratch: ``run(out_dir, quick=False) -> REPORT.md path``.

    python -m quadlaw_experiments.paper OUT_DIR [--quick]

Order: fly every experiment and save its series (``data/``), run the step-size sweep, write
``metrics.csv``, draw each figure from the saved series, evaluate the claims on the metrics
table, write ``REPORT.md``. Every file is written atomically, and ``quadlaw paper`` (like
``main`` here) gives :func:`run` a fresh directory that replaces OUT_DIR whole once complete
(:class:`quadlaw.report.files.OutputDir`), so an interrupted run leaves the previous output as it was.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import textwrap
import time
from pathlib import Path

import pandas as pd
from rich.text import Text

from quadlaw.progress import Display
from quadlaw.report import save_figure, write_text_atomic
from quadlaw.report.html import result_files, write_html_report

from . import claims as C
from . import definitions as D
from . import figures as F
from . import epsilon as EPS
from . import lyapunov as LY
from . import referee as REF
from . import roc as ROC
from . import runner as R
from .report import FigureOut, build_report, claims_rows


TINY_ENV = "QUADLAW_TEST_PAPER_TINY"
"""Test-only: with ``--quick``, fly the first experiment only, a 2 x 2 step map and the hover
analysis of one controller (every file is still written; most figures and claims then say
why they are missing). The interruption test kills eight such runs in its time budget."""


def metrics_frame(rows) -> pd.DataFrame:
    return pd.DataFrame(rows, columns=list(R.COLUMNS))


def write_metrics(table: pd.DataFrame, path: Path) -> Path:
    return write_text_atomic(path, table.to_csv(index=False, na_rep="n/a", float_format="%.6g"))


def read_metrics(path: Path) -> pd.DataFrame:
    """metrics.csv back as a DataFrame (``n/a`` -> NaN)."""
    return pd.read_csv(path, na_values=["n/a"], keep_default_na=False)


def linear_analyses(labels):
    """hover_analysis of each controller (and of the baseline's variants)."""
    from quadlaw.control.linear import hover_analysis

    p = R.vehicle()
    return [hover_analysis(R.make_controller(c, None), p, c) for c in labels]


def judge(table: pd.DataFrame, maps, mode_maps, eps_rows, eps_maps, mc) -> tuple[list, list, dict]:
    """(ideal, rotors, sensitivity): every claim's result, the table's claims with their
    "flips if" line, then C8 (regions), E1 and E2 (eps; ideal only); each ideal verdict under the
    Monte Carlo rule (:func:`claims.with_monte_carlo`) where the claim has a Monte Carlo row."""
    ideal = C.evaluate_all(table, "ideal")
    rotors = C.evaluate_all(table, "rotors")
    sens = C.sensitivity(table, "ideal")
    ideal = [dataclasses.replace(r, flips_if=C.flips_if(fn, r, table, "ideal", sens[r.claim]))
             for fn, r in zip(C.CLAIMS, ideal)]
    c8, sens["C8"] = ROC.region_claim(maps, mode_maps)
    c8 = dataclasses.replace(c8, flips_if=ROC.region_flips(maps, mode_maps, c8, sens["C8"]))
    extra = [c8, *EPS.eps_claims(eps_rows, eps_maps)]
    ideal += extra
    ideal = [C.with_monte_carlo(r, *REF.mc_reading_of(mc.get(r.claim), r.verdict)) if r.claim in mc else r
             for r in ideal]
    rotors += [C.ClaimResult(r.claim, r.paper, r.rule, C.NOT_FLOWN, {}, "not flown") for r in extra]
    return ideal, rotors, sens


def run(out_dir: Path, quick: bool = False, console=None, progress: Display | None = None) -> Path:
    """Regenerate everything into ``out_dir`` (new or empty: nothing is deleted first, so
    files of an earlier run would stay beside the new ones); returns the path of REPORT.md.

    quick : fewer controllers and cases, shorter runs, a coarser sweep (every file and every
        claim row is still produced). console : a ``rich.console.Console`` for the closing
        lines (what was written, what --quick cannot judge), or None. progress : a
        :class:`quadlaw.progress.Display` that shows the phases, or None (nothing shown).
    """
    t0 = time.perf_counter()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    data_dir = out_dir / "data"
    shown = progress if progress is not None else Display(quiet=True)

    def say(text: str, style: str = "") -> None:  # word-wrapped, continued under the text
        if console is not None:
            indent = " " * (len(text) - len(text.lstrip()) + 4)
            width = min(console.width, 80)
            lines = textwrap.wrap(text, width, subsequent_indent=indent, break_on_hyphens=False)
            console.print(Text("\n".join(lines), style=style), soft_wrap=True)

    experiments = D.paper_experiments(quick)
    tiny = quick and bool(os.environ.get(TINY_ENV))
    if tiny:
        experiments = experiments[:1]
    sweep = D.paper_sweep(quick)
    with shown:
        shown.note(f"{len(experiments)} experiments x {len(D.ACTUATORS)} actuator models "
                   f"({'quick' if quick else 'full'})")
        with shown.phase("experiments", unit="flights") as ph:
            rows, prepared = R.run_experiments(experiments, data_dir, progress=ph)
        write_text_atomic(data_dir / "README.md", R.data_readme())
        notes = [f"Experiment {p.exp.name} skipped: {p.skipped}." for p in prepared if p.skipped]
        for n in notes:
            shown.note(n, "yellow")
        with shown.phase("step-size sweep", unit="sweeps") as ph:
            rows += R.run_sweep(sweep, data_dir, progress=ph)
        eps_rows = []
        if not quick:
            with shown.phase("epsilon sweep", unit="runs") as ph:
                eps_rows = EPS.sweep(progress=ph)
            write_text_atomic(data_dir / "epsilon" / "epsilon.csv",
                              pd.DataFrame(eps_rows).to_csv(index=False, na_rep="n/a"))
            write_text_atomic(data_dir / "epsilon" / "experiment.json",
                              '{"name": "epsilon", "group": "epsilon", "plot": "epsilon"}')
        with shown.phase("convergence regions", unit="controllers") as ph:
            maps = ROC.run_maps(data_dir, quick, progress=ph, tiny=tiny)
        eps_maps, mode_maps, abl_maps = [], [], []
        if not quick:
            with shown.phase("mode and ablation maps", unit="maps") as ph:
                mode_maps, abl_maps = ROC.run_extra_maps(data_dir, progress=ph)
            with shown.phase("epsilon step maps", unit="maps") as ph:
                eps_maps = EPS.roc_maps()
                ROC.write_maps(eps_maps, data_dir / "epsilon_roc")
                ph.advance(detail=", ".join(f"{m.controller} {m.fraction_survived:.0%}" for m in eps_maps))
        rate_rows, noise_rows, mc, draws = [], [], {}, []
        if not tiny:
            with shown.phase("control rate and noise", unit="runs") as ph:
                rate_rows = REF.rate_sweep(quick, progress=ph)
                noise_rows = REF.noise_sweep(quick)
                for name, rws in (("rate", rate_rows), ("noise", noise_rows)):
                    write_text_atomic(data_dir / "referee" / f"{name}.csv",
                                      pd.DataFrame(rws).to_csv(index=False, na_rep="n/a"))
                write_text_atomic(data_dir / "referee" / "experiment.json",
                                  '{"name": "referee", "group": "referee", "plot": "referee"}')
            with shown.phase("Monte Carlo", unit="parts") as ph:
                mc, draws = REF.monte_carlo(quick, progress=ph, eps=bool(eps_rows))
        table = metrics_frame(rows)
        metrics_path = write_metrics(table, out_dir / "metrics.csv")
        table = read_metrics(metrics_path)  # the claims see exactly what the file says

        figures: list[FigureOut] = []
        with shown.phase("figures", total=len(D.FIGURES) + 2 + bool(eps_maps) + 2 * bool(mode_maps),
                         unit="figures") as ph:
            for spec in D.FIGURES:
                if spec.group == "sweep":
                    names = [sweep.name]
                else:
                    names = [p.exp.name for p in prepared if p.exp.group == spec.group and not p.skipped]
                if not names:
                    skipped = [p.skipped or "" for p in prepared if p.exp.group == spec.group]
                    why = "; ".join(skipped) or "no experiments"
                    figures.append(FigureOut(spec, None, None, why))
                    ph.advance()
                    continue
                fig = F.draw(spec, names, data_dir)
                png, svg = save_figure(fig, out_dir / spec.stem, svgz=True)
                figures.append(FigureOut(spec, png, svg))
                ph.advance(detail=png.name)
            roc_png, roc_svg = save_figure(ROC.draw(maps), out_dir / "roc_maps", svgz=True)
            ph.advance(detail=roc_png.name)
            eps_png = None
            if eps_maps:
                eps_png, _ = save_figure(EPS.draw_maps(eps_maps), out_dir / "epsilon_roc_maps", svgz=True)
                ph.advance(detail=eps_png.name)
            extra_pngs = {}
            if mode_maps:
                extra_pngs["modes"], _ = save_figure(ROC.draw_modes(mode_maps), out_dir / "roc_modes", svgz=True)
                extra_pngs["ablations"], _ = save_figure(ROC.draw_ablations(abl_maps), out_dir / "roc_ablations", svgz=True)
                ph.advance(detail=extra_pngs["modes"].name)
                ph.advance(detail=extra_pngs["ablations"].name)
            v_fig = LY.draw(data_dir)
            v_png = save_figure(v_fig, out_dir / "lyapunov_V", svgz=True)[0] if v_fig is not None else None
            ph.advance(detail="lyapunov_V.png")
        with shown.phase("reports", total=2, unit="files") as ph:
            ideal, rotors, sens = judge(table, maps, mode_maps, eps_rows, eps_maps, mc)
            one = {} if tiny else REF.one_factor([a.claim for a in ideal if a.nominal and a.nominal != a.verdict],
                                                 {a.claim: a.nominal for a in ideal}, quick)
            ideal = [dataclasses.replace(a, notes=(*a.notes, REF.one_factor_note(one[a.claim]),
                                                   *([REF.integral_note().strip()] if a.claim in ("C1", "C4") else [])))
                     if a.claim in one else a for a in ideal]
            full = D.ALL_CONTROLLERS + D.BASELINE_VARIANTS + ("fl-backstepping-c1",)
            analyses = linear_analyses(D.QUICK_CONTROLLERS[:1] if tiny else D.QUICK_CONTROLLERS if quick else full)
            elapsed = time.perf_counter() - t0
            text = build_report(
                out_dir, table, ideal, rotors, figures, prepared, sweep, quick, elapsed, notes, sens,
                analyses,
                ROC.section(maps, roc_png, out_dir, roc_svg) + ROC.extra_section(mode_maps, abl_maps, extra_pngs, out_dir)
                + EPS.section(eps_rows, eps_maps, eps_png, out_dir) + LY.section(v_png, out_dir, data_dir)
                + REF.section(rate_rows, noise_rows, mc, draws, {a.claim: a.nominal or a.verdict for a in ideal}, quick,
                              one),
            )
            report = write_text_atomic(out_dir / "REPORT.md", text)
            ph.advance(detail=report.name)
            page = write_html_report(out_dir / "report.html", result_files(data_dir).ordered([e.name for e in experiments]),
                                     {"Claims": claims_rows(ideal, rotors, sens=sens), "Metrics": table},
                                     title="Reproduction of the paper's simulation results", notes=notes,
                                     links={"REPORT.md: claims, the rule of each verdict, the numbers": "REPORT.md",
                                            "metrics.csv": "metrics.csv",
                                            "data/: every flight, what the figures read every 10 ms, "
                                            "the rest every 100 ms (data/README.md)": "data/"})
            ph.advance(detail=page.name)
    if quick:
        say("--quick cannot judge these verdicts (run the full `quadlaw paper`):", "yellow")
        for k, v in D.QUICK_CANNOT_JUDGE.items():
            say(f"  {k}: {v}", "yellow")
    # the paper's figures, the region maps, and the epsilon, mode, ablation and V(t) figures drawn
    n_figures = (sum(f.png is not None for f in figures) + 1 + (eps_png is not None) + len(extra_pngs)
                 + (v_png is not None))
    say(f"wrote {metrics_path.name} ({len(table)} rows), {n_figures} figures, {page.name}")
    say(f"wrote {report.name} in {time.perf_counter() - t0:.1f} s", "bold green")
    return report


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out_dir", type=Path)
    ap.add_argument("--quick", action="store_true", help="fewer cases and a coarser sweep (CI)")
    args = ap.parse_args(argv)
    from rich.console import Console

    from quadlaw.report.files import OutputDir

    with OutputDir(args.out_dir, "paper").building() as work:
        run(work, quick=args.quick, console=Console(), progress=Display())
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
