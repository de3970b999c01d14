"""A/B benchmark of two git revisions of this repository, side by side on one machine.

    python benchmarks/ab.py REV_A REV_B [--runs N] [--quick] [--json] [--python PY] [--keep]

Each revision is exported (``git archive``) into a temporary directory and imported from
there: one interpreter that has the dependencies (by default this one; ``--python`` for
another, e.g. a venv made with ``python -m venv V && V/bin/pip install -e .``) runs with
``PYTHONPATH=<export>/src:<export>/.pkgs`` (``.pkgs/quadlaw_experiments`` links to the export's
``experiments``), and the script checks that ``quadlaw.__file__`` lies inside that export
before it times anything. Each revision gets its own compile cache (``QUADLAW_CACHE_DIR``),
warmed by a flight. Then ``benchmarks/bench.py --json`` of each
revision's own tree (REV_B's if REV_A has none) runs once untimed (``--quick``: it fills the
cache with every kernel its rows fly; without it the first timed run compiled 16 of them, 178
against 118 s for a second run), then N times, in the order A B, B A, A B, ...,
so that a drift of the machine's speed hits both alike: each revision runs first in half the
pairs (in A, B, A, B order, B always second, every B run of three ab.py runs on a Zen 3 VM
took 8-15 % longer than the A run before it, and rows whose code was the same in both read
0.67-0.86x). Printed per row: median A, median B, B/A,
and the sense of the row (``hi``: higher is better, e.g. vehicle-steps/s; ``lo``: lower is
better, e.g. ms), and whether B is better or worse by more than 3 %. A row one revision
lacks is shown as missing.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
WIDTH = 80
WARM = (
    "import quadlaw; "
    "quadlaw.simulate(quadlaw.preset('paper'), 'fl-pd', 'hover', duration=0.01, save_every=0); "
    "print(quadlaw.__file__)"
)


def git(*args: str) -> str:
    return subprocess.run(["git", "-C", str(REPO), *args], capture_output=True, text=True, check=True).stdout.strip()


class Revision:
    def __init__(self, label: str, rev: str, root: Path, python: str) -> None:
        self.label, self.rev, self.python = label, rev, python
        self.commit = git("rev-parse", "--verify", f"{rev}^{{commit}}")
        self.subject = git("log", "-1", "--format=%s", self.commit)
        self.tree = root / label
        self.cache = root / f"{label}-cache"
        self.tree.mkdir()
        self.cache.mkdir()
        archive = subprocess.run(["git", "-C", str(REPO), "archive", self.commit], capture_output=True, check=True)
        subprocess.run(["tar", "-x", "-C", str(self.tree)], input=archive.stdout, check=True)
        pkgs = self.tree / ".pkgs"
        pkgs.mkdir()
        if (self.tree / "experiments").is_dir():
            (pkgs / "quadlaw_experiments").symlink_to(self.tree / "experiments")

    @property
    def env(self) -> dict[str, str]:
        env = dict(os.environ, QUADLAW_CACHE_DIR=str(self.cache))
        env["PYTHONPATH"] = os.pathsep.join([str(self.tree / "src"), str(self.tree / ".pkgs")])
        env.pop("NUMBA_DISABLE_JIT", None)
        env["QUADLAW_QUIET"] = "1"  # no compile notices in the runs' output
        return env

    def warm(self) -> str:
        """Fill this revision's compile cache; returns where quadlaw was imported from."""
        out = subprocess.run([self.python, "-c", WARM], env=self.env, capture_output=True, text=True, cwd=self.tree)
        if out.returncode != 0:
            raise SystemExit(f"{self.label} ({self.rev}): the warm-up flight failed:\n{out.stderr}")
        where = out.stdout.strip().splitlines()[-1]
        if not Path(where).resolve().is_relative_to(self.tree.resolve()):
            raise SystemExit(f"{self.label} ({self.rev}) imported quadlaw from {where}, not from {self.tree}")
        return where

    def bench(self, script: Path, quick: bool) -> dict:
        cmd = [self.python, str(script), "--json"] + (["--quick"] if quick else [])
        out = subprocess.run(cmd, env=self.env, capture_output=True, text=True, cwd=self.tree)
        if out.returncode != 0:
            raise SystemExit(f"{self.label} ({self.rev}): bench.py failed:\n{out.stderr[-3000:]}")
        return json.loads(out.stdout.strip().splitlines()[-1])


def source_trees(paths: list[Path]) -> list[Path]:
    """The trees of an A/B of edited copies (``ab_trees.py``, ``ab_rows.py``, ``ab_inprocess.py``),
    resolved: at least two, each with ``src/quadlaw``; a clear exit otherwise."""
    trees = [t.resolve() for t in paths]
    if len(trees) < 2:
        raise SystemExit("trees: give at least two")
    for t in trees:
        if not (t / "src" / "quadlaw").is_dir():
            raise SystemExit(f"trees: {t} has no src/quadlaw")
    return trees


def flatten(d: dict, prefix: str = "") -> dict[str, float]:
    """Numeric leaves of a nested dict as {"a.b": value} (the config block is not numbers)."""
    rows: dict[str, float] = {}
    for k, v in d.items():
        name = f"{prefix}{k}"
        if isinstance(v, dict):
            rows.update(flatten(v, name + "."))
        elif isinstance(v, (int, float)) and not isinstance(v, bool) and name.split(".")[0] != "config":
            rows[name] = float(v)
    return rows


