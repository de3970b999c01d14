"""Study overhead and scaling: a 10 000-run Monte Carlo against the bare simulator.

    python benchmarks/study_bench.py [--runs 10000] [--json] [--skip-dask] [--skip-scaling]

The study: fl-pd on the 5 m step, 10 s flights at 1 kHz (RK4 and control), the plant's mass
and inertia drawn uniformly in [0.7, 1.3] x the believed vehicle, chunks of 1000 runs.
Measured in one process, one after the other (the machine is shared: compare rows of one run):

* bare: ONE ``quadlaw.simulate`` call of the same 10 000 plants and seeds (plants built
  before the clock starts), every core's thread;
* study: ``quadlaw.studies.montecarlo`` end to end (study file to runs.parquet, summary and
  figures) on ``local:2`` (2 processes x 1 numba thread), then ``serial`` (this process,
  every thread), ``local:1`` with 1 thread (the single-worker baseline of the scaling) and
  ``dask-local:2`` (a LocalCluster of 2 single-threaded workers on 127.0.0.1);
* the first chunk of a fresh worker (starting the process, importing quadlaw, loading the
  compiled kernels from the shared on-disk cache ``QUADLAW_CACHE_DIR``) against its later ones.

The bare call runs first so that the compile cache is warm for every worker.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

STUDY = """
name = "bench-mc"
seed = 1
duration = 10.0
dt = 0.001

[vehicle]
preset = "paper"

[controller]
name = "fl-pd"

[reference]
name = "step"
end = [5.0, 0.0, 0.0]

[study]
runs = {runs}
chunk_size = {chunk}

[study.vary]
"plant.mass_factor" = {{ uniform = [0.7, 1.3] }}
"plant.inertia_factor" = {{ uniform = [0.7, 1.3] }}
"""


def bare(study) -> float:
    import quadlaw

    draws = np.arange(study.runs)
    vals = study.draw_values(draws)
    v = study.base.vehicle
    plants = [v.scaled(m, i) for m, i in vals]
    seeds = [study.seed_sequence(d) for d in draws]
    t = time.perf_counter()
    quadlaw.simulate(plants, "fl-pd", study.base.reference, nominal=v, duration=10.0, save_every=0, seed=seeds)
    return time.perf_counter() - t


def run_study(path: Path, out: Path, executor: str, threads: int | None = None) -> dict:
    from quadlaw import studies

    shutil.rmtree(out, ignore_errors=True)
    t = time.perf_counter()
    mc = studies.montecarlo(path, out, executor=executor, threads=threads)
    total = time.perf_counter() - t
    s = mc.stats
    steady = s["chunk_seconds"]
    return {"executor": s["executor"], "seconds": total, "chunks": s["chunks"],
            "simulate_s_summed_over_chunks": s["simulate_seconds"], "engine_s": s.get("seconds"),
            "parquet_merge_s": s.get("finalize_seconds"), "summary_and_figures_s": s.get("report_seconds"),
            "fresh_first_chunk_s": s["fresh_chunk_seconds"],
            "mean_chunk_s": float(np.mean(steady)) if steady else None,
            "success_rate": float(mc.summary["success_rate"].iloc[0])}


def cold(as_json: bool) -> int:
    """Fresh workers that must compile (QUADLAW_CACHE_DIR pointing at an empty directory,
    inherited by the spawned workers) against fresh workers that load the warm cache."""
    from quadlaw import studies

    tmp = Path(tempfile.mkdtemp(prefix="quadlaw-study-cold-"))
    path = tmp / "bench.toml"
    path.write_text(STUDY.format(runs=40, chunk=20).replace("duration = 10.0", "duration = 1.0"))
    warm = run_study(path, tmp / "warm", "local:2")
    old = os.environ.get("QUADLAW_CACHE_DIR")
    os.environ["QUADLAW_CACHE_DIR"] = str(tmp / "empty-cache")
    try:
        c = run_study(path, tmp / "cold", "local:2")
    finally:
        if old is None:
            os.environ.pop("QUADLAW_CACHE_DIR")
        else:
            os.environ["QUADLAW_CACHE_DIR"] = old
    out = {"warm_first_chunk_s": warm["fresh_first_chunk_s"], "warm_total_s": warm["seconds"],
           "cold_first_chunk_s": c["fresh_first_chunk_s"], "cold_total_s": c["seconds"]}
    shutil.rmtree(tmp, ignore_errors=True)
    print(json.dumps(out, indent=1) if as_json else
          f"fresh worker, first 20-run chunk of 1 s flights: warm cache {warm['fresh_first_chunk_s']} s, "
          f"empty cache (compiles) {c['fresh_first_chunk_s']} s; study totals {warm['seconds']:.1f} / {c['seconds']:.1f} s")
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=10_000)
    ap.add_argument("--chunk", type=int, default=1000)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--skip-dask", action="store_true")
    ap.add_argument("--skip-scaling", action="store_true")
    ap.add_argument("--cold", action="store_true",
                    help="only: a 40-run study on local:2 whose workers start with an empty compile cache")
    args = ap.parse_args(argv)
    if args.cold:
        return cold(args.json)

    from quadlaw import studies

    tmp = Path(tempfile.mkdtemp(prefix="quadlaw-study-bench-"))
    path = tmp / "bench.toml"
    path.write_text(STUDY.format(runs=args.runs, chunk=args.chunk))
    study = studies.load_study(path)
    steps = args.runs * 10_000
    out: dict = {"runs": args.runs, "vehicle_steps": steps, "cores": os.cpu_count()}
    # warm the compile cache (a few vehicles), then the bare simulator on the whole batch
    import quadlaw

    quadlaw.simulate(study.base.vehicle, "fl-pd", study.base.reference, duration=0.1, save_every=0)
    out["bare_s"] = bare(study)
    out["bare_Mstep_s"] = steps / out["bare_s"] / 1e6
    rows = [("local:2", None)]
    if not args.skip_scaling:
        rows += [("serial", None), ("local:1", 1)]
    if not args.skip_dask:
        rows += [("dask-local:2", None)]
    out["studies"] = []
    for spec, threads in rows:
        r = run_study(path, tmp / f"out-{spec.replace(':', '-')}", spec, threads)
        r["overhead_vs_bare"] = r["seconds"] / out["bare_s"] - 1.0
        r["Mstep_s"] = steps / r["seconds"] / 1e6
        out["studies"].append(r)
        if not args.json:
            print(f"{spec:14s} {r['executor']:55s} {r['seconds']:7.2f} s  {r['Mstep_s']:5.2f} M steps/s  "
                  f"overhead {100 * r['overhead_vs_bare']:+6.1f} %  fresh worker first chunk "
                  f"{', '.join(f'{x:.2f}' for x in r['fresh_first_chunk_s'])} s, mean chunk {r['mean_chunk_s']:.2f} s",
                  flush=True)
    shutil.rmtree(tmp, ignore_errors=True)
    if args.json:
        print(json.dumps(out, indent=1))
    else:
        print(f"bare simulate (one call, {args.runs} vehicles): {out['bare_s']:.2f} s, {out['bare_Mstep_s']:.2f} M vehicle-steps/s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
