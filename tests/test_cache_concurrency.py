"""Processes that share a compile cache directory: two saves of different signatures never
share a data file, concurrent saves lose no index entry, and an index that names another
signature's code is healed instead of run (``quadlaw._disk_cache``)."""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
import time
from pathlib import Path

import pytest

from quadlaw._disk_cache import CheckedCacheFile

JIT_OFF = os.environ.get("NUMBA_DISABLE_JIT", "0") not in ("", "0")
STAMP = ("stamp", 1)


def _cache_file(path: Path) -> CheckedCacheFile:
    return CheckedCacheFile(str(path), "probe.f-1", STAMP)


def test_two_saves_from_one_stale_index_write_two_data_files(tmp_path, monkeypatch):
    first, second = _cache_file(tmp_path), _cache_file(tmp_path)
    first.save(("int64",), "code for int64")
    # the second process read the index before the first saved (no lock on this platform)
    monkeypatch.setattr(second, "_load_index", lambda: {})
    second.save(("float64",), "code for float64")
    names = sorted(p.name for p in tmp_path.glob("*.nbc"))
    assert len(names) == 2, names  # numba's own numbering writes both to probe.f-1.1.nbc
    fresh = _cache_file(tmp_path)
    assert fresh.load(("float64",)) == "code for float64"  # the index the last save wrote
    assert fresh.load(("int64",)) is None  # its entry lost (compiles again), its code not overwritten
    assert {fresh._load_data(n) for n in names} == {"code for int64", "code for float64"}


def test_a_key_keeps_its_data_file_and_a_taken_name_is_not_reused(tmp_path):
    cf = _cache_file(tmp_path)
    cf.save(("int64",), "one")
    cf.save(("int64",), "two")
    assert len(list(tmp_path.glob("*.nbc"))) == 1 and cf.load(("int64",)) == "two"
    name = cf._load_index()[("int64",)]
    assert cf._data_name_of(("float64",), {("int64",): name}) != name
    # a hash collision: the next free number
    taken = {("x",): cf._data_name_of(("y",), {})}
    assert cf._data_name_of(("y",), taken) != taken[("x",)]


SAVER = r"""
import sys, time
from pathlib import Path
from quadlaw._disk_cache import CheckedCacheFile
path, who, go = Path(sys.argv[1]), sys.argv[2], Path(sys.argv[3])
cf = CheckedCacheFile(str(path), "probe.f-1", ("stamp", 1))
(path / f"ready-{who}").touch()
while not go.exists():
    time.sleep(0.001)
for i in range(60):
    cf.save((who, i), f"{who} {i}")
"""


@pytest.mark.skipif(os.name != "posix", reason="saves are locked with POSIX flock")
def test_concurrent_saves_of_two_processes_lose_no_entry(tmp_path):
    go = tmp_path / "go"
    procs = [subprocess.Popen([sys.executable, "-c", SAVER, str(tmp_path), who, str(go)])
             for who in ("a", "b")]
    while not all((tmp_path / f"ready-{who}").exists() for who in ("a", "b")):
        assert all(p.poll() is None for p in procs), "a saver stopped before the start"
        time.sleep(0.005)
    go.touch()  # both start saving at once
    assert [p.wait(timeout=120) for p in procs] == [0, 0]
    cf = _cache_file(tmp_path)
    index = cf._load_index()
    assert len(index) == 120
    for who in ("a", "b"):
        for i in range(60):
            assert cf.load((who, i)) == f"{who} {i}"


MODULE = """
from quadlaw._jit import njit

@njit
def twice(x):
    return x * 2
"""

CALLER = r"""
import sys
sys.path.insert(0, sys.argv[1])
import probe_twice
print(repr(probe_twice.twice(3)), repr(probe_twice.twice(1.5)), sum(probe_twice.twice.stats.cache_hits.values()))
"""


@pytest.mark.skipif(JIT_OFF, reason="nothing is compiled with NUMBA_DISABLE_JIT=1")
def test_an_index_naming_another_signatures_code_is_healed_not_run(tmp_path):
    (tmp_path / "probe_twice.py").write_text(MODULE)
    env = {k: v for k, v in os.environ.items() if k != "QUADLAW_QUIET"}
    env["QUADLAW_CACHE_DIR"] = str(tmp_path / "cache")

    def run() -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, "-c", CALLER, str(tmp_path)], env=env, capture_output=True,
                              text=True, timeout=120)

    first = run()
    assert first.returncode == 0 and first.stdout.split() == ["6", "3.0", "0"], first.stderr
    (index,) = (tmp_path / "cache").rglob("probe_twice.twice-*.nbi")
    with open(index, "rb") as f:
        version = pickle.load(f)
        stamp, overloads = pickle.loads(f.read())
    assert len(overloads) == 2
    (k1, n1), (k2, n2) = overloads.items()
    with open(index, "wb") as f:  # each signature's entry names the other's code
        pickle.dump(version, f, protocol=-1)
        f.write(pickle.dumps((stamp, {k1: n2, k2: n1}), protocol=-1))
    healed = run()
    assert healed.returncode == 0, healed.stderr
    assert healed.stdout.split()[:2] == ["6", "3.0"]
    lines = [line for line in healed.stderr.splitlines() if line.strip()]
    assert lines and "filed under" in lines[0] and "compiling again" in lines[0], healed.stderr
    after = run()  # compiled again and saved: loaded silently
    assert after.stdout.split() == ["6", "3.0", "2"] and after.stderr.strip() == "", after.stderr
