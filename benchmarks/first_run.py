"""What the first run costs: each measure in a fresh process, first with an empty compile
cache, then again with the cache that run left (warm), back to back; the compile overhead is
empty - warm.

(a) the first plain flight: ``import quadlaw`` to the result of
    ``simulate(preset('paper'), 'fl-pd', 'hover', duration=0.01, save_every=0)``;
(b) the whole ``quadlaw paper --out DIR`` (minutes; ``--quick`` runs ``quadlaw paper --quick``,
    ``--skip-paper`` leaves it out).

    python benchmarks/first_run.py [--quick] [--skip-paper] [--up-front] [--repeats N] [--json]

With ``--repeats N`` each pair (empty, warm) is measured N times, alternating, and medians
are printed. Wall times of the whole process (interpreter start included).

A whole ``quadlaw paper`` runs for minutes, and on a shared machine its warm run alone varies
by tens of seconds from run to run: more than the compile overhead. So its row also gives the
time up to its first flown batch (the first ``quadlaw.simulate`` of its experiments returns), which
comes after the up-front compile and before the long part: empty - warm of that is the
compile overhead without the noise of the rest (the compiles that happen later, in the run,
are not in it: about half a second of batch functions the report calls). ``--up-front``
stops the paper there: seconds per run, not minutes, so that ``--repeats`` can alternate
enough pairs for a median.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

FLIGHT = (
    "import quadlaw; "
    "quadlaw.simulate(quadlaw.preset('paper'), 'fl-pd', 'hover', duration=0.01, save_every=0)"
)


MARK = "quadlaw-first-run: first flown batch"
# quadlaw paper, with a line on stderr when its first flown batch returns (its experiments fly
# through quadlaw.simulate; the up-front compile's probes do not)
PAPER = (
    "import sys, quadlaw; plain = quadlaw.simulate\n"
    "def first(*args, **kwargs):\n"
    "    out = plain(*args, **kwargs)\n"
    "    quadlaw.simulate = plain\n"
    f"    print({MARK!r}, file=sys.stderr, flush=True)\n"
    "    return out\n"
    "quadlaw.simulate = first\n"
    "from quadlaw.cli import main\n"
    "sys.exit(main(sys.argv[1:]))\n"
)


def _timed(cmd: list[str], cache: str, log: list[str] | None = None, stop: bool = False) -> tuple[float, float | None]:
    """(wall seconds of cmd, seconds until its first stderr line that starts with MARK, or
    None), with QUADLAW_CACHE_DIR=cache; ``stop``: end cmd at that line (then both are the
    time to it)."""
    env = dict(os.environ, QUADLAW_CACHE_DIR=cache)
    marked = None
    lines: list[str] = []
    with tempfile.TemporaryFile("w+") as stdout:
        t0 = time.perf_counter()
        proc = subprocess.Popen(cmd, env=env, stdout=stdout, stderr=subprocess.PIPE, text=True)
        for line in proc.stderr:
            if marked is None and line.startswith(MARK):
                marked = time.perf_counter() - t0
            lines.append(line.rstrip("\n"))
            if stop and marked is not None:
                break
        if stop and marked is not None:
            proc.kill()
        proc.wait()
        dt = marked if stop and marked is not None else time.perf_counter() - t0
        if proc.returncode != 0 and not (stop and marked is not None):
            stdout.seek(0)
            sys.stderr.write(stdout.read() + "\n".join(lines))
            raise SystemExit(f"failed ({proc.returncode}): {' '.join(cmd)}")
    if log is not None:
        log.extend(line for line in lines if line.startswith("quadlaw: compil") or line.startswith("compil"))
    return dt, marked


def measure(cmd: list[str], repeats: int, show_log: bool = False, stop: bool = False) -> dict:
    """Median wall time of cmd with an empty cache and right after with the cache it left."""
    empty, warm, empty_mark, warm_mark = [], [], [], []
    for _ in range(repeats):
        cache = tempfile.mkdtemp(prefix="quadlaw-first-run-")
        try:
            log: list[str] = []
            first = _timed(cmd, cache, log, stop)  # empty cache
            again = _timed(cmd, cache, stop=stop)  # the cache the first run left
            empty.append(first[0])
            warm.append(again[0])
            if first[1] is not None and again[1] is not None:
                empty_mark.append(first[1])
                warm_mark.append(again[1])
            if show_log:
                for line in log:
                    print("   ", line)
        finally:
            shutil.rmtree(cache, ignore_errors=True)
    e, w = statistics.median(empty), statistics.median(warm)
    out = {"empty_cache_s": e, "warm_cache_s": w, "compile_overhead_s": e - w, "runs": repeats}
    if empty_mark:
        em, wm = statistics.median(empty_mark), statistics.median(warm_mark)
        out.update(to_first_batch_empty_s=em, to_first_batch_warm_s=wm, up_front_overhead_s=em - wm)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="`quadlaw paper --quick` instead of the full run")
    ap.add_argument("--skip-paper", action="store_true", help="only the first plain flight")
    ap.add_argument("--repeats", type=int, default=1, help="pairs (empty, warm) per measure; medians")
    ap.add_argument("--log", action="store_true", help="show the 'quadlaw: compiling' lines of each empty run")
    ap.add_argument("--json", action="store_true", help="one JSON object on the last line")
    ap.add_argument("--up-front", action="store_true",
                    help="stop the paper at its first flown batch: its up-front compile only, in seconds, not minutes")
    args = ap.parse_args(argv)

    results = {}
    rows = [("first plain flight (fl-pd, hover, 0.01 s)", [sys.executable, "-c", FLIGHT])]
    out_dir = tempfile.mkdtemp(prefix="quadlaw-first-run-out-")
    if not args.skip_paper:
        cmd = [sys.executable, "-c", PAPER, "paper", "--out", out_dir] + (["--quick"] if args.quick else [])
        rows.append((f"quadlaw paper{' --quick' if args.quick else ''}", cmd))
    try:
        for label, cmd in rows:
            up_front = args.up_front and "paper" in label
            r = measure(cmd, args.repeats, args.log, stop=up_front)
            results[label] = r
            if not up_front:
                print(
                    f"{label:44s} empty {r['empty_cache_s']:6.1f} s  warm {r['warm_cache_s']:6.1f} s"
                    f"  compile overhead {r['compile_overhead_s']:5.1f} s",
                    flush=True,
                )
            if "up_front_overhead_s" in r:
                print(
                    f"{label + ', to its first flown batch' if up_front else '  up to its first flown batch':44s} empty {r['to_first_batch_empty_s']:6.1f} s  warm "
                    f"{r['to_first_batch_warm_s']:6.1f} s  compile overhead {r['up_front_overhead_s']:5.1f} s",
                    flush=True,
                )
    finally:
        shutil.rmtree(out_dir, ignore_errors=True)
    if args.json:
        print(json.dumps(results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
