"""Interrupted work leaves nothing half-done: ``quadlaw paper --quick --out DIR`` killed by
SIGINT or SIGKILL at seeded moments leaves DIR as the old complete output or the new complete
one, never a mix, and the next start recovers every leftover.

The runs use ``QUADLAW_TEST_PAPER_TINY=1`` (``quadlaw_experiments.paper.TINY_ENV``): --quick
with its first experiment and a 2 x 2 region-of-convergence map, so that eight kills fit the
time budget on a busy two-core machine. Every file is still written and exchanged the same way.
"""

from __future__ import annotations

import hashlib
import os
import random
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from quadlaw._files import MANIFEST, OutputDir, read_manifest

pytestmark = pytest.mark.skipif(os.name != "posix", reason="sends POSIX signals")

SEED = 20261215
KILLS = [signal.SIGINT, signal.SIGKILL] * 4  # 8 moments, each signal 4 times
PARALLEL = 4  # killed runs at once (their start-ups, mostly imports, overlap)


def _env() -> dict[str, str]:
    return dict(os.environ, QUADLAW_TEST_PAPER_TINY="1", QUADLAW_QUIET="1")


def _start(out: Path) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "quadlaw.cli", "paper", "--quick", "--quiet", "--out", str(out)],
                            env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def _siblings(out: Path) -> list[Path]:
    return sorted(p for p in out.parent.iterdir() if p.name.startswith(out.name + "."))


def _contents(out: Path) -> dict[str, str]:
    return {p.relative_to(out).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(out.rglob("*")) if p.is_file()}


def _assert_complete(out: Path) -> dict:
    """DIR holds exactly what its manifest lists, each file with the listed digest."""
    meta = read_manifest(out)
    assert meta is not None, f"{out}: no manifest"
    found = _contents(out)
    assert found.pop(MANIFEST)
    assert found == {k: v["sha256"] for k, v in meta["files"].items()}, "a mix of two outputs"
    assert not [p for p in found if "quadlaw-tmp" in p]
    return meta


def test_killed_paper_leaves_the_old_or_the_new_output(tmp_path):
    base = tmp_path / "first" / "paper"
    base.parent.mkdir()
    proc = _start(base)
    err = proc.communicate(timeout=300)[1]
    assert proc.returncode == 0, err
    old_meta = _assert_complete(base)
    assert _siblings(base) == []
    assert "data" in {Path(f).parts[0] for f in old_meta["files"]} and "REPORT.md" in old_meta["files"]

    # A moment is a point of progress, not of time (the machine's load varies): the run is
    # signalled once its partial directory holds m files; m = n is the manifest written (the
    # exchange under way), m = n + 1 the partial renamed into place (the old one being removed).
    n = len(old_meta["files"]) + 1
    rng = random.Random(SEED)
    moments = [rng.randint(0, n) for _ in range(6)] + [rng.randint(n - 1, n + 1) for _ in range(2)]
    plan = list(zip(KILLS, moments))
    outcomes = []
    for first in range(0, len(plan), PARALLEL):
        batch = []
        for k, (sig, m) in enumerate(plan[first:first + PARALLEL], start=first):
            out = tmp_path / f"kill{k}" / "paper"
            shutil.copytree(base, out)
            batch.append((k, sig, m, out, _start(out)))
        pending = {k for k, *_ in batch}
        seen = dict.fromkeys(pending, False)
        deadline = time.monotonic() + 300
        while pending and time.monotonic() < deadline:
            for k, sig, m, out, proc in batch:
                if k not in pending:
                    continue
                if proc.poll() is not None:
                    pending.discard(k)
                    continue
                partial = [p for p in _siblings(out) if ".partial-" in p.name]
                seen[k] = seen[k] or bool(partial)
                held = sum(len(f) for p in partial for _r, _d, f in os.walk(p))
                if (partial and held >= m) or (seen[k] and not partial and m > n - 1):
                    proc.send_signal(sig)
                    pending.discard(k)
            time.sleep(0.01)
        for k, sig, m, out, proc in batch:
            err = proc.communicate(timeout=300)[1]
            if sig == signal.SIGINT:
                # -SIGINT: the signal came after the command had finished, while the interpreter
                # was shutting down (its handlers are gone by then): no traceback, nothing printed
                assert proc.returncode in (130, 0, -signal.SIGINT), err
                assert "Traceback" not in err, err
                if proc.returncode == 130:  # one line, no traceback
                    assert err.splitlines()[-1:] == ["quadlaw: interrupted"] and "Traceback" not in err, err
            else:
                assert proc.returncode in (-signal.SIGKILL, 0), err
            OutputDir(out, "paper").recover()  # what the next start does first
            assert _siblings(out) == [], f"kill {k}: leftovers after recovery"
            meta = _assert_complete(out)
            outcomes.append((signal.Signals(sig).name, m, proc.returncode, "old" if meta == old_meta else "new"))
    print(f"kill outcomes (signal, files held, exit code, DIR): {outcomes}")
    assert len(outcomes) == len(KILLS)

