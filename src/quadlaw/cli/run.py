"""``quadlaw run``: fly a scenario file, or replay one run of a study."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from rich.console import Console
from rich.text import Text

from .._files import atomic_write
from ..progress import Display
from ._common import (
    EXIT_FAILURE, EXIT_OK, OUT_EXCHANGED, _CliError, _nonnegative_int, _positive_float, _prepare_out, _scenario_of,
    _shown, fly_with_progress, plot_trajectory, results_table,
)

if TYPE_CHECKING:
    from ..sim.result import SimResult


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``run`` to the subcommands ``sub``."""
    p = sub.add_parser("run", help="validate and fly a scenario file (or replay one run of a study)",
                       description="Validate and fly a scenario TOML file; write result.npz (the time series; "
                                   "quadlaw.SimResult.load reads it), metrics.csv, trajectory.png and report.html "
                                   "(interactive) into --out, and timeseries.csv with --csv. With "
                                   "--replay DIR RUN_ID, fly one run of the study in DIR alone.")
    p.add_argument("scenario", metavar="SCENARIO.toml", nargs="?", help="the scenario file (see quadlaw.scenario)")
    p.add_argument("--replay", nargs=2, metavar=("DIR", "RUN_ID"), help="replay run RUN_ID of the study in DIR")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory (created if needed)")
    p.add_argument("--seed", type=_nonnegative_int, metavar="N", help="override the scenario's seed")
    p.add_argument("--duration", type=_positive_float, metavar="S", help="override the duration (s)")
    p.add_argument("--csv", action="store_true",
                   help="also write the time series as timeseries.csv (they are in result.npz either way)")
    p.add_argument("--full-precision", action="store_true",
                   help="store every time series in result.npz as float64 (by default the positions and "
                        "the reference positions are bit for bit, the other series float32, packed: about "
                        "a fifth of the bytes; metrics, final states and times are exact either way)")
    p.add_argument("--quiet", "-q", action="store_true", help="print nothing but errors")
    p.set_defaults(func=run, out_kind=OUT_EXCHANGED)


# What result.npz keeps bit for bit by default: the positions and the reference's (state x, y,
# z; reference outputs x, y, z, derivative 0), so trajectory.png's lines redrawn from the file
# are those drawn from the flight.
EXACT_COLUMNS = {"state": (0, 1, 2), "reference": (0, 5, 10)}


def save_result(result: SimResult, path: Path, full_precision: bool) -> Path:
    """``result.npz``: format 2 (float64) with ``--full-precision``, else packed format 4."""
    if full_precision:
        return result.save(path)
    return result.save(path, float32=True, exact=EXACT_COLUMNS, packed=True)


def run(args: argparse.Namespace, console: Console) -> int:
    """``quadlaw run``: returns the exit code."""
    from ..scenario import Scenario

    if args.replay:
        return replay(args, console)
    if args.scenario is None:
        raise _CliError("run needs SCENARIO.toml (or --replay DIR RUN_ID)")
    sc = _scenario_of(args.scenario)
    changes = {k: v for k, v in (("seed", args.seed), ("duration", args.duration)) if v is not None}
    if changes:  # re-validate with the command-line values
        sc = Scenario.from_dict({**sc.config, **changes}, source=sc.source, name=sc.name)
    out = _prepare_out(args)
    for line in sc.describe():
        console.say(Text(line), indent=11)  # under the values
    with Display(quiet=args.quiet) as shown:
        result = fly_with_progress(sc.flight(), shown)
        logged = result.state is not None
        with shown.phase("files", total=(4 + bool(args.csv)) if logged else 2, unit="files") as files:
            def wrote(path: Path) -> Path:
                files.advance(detail=path.name)
                return path

            written = [wrote(save_result(result, out / "result.npz", args.full_precision))]
            if logged and args.csv:
                written.append(wrote(atomic_write(out / "timeseries.csv",
                                                  lambda tmp: result.to_pandas().to_csv(tmp, index=False))))
            written.append(wrote(atomic_write(out / "metrics.csv",
                                              lambda tmp: result.metrics_frame().to_csv(tmp, index=False))))
            if logged:
                from ..report.html import write_html_report

                title = f"{sc.name}: {sc.controller.describe()} on {sc.vehicle.name}"
                written.append(wrote(atomic_write(out / "trajectory.png",
                                                  lambda tmp: plot_trajectory(result, tmp, title))))
                written.append(wrote(write_html_report(
                    out / "report.html", {sc.name: {str(result.config.get("controller", sc.name)): result}},
                    {"Metrics": result.metrics_frame()}, title=title,
                    links={"full-rate series: result.npz (quadlaw.SimResult.load)": "result.npz",
                           "metrics.csv": "metrics.csv"})))

    console.print(results_table([(sc.name, result)]))
    for i, msg in enumerate(result.message):
        if result.status[i] != "ok":
            console.say(Text(f"vehicle {i}: {msg}", style="red"))
    if not logged:
        console.say(Text("save_every = 0: no time series, so no trajectory.png or report.html"))
    console.say(Text("wrote " + ", ".join(str(_shown(args, p)) for p in written)))
    return EXIT_OK


def replay(args: argparse.Namespace, console: Console) -> int:
    """``quadlaw run --replay DIR RUN_ID``: exit 0 if the replay matches the study's row, else 1."""
    import numpy as np

    from ..sim.result import METRIC_NAMES
    from ..studies import replay

    if args.scenario is not None:
        raise _CliError("run --replay DIR RUN_ID takes no SCENARIO.toml")
    directory, run = args.replay
    study, row, result = replay(directory, run)
    out = _prepare_out(args)
    written = [save_result(result, out / "result.npz", args.full_precision)]
    if args.csv:
        written.append(atomic_write(out / "timeseries.csv", lambda tmp: result.to_pandas().to_csv(tmp, index=False)))
    written.append(atomic_write(out / "metrics.csv", lambda tmp: result.metrics_frame().to_csv(tmp, index=False)))
    title = f"{study.name}: replay of {run}"
    written.append(atomic_write(out / "trajectory.png", lambda tmp: plot_trajectory(result, tmp, title)))
    same = str(result.status[0]) == row["status"] and all(
        (np.isnan(row[m]) and result.status[0] != "ok") or float(result.metrics[m][0]) == float(row[m])
        for m in METRIC_NAMES)
    console.say(Text(f"replayed {run} of {directory}: {', '.join(f'{k.text} = {row[k.text]:.6g}' for k in study.keys)}"))
    console.print(results_table([(run, result)]))
    if result.status[0] != "ok":
        console.say(Text(f"{run}: {result.message[0]}", style="red"))
    console.say(Text("metrics and status identical to the study's row" if same else
                       "WARNING: the replay differs from the study's row", style="green" if same else "bold red"))
    console.say(Text("wrote " + ", ".join(str(_shown(args, p)) for p in written)))
    return EXIT_OK if same else EXIT_FAILURE
