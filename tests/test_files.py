"""The one atomic writer and the output directories exchanged whole (``quadlaw._files``)."""

from __future__ import annotations

import os
import re
import stat
from pathlib import Path

import numpy as np
import pytest

from quadlaw import _files
from quadlaw._files import (
    MANIFEST,
    OutputDir,
    OutputError,
    atomic_path,
    atomic_write,
    read_manifest,
    remove_stale_temporaries,
    write_text_atomic,
)

DEAD = "999999999-0badc0de"  # the id of a run whose process cannot be running


def _mode(path: Path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


def _names(directory: Path) -> list[str]:
    return sorted(p.name for p in directory.iterdir())


@pytest.mark.skipif(os.name != "posix", reason="POSIX modes")
@pytest.mark.parametrize("umask, expected", [(0o022, 0o644), (0o077, 0o600)])
def test_every_writer_follows_the_umask(tmp_path, umask, expected):
    """Text, a writer that makes its own file (as mkstemp would, 0600), and SimResult.save."""
    from quadlaw.sim.result import SimResult

    def own_file(tmp: str) -> None:
        os.remove(tmp)
        os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600))

    old = os.umask(umask)
    try:
        text = write_text_atomic(tmp_path / "a.txt", "x")
        made = atomic_write(tmp_path / "b.bin", own_file)
        t = np.zeros(1)
        result = SimResult(t=t, state=None, wrench_cmd=None, wrench_applied=None, rotor_speed=None,
                           attitude_cmd=None, limit_flags=None, reference=None, final_state=np.zeros((1, 12)),
                           status=np.array(["ok"]), message=[""], t_diverged=np.full(1, np.nan), metrics={},
                           config={}, seed_entropy=0, spawn_keys=np.zeros((1, 1), np.int64))
        saved = result.save(tmp_path / "r.npz")
    finally:
        os.umask(old)
    assert [_mode(p) for p in (text, made, saved)] == [expected] * 3
    assert _names(tmp_path) == ["a.txt", "b.bin", "r.npz"]


@pytest.mark.parametrize("where", ["writing", "replacing"])
def test_a_failure_keeps_the_old_file_and_no_temporary(tmp_path, monkeypatch, where):
    path = write_text_atomic(tmp_path / "report.md", "old\n")

    def half(tmp: str) -> None:
        Path(tmp).write_text("half of the new")
        if where == "writing":
            raise RuntimeError("disk full")

    if where == "replacing":
        def refuse(src, dst):
            raise OSError(28, "No space left on device")

        monkeypatch.setattr(_files.os, "replace", refuse)
    with pytest.raises((RuntimeError, OSError)):
        atomic_write(path, half)
    assert path.read_text() == "old\n"
    assert _names(tmp_path) == ["report.md"]


def test_an_interrupted_write_keeps_the_old_file(tmp_path):
    path = write_text_atomic(tmp_path / "f.csv", "a\n")
    with pytest.raises(KeyboardInterrupt):
        with atomic_path(path) as tmp:
            tmp.write_text("b")
            raise KeyboardInterrupt
    assert path.read_text() == "a\n" and _names(tmp_path) == ["f.csv"]


def test_the_temporary_keeps_the_suffix(tmp_path):
    with atomic_path(tmp_path / "fig.png") as tmp:
        assert tmp.suffix == ".png" and tmp.parent == tmp_path and tmp.name.startswith(".fig.")
        tmp.write_bytes(b"png")


def test_stale_temporaries_of_dead_processes_go_live_ones_stay(tmp_path):
    (tmp_path / "sub").mkdir()
    dead = tmp_path / "sub" / ".x.quadlaw-tmp-999999999-ab12.csv"
    mine = tmp_path / f".y.quadlaw-tmp-{os.getppid()}-ab12.csv"  # a running process (our parent)
    user = tmp_path / "notes.tmp"
    for p in (dead, mine, user):
        p.write_text("x")
    assert remove_stale_temporaries(tmp_path) == [dead]
    assert mine.exists() and user.exists()


