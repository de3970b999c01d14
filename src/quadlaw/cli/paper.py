"""``quadlaw paper``: the paper's figures, REPORT.md and report.html (needs ``quadlaw_experiments``)."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from rich.console import Console
from rich.text import Text

from ..progress import Display
from ._common import EXIT_OK, EXIT_USAGE, OUT_EXCHANGED, _error, _prepare_out


# A full run as measured in a fresh clone (README.md says the same; tests/test_cli_viewer.py
# holds the two together).
MEASURED_RUN = ("Measured on an idle 2-core machine: 2 min 48 s and 0.86 GB peak memory with a warm "
                "compile cache (an empty one adds the compiles: 3 min 43 s at load 1); 39.0 MB written.")


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``paper`` to the subcommands ``sub``."""
    p = sub.add_parser("paper", help="reproduce the paper's figures 4-8 (minutes; --quick under a minute)",
                       description="Reproduce the paper's figures 4-8 from scratch: fly every experiment, run "
                                   "the step-size sweep, and write metrics.csv, the figures (PNG, gzipped SVG), REPORT.md "
                                   "(claims, verdicts, numbers) and report.html (interactive) into --out, then "
                                   "print the run's time, peak memory and bytes written. " + MEASURED_RUN
                                   + " Needs the quadlaw_experiments package.")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory (created if needed)")
    p.add_argument("--quick", action="store_true", help="fewer controllers, shorter runs, a coarser sweep")
    p.add_argument("--quiet", "-q", action="store_true", help="print nothing but errors")
    p.set_defaults(func=run, out_kind=OUT_EXCHANGED)


def run(args: argparse.Namespace, console: Console) -> int:
    """``quadlaw paper``: returns the exit code."""
    import importlib

    try:
        paper = importlib.import_module("quadlaw_experiments.paper")
    except ModuleNotFoundError as exc:
        _error(f"cannot import quadlaw_experiments.paper ({exc}); `quadlaw paper` needs the experiments package")
        return EXIT_USAGE
    out = _prepare_out(args)
    t0 = time.perf_counter()
    code = paper.run(out, args.quick, console, progress=Display(quiet=args.quiet))  # run opens it
    console.say(Text(cost_line(time.perf_counter() - t0, out)))
    return int(code) if isinstance(code, int) else EXIT_OK


def peak_rss_bytes() -> tuple[int, int]:
    """(peak resident memory of this process, of its largest child process), bytes (getrusage:
    KiB on Linux, bytes on macOS); (0, 0) where the platform has no getrusage."""
    try:
        import resource
    except ImportError:  # pragma: no cover - Windows
        return 0, 0
    scale = 1 if sys.platform == "darwin" else 1024
    return (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * scale,
            resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * scale)


def cost_line(seconds: float, out: Path) -> str:
    """What the run cost: wall time, peak memory, the bytes of the files under ``out`` (and of
    its ``data/`` and ``report.html``, when there)."""
    own, child = peak_rss_bytes()
    written = sum(f.stat().st_size for f in Path(out).rglob("*") if f.is_file())
    parts = []
    if (Path(out) / "data").is_dir():
        parts.append(f"data/ {sum(f.stat().st_size for f in (Path(out) / 'data').rglob('*') if f.is_file()) / 1e6:.1f} MB")
    if (Path(out) / "report.html").is_file():
        parts.append(f"report.html {(Path(out) / 'report.html').stat().st_size / 1e6:.1f} MB")
    minutes, rest = divmod(seconds, 60.0)
    clock = f"{int(minutes)} min {rest:.0f} s" if minutes else f"{rest:.1f} s"
    worker = f", largest worker process {child / 1e9:.2f} GB" if child > 50e6 else ""  # a compile worker
    return (f"quadlaw paper: {clock}, peak memory {own / 1e9:.2f} GB (this process{worker}), "
            f"{written / 1e6:.1f} MB written" + (f" ({', '.join(parts)})" if parts else ""))
