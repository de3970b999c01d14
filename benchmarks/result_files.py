"""Size and speed of result files: ``SimResult.save`` plain (format 2) against compact (format 3:
float32 with the paper's exact columns, ``quadlaw_experiments.runner.EXACT_COLUMNS``) and packed
(format 4: the same numbers by byte planes, differenced), on the paper's kind of flight (20 s at
1 kHz, logged every 10 ms), ideal and rotor actuators.

Sizes in bytes; save and load times are medians of ``--repeat`` runs alternating the two in
this process (the machine may be shared: compare within a row).

    python benchmarks/result_files.py [--repeat 7]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import quadlaw

EXACT = {"state": (0, 1, 2), "reference": (0, 5, 10)}  # as quadlaw_experiments.runner.EXACT_COLUMNS


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args()
    out = Path(tempfile.mkdtemp(prefix="quadlaw-result-files-"))
    print("| flight | plain bytes | compact bytes | packed bytes | ratios to plain | save plain / compact / packed (ms) "
          "| load plain / compact / packed (ms) |")
    print("|---|---|---|---|---|---|---|")
    for reference in ("circle", "step"):
        for actuators in ("ideal", "rotors"):
            r = quadlaw.simulate(quadlaw.preset("paper"), "fl-pd", reference, duration=20.0, save_every=10,
                                 actuators=actuators)
            times: dict[str, list[float]] = {k: [] for k in ("sp", "sc", "sk", "lp", "lc", "lk")}
            for _ in range(args.repeat):
                t0 = time.perf_counter()
                plain = r.save(out / "plain.npz")
                t1 = time.perf_counter()
                small = r.save(out / "compact.npz", float32=True, exact=EXACT)
                t2 = time.perf_counter()
                packed = r.save(out / "packed.npz", float32=True, exact=EXACT, packed=True)
                t3 = time.perf_counter()
                quadlaw.SimResult.load(plain)
                t4 = time.perf_counter()
                quadlaw.SimResult.load(small)
                t5 = time.perf_counter()
                quadlaw.SimResult.load(packed)
                t6 = time.perf_counter()
                for k, v in zip(times, (t1 - t0, t2 - t1, t3 - t2, t4 - t3, t5 - t4, t6 - t5)):
                    times[k].append(v * 1e3)
            m = {k: statistics.median(v) for k, v in times.items()}
            a, b, c = plain.stat().st_size, small.stat().st_size, packed.stat().st_size
            print(f"| {reference}, {actuators} | {a} | {b} | {c} | {b / a:.2f} / {c / a:.2f} | "
                  f"{m['sp']:.1f} / {m['sc']:.1f} / {m['sk']:.1f} | {m['lp']:.1f} / {m['lc']:.1f} / {m['lk']:.1f} |")


if __name__ == "__main__":
    main()
