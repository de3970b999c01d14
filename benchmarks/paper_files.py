"""Bytes and seconds of what ``quadlaw paper`` writes from its flights, in one process: every
saved series of a paper output's ``data/`` re-saved compact (format 3), packed (format 4) and
packed at two rates as ``quadlaw paper`` saves it now (format 5, ``runner.decimation``), each
set read back whole (format 4 against 5), and ``report.html`` built from the format-4 files with
its signal traces as float32 and as integer steps (the rounding of
``quadlaw.report.html._quantized`` turned off and on) and from the format-5 files. The variants
alternate ``--repeat`` times; medians are printed (the machine may be shared: compare within a
group).

    python benchmarks/paper_files.py OUT/paper/data [--every 1] [--repeat 3]

``data`` must hold every sample (format 4 or earlier, a ``quadlaw paper`` of before the two
rates): a two-rate file has no full-rate columns to save again. ``--every k`` takes every k-th
flight file (fewer seconds, the same ratios roughly).
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import quadlaw
from quadlaw.report import html as H
from quadlaw_experiments import runner as R

EXACT = {"state": (0, 1, 2), "reference": (0, 5, 10)}  # quadlaw_experiments.runner.EXACT_COLUMNS


def _size(paths) -> int:
    return sum(p.stat().st_size for p in paths)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("data", type=Path)
    ap.add_argument("--every", type=int, default=1)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    files = sorted(args.data.rglob("*__*.npz"))[:: args.every]
    out = Path(tempfile.mkdtemp(prefix="quadlaw-paper-files-"))
    flights = [(f, quadlaw.SimResult.load(f)) for f in files]
    two_rate = [f for f, r in flights if r.decimation is not None]
    if two_rate:
        raise SystemExit(f"{two_rate[0]} is stored at two rates (format 5); give a data/ of format 4 or earlier")
    secs: dict[str, list[float]] = {k: [] for k in ("save format 3", "save format 4", "save format 5", "load format 4",
                                                    "load format 5", "html float32", "html steps", "html from format 5")}
    sizes: dict[str, int] = {}
    quantized = H._quantized
    for _ in range(args.repeat):
        for fmt in (3, 4, 5):
            key = f"save format {fmt}"
            target = out / f"format{fmt}"
            written, t0 = [], time.perf_counter()
            for f, r in flights:
                exact = R.exact_columns(f.parent.name, f.stem.split("__")[1]) if fmt == 5 else EXACT
                dec = R.decimation(f.parent.name, f.stem.split("__")[1], bool(r.diverged[0])) if fmt == 5 else None
                written.append(r.save(target / f.parent.name / f.name, float32=True, exact=exact, packed=fmt > 3,
                                      decimate=dec))
            secs[key].append(time.perf_counter() - t0)
            sizes[key] = _size(written)
        for fmt in (4, 5):
            t0 = time.perf_counter()
            for f in sorted((out / f"format{fmt}").rglob("*.npz")):
                quadlaw.SimResult.load(f)
            secs[f"load format {fmt}"].append(time.perf_counter() - t0)
            sizes[f"load format {fmt}"] = sizes[f"save format {fmt}"]
        for key, source, steps in (("html float32", "format4", False), ("html steps", "format4", True),
                                   ("html from format 5", "format5", True)):
            H._quantized = quantized if steps else (lambda y, tol: (H._f32(y), tol))
            try:
                t0 = time.perf_counter()
                page = H.write_html_report(out / f"{key.replace(' ', '_')}.html", H.result_files(out / source))
                secs[key].append(time.perf_counter() - t0)
                sizes[key] = page.stat().st_size
            finally:
                H._quantized = quantized
    print(f"{len(files)} flight files, {args.repeat} alternations")
    print("| output | bytes | seconds (median) |")
    print("|---|---|---|")
    for key, v in secs.items():
        print(f"| {key} | {sizes[key]} | {statistics.median(v):.2f} |")


if __name__ == "__main__":
    main()
