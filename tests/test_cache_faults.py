"""The disk cache survives its faults: a damaged entry is removed and compiled again (one
warning line, the same bits), a full disk turns the disk cache off (one line), and a cache
directory of another user's, or one others may write to, is not used. Each fault in its own
process, as a fresh process meets it."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

JIT_OFF = os.environ.get("NUMBA_DISABLE_JIT", "0") not in ("", "0")
pytestmark = pytest.mark.skipif(JIT_OFF, reason="nothing is compiled with NUMBA_DISABLE_JIT=1")

MODULE = '''
import numpy as np
from quadlaw._jit import njit

@njit
def wave(x):
    return np.sin(2.0 * x) * 1.1 + np.cos(x) ** 3
'''

# prints the result's bits and the number of signatures loaded from the disk cache
CHILD = r"""
import sys
sys.path.insert(0, sys.argv[1])
import numpy as np
import probe_module
x = probe_module.wave(np.linspace(0.0, 3.0, 7))
print(x.tobytes().hex(), sum(probe_module.wave.stats.cache_hits.values()))
"""

FULL_DISK = r"""
import contextlib
import numba.core.caching as caching

@contextlib.contextmanager
def full(self, path):  # every cache write meets the kernel's ENOSPC (Linux's /dev/full)
    with open("/dev/full", "wb") as f:
        yield f
        f.flush()

caching.IndexDataCacheFile._open_for_write = full
""" + CHILD


def _run(tmp_path: Path, cache: Path, code: str = CHILD) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "QUADLAW_QUIET"}
    env["QUADLAW_CACHE_DIR"] = str(cache)
    return subprocess.run([sys.executable, "-c", code, str(tmp_path)], env=env, capture_output=True, text=True,
                          timeout=120)


def _warnings(p: subprocess.CompletedProcess) -> list[str]:
    assert p.returncode == 0, p.stderr
    return [line for line in p.stderr.splitlines() if line.strip()]


@pytest.fixture(scope="module")
def warmed(tmp_path_factory):
    """One directory whose cache holds the probe's one entry, as two fresh processes left it
    (the first compiles and writes it, the second loads it), the entry's bytes and the bits."""
    tmp_path = tmp_path_factory.mktemp("warm")
    (tmp_path / "probe_module.py").write_text(MODULE)
    cache = tmp_path / "cache"
    first = _run(tmp_path, cache)
    assert _warnings(first) == []
    bits, hits = first.stdout.split()
    assert hits == "0"
    assert _run(tmp_path, cache).stdout.split() == [bits, "1"]  # the next process loads it
    entry = {p: p.read_bytes() for p in cache.rglob("*") if p.is_file()}
    return tmp_path, cache, entry, bits


@pytest.fixture
def warm(warmed):
    """The warmed cache put back byte for byte (a test before may have damaged and healed it:
    numba's index keys on the probe's path, so the directory itself is reused), its index and
    data files, and the bits the first process computed."""
    tmp_path, cache, entry, bits = warmed
    for p in [p for p in cache.rglob("*") if p.is_file()]:
        p.unlink()
    for p, content in entry.items():
        p.write_bytes(content)
    (index,) = cache.rglob("probe_module.wave-*.nbi")
    (data,) = cache.rglob("probe_module.wave-*.nbc")
    return tmp_path, cache, index, data, bits


@pytest.mark.parametrize("damage", ["truncated data", "garbage data", "emptied data",
                                    "truncated index", "garbage index", "emptied index"])
