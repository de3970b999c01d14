"""Regenerate the paper's results from scratch: ``run(out_dir, quick=False) -> REPORT.md path``.

    python -m quadlaw_experiments.paper OUT_DIR [--quick]

Order: fly every experiment and save its series (``data/``), run the step-size sweep, write
``metrics.csv``, draw each figure from the saved series, evaluate the claims on the metrics
table, write ``REPORT.md``. Every file is written atomically.
"""

from __future__ import annotations

import argparse
import shutil
import time
from pathlib import Path

import pandas as pd

from quadlaw.report import save_figure, write_text_atomic
from quadlaw.report.html import load_results, write_html_report

from . import claims as C
from . import definitions as D
from . import figures as F
from . import epsilon as EPS
from . import roc as ROC
from . import runner as R
from .report import FigureOut, build_report, claims_rows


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


def run(out_dir: Path, quick: bool = False, console=None) -> Path:
    """Regenerate everything into ``out_dir``; returns the path of REPORT.md.

    quick : fewer controllers and cases, shorter runs, a coarser sweep (every file and every
        claim row is still produced). console : a ``rich.console.Console`` for progress, or None.
    """
    t0 = time.perf_counter()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    data_dir = out_dir / "data"
    if data_dir.exists():
        shutil.rmtree(data_dir)  # from scratch: no stale series from an earlier run

    def say(msg: str) -> None:
        if console is not None:
            console.log(msg)

    experiments = D.paper_experiments(quick)
    sweep = D.paper_sweep(quick)
    say(
        f"[bold]{len(experiments)} experiments[/] x {len(D.ACTUATORS)} actuator models ({'quick' if quick else 'full'})"
    )
    rows, prepared = R.run_experiments(experiments, data_dir, progress=say)
    notes = [f"Experiment {p.exp.name} skipped: {p.skipped}." for p in prepared if p.skipped]
    for n in notes:
        say(f"[yellow]{n}")
    say("[bold]step-size sweep[/]")
    rows += R.run_sweep(sweep, data_dir, progress=say)
    eps_rows = [] if quick else EPS.sweep()
    if eps_rows:
        write_text_atomic(data_dir / "epsilon" / "epsilon.csv", pd.DataFrame(eps_rows).to_csv(index=False, na_rep="n/a"))
        write_text_atomic(data_dir / "epsilon" / "experiment.json", '{"name": "epsilon", "group": "epsilon", "plot": "epsilon"}')
        say(f"epsilon sweep: {len(eps_rows)} runs")
    say("[bold]regions of convergence[/]")
    maps = ROC.run_maps(data_dir, quick, progress=say)
    eps_maps = [] if quick else EPS.roc_maps()
    if eps_maps:
        ROC.write_maps(eps_maps, data_dir / "epsilon_roc")
        say("epsilon step maps: " + ", ".join(f"{m.controller} {m.fraction_survived:.0%}" for m in eps_maps))
    table = metrics_frame(rows)
    metrics_path = write_metrics(table, out_dir / "metrics.csv")
    table = read_metrics(metrics_path)  # the claims see exactly what the file says
    say(f"wrote {metrics_path} ({len(table)} rows)")

    figures: list[FigureOut] = []
    for spec in D.FIGURES:
        if spec.group == "sweep":
            names = [sweep.name]
        else:
            names = [p.exp.name for p in prepared if p.exp.group == spec.group and not p.skipped]
        if not names:
            why = (
                "; ".join(p.skipped or "" for p in prepared if p.exp.group == spec.group) or "no experiments"
            )
            figures.append(FigureOut(spec, None, None, why))
            continue
        fig = F.draw(spec, names, data_dir)
        png, svg = save_figure(fig, out_dir / spec.stem)
        figures.append(FigureOut(spec, png, svg))
        say(f"figure {png.name}")

    roc_png, roc_svg = save_figure(ROC.draw(maps), out_dir / "roc_maps")
    say(f"figure {roc_png.name}")
    eps_png = None
    if eps_maps:
        eps_png, _ = save_figure(EPS.draw_maps(eps_maps), out_dir / "epsilon_roc_maps")
        say(f"figure {eps_png.name}")
    ideal = C.evaluate_all(table, "ideal")
    rotors = C.evaluate_all(table, "rotors")
    sens = C.sensitivity(table, "ideal")
    analyses = linear_analyses(
        D.QUICK_CONTROLLERS if quick else D.ALL_CONTROLLERS + D.BASELINE_VARIANTS + ("fl-backstepping-c1",)
    )
    if quick:
        say("[yellow]--quick cannot judge these verdicts (run the full `quadlaw paper`):")
        for k, v in D.QUICK_CANNOT_JUDGE.items():
            say(f"[yellow]  {k}: {v}")
    elapsed = time.perf_counter() - t0
    text = build_report(
        out_dir, table, ideal, rotors, figures, prepared, sweep, quick, elapsed, notes, sens, analyses,
        ROC.section(maps, roc_png, out_dir, roc_svg) + EPS.section(eps_rows, eps_maps, eps_png, out_dir),
    )
    report = write_text_atomic(out_dir / "REPORT.md", text)
    page = write_html_report(out_dir / "report.html", load_results(data_dir),
                             {"Claims": claims_rows(ideal, rotors), "Metrics": table},
                             title="Reproduction of the paper's simulation results", notes=notes)
    say(f"wrote {page}")
    say(f"[bold green]wrote {report}[/] in {elapsed:.1f} s")
    return report


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out_dir", type=Path)
    ap.add_argument("--quick", action="store_true", help="fewer cases and a coarser sweep (CI)")
    args = ap.parse_args(argv)
    from rich.console import Console

    run(args.out_dir, quick=args.quick, console=Console())
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