# -- output directories ------------------------------------------------------------------------
def _build(out: Path, files: dict[str, str]) -> OutputDir:
    target = OutputDir(out, "test")
    with target.building() as work:
        for rel, text in files.items():
            write_text_atomic(work / rel, text)
    return target


def test_exchange_replaces_the_whole_directory(tmp_path):
    out = tmp_path / "out"
    _build(out, {"a.txt": "1", "data/b.csv": "2"})
    meta = read_manifest(out)
    assert sorted(meta["files"]) == ["a.txt", "data/b.csv"] and meta["command"] == "test"
    _build(out, {"c.txt": "3"})  # the new output does not keep the old one's files
    assert _names(out) == [MANIFEST, "c.txt"] and _names(tmp_path) == ["out"]


def test_a_failed_build_leaves_the_old_directory(tmp_path):
    out = tmp_path / "out"
    _build(out, {"a.txt": "1"})
    with pytest.raises(RuntimeError):
        with OutputDir(out, "test").building() as work:
            (work / "a.txt").write_text("2")
            raise RuntimeError("boom")
    assert (out / "a.txt").read_text() == "1" and _names(tmp_path) == ["out"]


def test_foreign_files_are_kept_and_the_outputs_written_beside_them(tmp_path):
    out = tmp_path / "out"
    _build(out, {"a.txt": "1", "data/x.csv": "1"})
    (out / "my notes.txt").write_text("mine")
    target = OutputDir(out, "test")
    with target.building() as work:
        (work / "a.txt").write_text("2")
        (work / "data").mkdir()
        (work / "data" / "y.csv").write_text("2")
    assert target.in_place and any("no quadlaw manifest lists" in n and "my notes.txt" in n for n in target.notes)
    assert (out / "my notes.txt").read_text() == "mine" and (out / "a.txt").read_text() == "2"
    assert (out / "data" / "y.csv").read_text() == "2" and (out / "data" / "x.csv").read_text() == "1"
    assert _names(tmp_path) == ["out"]  # no partial or old directory left beside it
    legacy = tmp_path / "legacy"  # an earlier version's output (no manifest): written into, not refused
    legacy.mkdir()
    (legacy / "REPORT.md").write_text("x")
    (legacy / "old.png").write_text("x")
    with OutputDir(legacy, "test").building() as work:
        (work / "REPORT.md").write_text("y")
    assert (legacy / "REPORT.md").read_text() == "y" and (legacy / "old.png").read_text() == "x"
    assert not (legacy / MANIFEST).exists()


def test_an_empty_directory_or_a_new_path_is_fine(tmp_path):
    (tmp_path / "empty").mkdir()
    _build(tmp_path / "empty", {"a": "1"})
    _build(tmp_path / "new" / "deeper", {"a": "1"})
    assert (tmp_path / "empty" / "a").exists() and (tmp_path / "new" / "deeper" / "a").exists()


@pytest.mark.parametrize("killed_after", ["moved aside", "renamed into place"])
def test_recovery_after_a_kill_between_the_renames(tmp_path, monkeypatch, killed_after):
    out = tmp_path / "out"
    _build(out, {"a.txt": "old"})
    real_rename = os.rename
    calls = []

    def dies(src, dst):  # the process dies after the first (or second) rename of the exchange
        calls.append(dst)
        real_rename(src, dst)
        if len(calls) == (1 if killed_after == "moved aside" else 2):
            raise SystemExit("killed")

    target = OutputDir(out, "test")
    work = target.start()
    (work / "a.txt").write_text("new")
    monkeypatch.setattr(_files.os, "rename", dies)
    monkeypatch.setattr(target, "abort", lambda: None)  # a killed process cleans nothing up
    with pytest.raises(SystemExit):
        target.commit()
    monkeypatch.setattr(_files.os, "rename", real_rename)
    _files._ACTIVE.clear()  # as in a new process
    OutputDir(out, "test").recover()
    expected = "old" if killed_after == "moved aside" else "new"
    assert (out / "a.txt").read_text() == expected and _names(tmp_path) == ["out"]