def test_a_damaged_entry_is_removed_and_compiled_again_with_one_line(warm, damage):
    tmp_path, cache, index, data, bits = warm
    how, which = damage.split()
    path = index if which == "index" else data
    content = path.read_bytes()
    path.write_bytes({"truncated": content[: len(content) // 3], "garbage": b"\x80\x05garbage" * 7,
                      "emptied": b""}[how])
    healed = _run(tmp_path, cache)
    lines = _warnings(healed)
    assert len(lines) == 1, healed.stderr
    assert "damaged compile cache file" in lines[0] and path.name in lines[0] and "compiling again" in lines[0]
    assert healed.stdout.split() == [bits, "0"]  # compiled again: the same bits
    after = _run(tmp_path, cache)  # the fresh entry is loaded, silently
    assert _warnings(after) == [] and after.stdout.split() == [bits, "1"]


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs Linux's /dev/full")
def test_a_full_disk_turns_the_disk_cache_off_with_one_line(tmp_path, warmed):
    (tmp_path / "probe_module.py").write_text(MODULE)
    reference = warmed[3]  # the bits a process with a working cache computed
    full = _run(tmp_path, tmp_path / "cache", FULL_DISK)
    lines = _warnings(full)
    assert len(lines) == 1 and "No space left on device" in lines[0] and "not cached on disk" in lines[0], full.stderr
    assert full.stdout.split() == [reference, "0"]
    assert not list((tmp_path / "cache").rglob("*.nb[ic]"))  # nothing half written is left


def _refused(tmp_path: Path, cache: Path, why: str) -> None:
    (tmp_path / "probe_module.py").write_text(MODULE)
    p = _run(tmp_path, cache)
    lines = _warnings(p)
    assert len(lines) == 1 and "QUADLAW_CACHE_DIR" in lines[0] and why in lines[0], p.stderr
    assert p.stdout.split()[1] == "0"
    assert not list(cache.resolve().rglob("*.nb[ic]"))  # nothing written there, nothing loaded from it


@pytest.mark.skipif(os.name != "posix", reason="POSIX permissions")
def test_an_explicit_cache_directory_others_may_write_to_is_not_used(tmp_path):
    cache = tmp_path / "shared"
    cache.mkdir()
    os.chmod(cache, 0o777)
    _refused(tmp_path, cache, "group or others may write to it")


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() != 0, reason="making another user's directory needs root")
def test_an_explicit_cache_directory_linked_to_another_users_is_not_used(tmp_path):
    theirs = tmp_path / "theirs"
    theirs.mkdir(mode=0o755)
    os.chown(theirs, 54321, 54321)
    link = tmp_path / "mine"
    link.symlink_to(theirs)
    _refused(tmp_path, link, "belongs to user id 54321")


SIMULATE = r"""
import sys
import numpy as np
import quadlaw
r = quadlaw.simulate(quadlaw.preset("paper"), "fl-pd", "hover", duration=0.05)
np.save(sys.argv[1], r.state)
"""


def test_simulate_survives_a_damaged_kernel_entry_with_the_same_bits(tmp_path):
    """The simulation kernel's index emptied in a copy of this session's cache: the flight
    compiles the kernel again (one warning line besides the compile notice) and flies the same
    bits as this process."""
    import numpy as np

    import quadlaw
    from quadlaw import _jit

    mine = quadlaw.simulate(quadlaw.preset("paper"), "fl-pd", "hover", duration=0.05).state
    src = Path(_jit.CACHE_DIR)
    shutil.copytree(src, tmp_path / "cache" / src.name)
    indices = [p for p in (tmp_path / "cache").rglob("_kernel._run_range-*.nbi")]
    assert indices
    for p in indices:
        p.write_bytes(b"")
    env = {k: v for k, v in os.environ.items() if k != "QUADLAW_QUIET"}
    env["QUADLAW_CACHE_DIR"] = str(tmp_path / "cache")
    p = subprocess.run([sys.executable, "-c", SIMULATE, str(tmp_path / "x.npy")], env=env, capture_output=True,
                       text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    damaged = [s for s in p.stderr.splitlines() if "damaged compile cache file" in s]
    assert len(damaged) == 1 and "_kernel._run_range" in damaged[0], p.stderr
    assert np.load(tmp_path / "x.npy").tobytes() == mine.tobytes()


@pytest.mark.skipif(os.name != "posix", reason="POSIX permissions")
def test_the_default_root_of_this_user_is_tightened_not_refused(tmp_path):
    """~/.cache/quadlaw made group-writable (an older quadlaw under umask 002): this user's, so
    it loses the group's write permission and is used, silently."""
    import stat

    (tmp_path / "probe_module.py").write_text(MODULE)
    root = tmp_path / "xdg" / "quadlaw"
    root.mkdir(parents=True)
    os.chmod(root, 0o775)
    env = {k: v for k, v in os.environ.items() if k not in ("QUADLAW_QUIET", "QUADLAW_CACHE_DIR")}
    env["XDG_CACHE_HOME"] = str(tmp_path / "xdg")
    runs = [subprocess.run([sys.executable, "-c", CHILD, str(tmp_path)], env=env, capture_output=True, text=True,
                           timeout=120) for _ in range(2)]
    assert [_warnings(r) for r in runs] == [[], []]
    assert runs[1].stdout.split()[1] == "1"  # cached and loaded
    assert stat.S_IMODE(root.stat().st_mode) == 0o755
