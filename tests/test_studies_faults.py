"""Studies survive their faults: damaged result files set aside and flown again, an
impossible run count refused before DIR exists, DIR created only once the executor answers,
no process outliving a killed study, a dead worker costing only its own chunks, ``-q`` quiet."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from quadlaw import cli, studies
from quadlaw.studies.engine import run_chunk

from test_studies import STUDY, Interrupt, stop_at_pid

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> pd.DataFrame:
    d = tmp_path_factory.mktemp("ref")
    (d / "study.toml").write_text(STUDY)
    return studies.montecarlo(d / "study.toml", d / "out", executor="serial", figures=False).frame


def _same(a: pd.DataFrame, b: pd.DataFrame) -> None:
    pd.testing.assert_frame_equal(a.reset_index(drop=True), b.reset_index(drop=True), check_exact=True)


def _study(tmp_path: Path, text: str = STUDY) -> Path:
    p = tmp_path / "study.toml"
    p.write_text(text)
    return p


# -- damaged result files ---------------------------------------------------------------------------------
@pytest.mark.parametrize("damage", ["truncated", "emptied"])
def test_a_damaged_part_is_set_aside_and_its_runs_fly_again(tmp_path, reference, capsys, damage):
    out = tmp_path / "o"
    with pytest.raises(Interrupt):
        studies.montecarlo(_study(tmp_path), out, executor="serial", figures=False, task=stop_at_pid)
    parts = sorted((out / "runs").glob("part-*.parquet"))
    assert len(parts) == 3  # fl-pd's 24 runs, 10 at a time
    content = parts[1].read_bytes()
    parts[1].write_bytes(content[: len(content) // 2] if damage == "truncated" else b"")
    mc = studies.montecarlo(_study(tmp_path), out, executor="serial", figures=False)
    lines = [s for s in capsys.readouterr().err.splitlines() if s.strip()]
    assert len(lines) == 1 and "set aside the damaged result file" in lines[0] and parts[1].name in lines[0], lines
    assert (out / "damaged" / parts[1].name).exists()
    assert mc.stats["runs_on_disk"] == 24 - 10  # the damaged part's 10 runs flew again, with pid's 24
    _same(reference, mc.frame)


def test_a_damaged_runs_parquet_is_set_aside_and_the_study_flies_again(tmp_path, reference, capsys):
    out = tmp_path / "o"
    studies.montecarlo(_study(tmp_path), out, executor="serial", figures=False)
    (out / "runs.parquet").write_bytes((out / "runs.parquet").read_bytes()[:1000])
    assert cli.main(["montecarlo", str(_study(tmp_path)), "--out", str(out), "--executor", "serial", "-q"]) == 0
    err = [s for s in capsys.readouterr().err.splitlines() if s.strip()]
    assert len(err) == 1 and "runs.parquet" in err[0] and "damaged/runs.parquet" in err[0], err
    _same(reference, studies.load(out))


# -- refused before DIR is touched -----------------------------------------------------------------------------
def test_an_impossible_run_count_is_refused_before_dir_exists(tmp_path, capsys):
    study = _study(tmp_path, STUDY.replace("runs = 24", "runs = 1000000000000"))
    out = tmp_path / "o"
    assert cli.main(["montecarlo", str(study), "--out", str(out), "--executor", "serial"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "study.runs" in err[0] and "use study.runs <= " in err[0], err
    assert not out.exists()


def test_an_unreachable_scheduler_leaves_no_dir_and_a_valid_study_then_runs(tmp_path, capsys, reference, monkeypatch):
    pytest.importorskip("distributed")
    from quadlaw.studies import executors

    monkeypatch.setattr(executors, "CONNECT_TIMEOUT", "1s")  # the refusal's path, not its wait
    out = tmp_path / "o"
    code = cli.main(["montecarlo", str(_study(tmp_path)), "--out", str(out), "--executor", "dask://127.0.0.1:9"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "cannot reach the Dask scheduler" in err[0], err
    assert not out.exists()
    mc = studies.montecarlo(_study(tmp_path), out, executor="serial", figures=False)
    _same(reference, mc.frame)


# -- processes ----------------------------------------------------------------------------------------------------
def _children(pid: int) -> set[int]:
    """Every live descendant of pid (Linux /proc)."""
    parents = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                stat = Path(f"/proc/{entry}/stat").read_text()
            except OSError:
                continue
            parents[int(entry)] = int(stat.rsplit(")", 1)[1].split()[1])
    found, frontier = set(), {pid}
    while frontier:
        frontier = {p for p, pp in parents.items() if pp in frontier} - found
        found |= frontier
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_no_process_of_a_killed_study_outlives_it(tmp_path):
    study = _study(tmp_path, STUDY.replace("runs = 24", "runs = 4000").replace("chunk_size = 10", "chunk_size = 50"))
    env = dict(os.environ, QUADLAW_QUIET="1")
    p = subprocess.Popen([sys.executable, "-m", "quadlaw.cli", "montecarlo", str(study), "--out", str(tmp_path / "o"),
                          "--executor", "local:2", "-q"], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 120
        while not list((tmp_path / "o" / "runs").glob("part-*.parquet")):  # the workers fly
            assert p.poll() is None and time.monotonic() < deadline, p.stderr.read() if p.poll() is not None else ""
            time.sleep(0.2)
        kids = _children(p.pid)
        assert len(kids) >= 2, kids  # two workers (and the resource tracker)
        os.kill(p.pid, signal.SIGKILL)
        p.wait()
        deadline = time.monotonic() + 15
        while any(_alive(k) for k in kids) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert not [k for k in kids if _alive(k)]
    finally:
        if p.poll() is None:
            p.kill()
        for k in _children(os.getpid()) & _children(p.pid):
            os.kill(k, signal.SIGKILL)


LOG = "QUADLAW_TEST_CHUNK_LOG"


def dies_once(payload, chunk, threads):
    """A task that logs each start; the worker that first flies pid's draw 0 waits until the
    other worker has started a chunk, then dies. Every chunk takes a moment."""
    log = Path(os.environ[LOG])
    with open(log, "a") as f:
        f.write(f"{chunk.name} {os.getpid()}\n")
    if chunk.controller == 1 and 0 in chunk.draws and not (log.parent / "died").exists():
        deadline = time.monotonic() + 60
        while len({line.split()[1] for line in log.read_text().splitlines()} - {str(os.getpid())}) < 1 \
                and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(0.3)  # the other worker is inside its chunk
        (log.parent / "died").write_text("")
        os._exit(3)
    time.sleep(1.0)
    return run_chunk(payload, chunk, threads)


def test_a_dead_worker_reruns_only_its_own_chunks(tmp_path, reference, monkeypatch):
    monkeypatch.setenv(LOG, str(tmp_path / "log"))
    study = STUDY.replace('controllers = ["fl-pd", "pid-ff"]', 'controllers = ["fl-pd", "pid-ff"]')
    mc = studies.montecarlo(_study(tmp_path, study), tmp_path / "o", executor="local:2", figures=False, task=dies_once)
    starts = [line.split()[0] for line in (tmp_path / "log").read_text().splitlines()]
    again = {name for name in starts if starts.count(name) > 1}
    assert (tmp_path / "died").exists() and len(again) == 1, starts  # the dying chunk alone ran twice
    assert "c01" in next(iter(again)) or "pid" in next(iter(again))
    _same(reference, mc.frame)


def test_quiet_dask_local_prints_nothing_with_port_8787_taken(tmp_path):
    import socket

    pytest.importorskip("distributed")
    taken = socket.socket()
    try:
        taken.bind(("127.0.0.1", 8787))  # distributed's default HTTP port (else someone has it already)
        taken.listen()
    except OSError:
        pass
    with taken:
        code = subprocess.run([sys.executable, "-m", "quadlaw.cli", "montecarlo", str(_study(tmp_path)), "--out",
                               str(tmp_path / "o"), "--executor", "dask-local:2", "-q"], capture_output=True,
                              text=True, timeout=300)
    assert code.returncode == 0, code.stderr
    assert code.stdout == "" and code.stderr == ""