def higher_is_better(name: str) -> bool:
    """Rates (``..._per_s``: vehicle-steps/s) are; everything else is a time (ms, s, ns)."""
    return re.search(r"per_s(?![a-z])", name) is not None


def compare(runs_a: list[dict], runs_b: list[dict]) -> list[dict]:
    fa = [flatten(r) for r in runs_a]
    fb = [flatten(r) for r in runs_b]
    names: list[str] = []
    for f in fa + fb:
        names += [n for n in f if n not in names]
    rows = []
    for n in names:
        va = [f[n] for f in fa if n in f]
        vb = [f[n] for f in fb if n in f]
        ma = statistics.median(va) if va else None
        mb = statistics.median(vb) if vb else None
        ratio = mb / ma if (ma and mb is not None) else None
        hi = higher_is_better(n)
        verdict = ""
        if ratio is not None:
            gain = ratio if hi else 1.0 / ratio if ratio > 0 else float("inf")
            verdict = "better" if gain > 1.03 else "worse" if gain < 1 / 1.03 else "same"
        rows.append({
            "row": n, "median_a": ma, "median_b": mb, "ratio_b_over_a": ratio,
            "sense": "higher is better" if hi else "lower is better", "verdict": verdict,
            "runs_a": va, "runs_b": vb,
        })
    return rows


def _num(v: float | None) -> str:
    if v is None:
        return "missing"
    if v == 0 or 0.01 <= abs(v) < 1e5:
        return f"{v:.4g}"
    return f"{v:.3e}"


NAME = 42  # 42 + 1 + 9 + 1 + 9 + 1 + 6 + 1 + 2 + 1 + 6 = 79 columns


def _short(name: str) -> str:
    """A row name cut in the middle to NAME characters (both ends say what it is)."""
    if len(name) <= NAME:
        return name
    head = (NAME - 1) // 2
    return name[:head] + "~" + name[-(NAME - 1 - head):]


def table(rows: list[dict]) -> str:
    head = f"{'row':{NAME}s} {'median A':>9s} {'median B':>9s} {'B/A':>6s} {'':2s} {'B is':6s}"
    lines = [head, "-" * len(head)]
    for r in rows:
        ratio = "" if r["ratio_b_over_a"] is None else f"{r['ratio_b_over_a']:.3f}"
        sense = "hi" if r["sense"].startswith("higher") else "lo"
        lines.append(
            f"{_short(r['row']):{NAME}s} {_num(r['median_a']):>9s} {_num(r['median_b']):>9s} {ratio:>6s} {sense:2s} {r['verdict']:6s}"
        )
    assert all(len(s.rstrip()) <= WIDTH for s in lines)
    return "\n".join(s.rstrip() for s in lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("rev_a")
    ap.add_argument("rev_b")
    ap.add_argument("--runs", type=int, default=3, help="bench.py runs per revision (alternating)")
    ap.add_argument("--quick", action="store_true", help="pass --quick to bench.py")
    ap.add_argument("--json", action="store_true", help="one JSON object on the last line")
    ap.add_argument("--python", default=sys.executable, help="interpreter with the dependencies (default: this one)")
    ap.add_argument("--keep", action="store_true", help="keep the exports and caches (their path is printed)")
    args = ap.parse_args(argv)

    root = Path(tempfile.mkdtemp(prefix="quadlaw-ab-"))
    try:
        a = Revision("a", args.rev_a, root, args.python)
        b = Revision("b", args.rev_b, root, args.python)
        script_b = b.tree / "benchmarks" / "bench.py"
        if not script_b.exists():
            raise SystemExit(f"{args.rev_b} has no benchmarks/bench.py")
        script_a = a.tree / "benchmarks" / "bench.py"
        if not script_a.exists():
            print(f"A ({args.rev_a}) has no benchmarks/bench.py: it runs B's", file=sys.stderr)
            script_a = script_b
        for r, script in ((a, script_a), (b, script_b)):
            t0 = time.perf_counter()
            where = r.warm()
            # one untimed bench.py --quick run: it compiles every kernel its rows fly (16 beyond the
            # warm-up flight's), which the first timed run would compile otherwise
            r.bench(script, True)
            print(f"{r.label.upper()} = {r.rev} {r.commit[:10]} {r.subject[:50]}", flush=True)
            print(f"    imports {where} (cache warmed by a flight and a bench.py --quick run in "
                  f"{time.perf_counter() - t0:.0f} s)", flush=True)
        runs_a: list[dict] = []
        runs_b: list[dict] = []
        for k in range(args.runs):
            pair = ((a, script_a, runs_a), (b, script_b, runs_b))
            for r, script, acc in (pair if k % 2 == 0 else pair[::-1]):  # A B, B A, A B, ...
                t0 = time.perf_counter()
                acc.append(r.bench(script, args.quick))
                print(f"run {k + 1}/{args.runs} {r.label.upper()}: {time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True)
        rows = compare(runs_a, runs_b)
        print(f"medians of {args.runs} alternating runs of bench.py{' --quick' if args.quick else ''}; "
              "hi/lo: higher/lower is better")
        print(table(rows))
        if args.json:
            print(json.dumps({
                "a": {"rev": a.rev, "commit": a.commit}, "b": {"rev": b.rev, "commit": b.commit},
                "runs": args.runs, "quick": args.quick, "rows": rows,
            }))
    finally:
        if args.keep:
            print(f"kept {root}", file=sys.stderr)
        else:
            shutil.rmtree(root, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