def test_recovery_restores_the_old_directory_and_removes_partial_ones(tmp_path):
    out = tmp_path / "out"
    _build(out, {"a.txt": "old", "data/x.csv": "1"})
    moved = tmp_path / f"out.old-{DEAD}"
    os.rename(out, moved)
    half = tmp_path / f"out.partial-{DEAD}"
    half.mkdir()
    (half / "REPORT.md").write_text("half")
    (moved / "data" / ".x.quadlaw-tmp-999999999-00ff.csv").write_text("stale")
    target = OutputDir(out, "test")
    target.recover()
    assert _names(tmp_path) == ["out"] and (out / "a.txt").read_text() == "old"
    assert _names(out / "data") == ["x.csv"]
    assert any("restored" in n for n in target.notes)


def test_an_old_directory_keeps_what_quadlaw_did_not_write(tmp_path):
    out = tmp_path / "out"
    _build(out, {"a.txt": "new"})
    moved = tmp_path / f"out.old-{DEAD}"
    _build(moved, {"b.txt": "old"})
    (moved / "theirs.txt").write_text("not ours")
    target = OutputDir(out, "test")
    target.recover()
    assert _names(moved) == ["theirs.txt"]  # only the listed file and the manifest went
    assert any("did not write" in n for n in target.notes)


def test_a_live_run_is_left_alone(tmp_path):
    out = tmp_path / "out"
    other = OutputDir(out, "test")
    work = other.start()  # still building (in this process)
    (work / "a").write_text("1")
    OutputDir(out, "test").recover()
    assert work.is_dir()
    other.commit()
    assert _names(tmp_path) == ["out"]


def test_out_checks(tmp_path):
    (tmp_path / "file").write_text("x")
    with pytest.raises(OutputError, match="exists and is not a directory"):
        _files.check_out_dir(tmp_path / "file")
    with pytest.raises(OutputError, match="cannot be created, .*file is not a directory"):
        _files.check_out_dir(tmp_path / "file" / "sub")
    with pytest.raises(OutputError, match="is a directory, expected a file"):
        _files.check_out_file(tmp_path)
    with pytest.raises(OutputError, match="cannot be created"):
        _files.check_out_file(tmp_path / "file" / "x.gif")
    assert _files.check_out_dir(tmp_path / "a" / "b") == tmp_path / "a" / "b"
    assert not (tmp_path / "a").exists()  # a check creates nothing


def test_a_directory_without_manifest_is_not_walked(tmp_path, monkeypatch):
    """Any directory may be given as --out (a home directory): without a manifest it is judged
    by its top-level entries (written into file by file), never walked or cleaned."""
    home = tmp_path / "home"
    (home / "deep" / "deeper").mkdir(parents=True)
    stale_looking = home / "deep" / ".x.quadlaw-tmp-999999999-00ff.csv"
    stale_looking.write_text("x")
    monkeypatch.setattr(_files.os, "walk", lambda *a, **k: pytest.fail("walked"))
    target = OutputDir(home, "test")
    target.start()
    assert target.in_place and any(re.search(r"holds 1 file\(s\) .*\(deep\)", n) for n in target.notes)
    target.abort()
    assert stale_looking.exists() and _names(tmp_path) == ["home"]


@pytest.mark.skipif(os.name != "posix", reason="sends SIGINT")
def test_ctrl_c_during_the_exchange_completes_it_then_stops(tmp_path, monkeypatch):
    import signal

    out = tmp_path / "out"
    _build(out, {"a.txt": "old"})
    target = OutputDir(out, "test")
    work = target.start()
    (work / "a.txt").write_text("new")
    real_rename = os.rename

    def interrupted(src, dst):
        real_rename(src, dst)
        os.kill(os.getpid(), signal.SIGINT)  # arrives between the renames

    monkeypatch.setattr(_files.os, "rename", interrupted)
    with pytest.raises(KeyboardInterrupt):
        target.commit()
    assert (out / "a.txt").read_text() == "new" and _names(tmp_path) == ["out"]  # old one removed too
