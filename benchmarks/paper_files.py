"""Bytes and seconds of what ``quadlaw paper`` writes from its flights, in one process: every
saved series of a paper output's ``data/`` re-saved compact (format 3) and packed (format 4),
and ``report.html`` built from them with its signal traces as float32 and as integer steps
(the rounding of ``quadlaw.report.html._quantized`` turned off and on). The two variants of
each alternate ``--repeat`` times; medians are printed (the machine may be shared: compare
within a row).

    python benchmarks/paper_files.py OUT/paper/data [--every 1] [--repeat 3]

``--every k`` takes every k-th flight file (fewer seconds, the same ratios roughly).
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import quadlaw
from quadlaw.report import html as H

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
    secs: dict[str, list[float]] = {"format 3": [], "format 4": [], "html float32": [], "html steps": []}
    sizes: dict[str, int] = {}
    quantized = H._quantized
    for _ in range(args.repeat):
        for packed in (False, True):
            key = "format 4" if packed else "format 3"
            target = out / key.replace(" ", "")
            written, t0 = [], time.perf_counter()
            for f in files:
                r = quadlaw.SimResult.load(f)
                written.append(r.save(target / f.parent.name / f.name, float32=True, exact=EXACT, packed=packed))
            secs[key].append(time.perf_counter() - t0)  # (the loads are the same in both)
            sizes[key] = _size(written)
        for steps in (False, True):
            key = "html steps" if steps else "html float32"
            H._quantized = quantized if steps else (lambda y, tol: (H._f32(y), tol))
            try:
                t0 = time.perf_counter()
                page = H.write_html_report(out / f"{key.replace(' ', '_')}.html", H.result_files(out / "format4"))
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
