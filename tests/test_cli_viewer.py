"""The command line as a user sees it: help texts, log lines, report.html from ``quadlaw run``,
and ``quadlaw animate``."""

from __future__ import annotations

import argparse
import io
import re
from pathlib import Path

import pytest

from quadlaw import cli

ROOT = Path(__file__).resolve().parents[1]
FIG4 = ROOT / "examples" / "fig4_small_step.toml"


def _subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


def test_every_command_and_option_has_help():
    parser = cli.build_parser()
    subs = _subparsers(parser)
    assert {"run", "check", "list", "demo", "paper", "animate"} <= set(subs)
    for name, sub in subs.items():
        assert sub.description, f"quadlaw {name} has no description"
        for action in sub._actions:
            assert action.help, f"quadlaw {name} {action.option_strings or action.dest} has no help"
    paper = subs["paper"].format_help()
    # the run's cost is measured, not promised: printed at the end, a measured run in the README
    assert "time, peak memory" in " ".join(paper.split()) and "--quick" in paper
    # and states the measured full run, as the README does
    from quadlaw.cli.paper import MEASURED_RUN

    assert MEASURED_RUN in " ".join(paper.split())
    readme = " ".join((ROOT / "README.md").read_text().split())
    for number in re.findall(r"\d+ min \d+ s|\d+\.\d+ GB|\d+\.\d+ MB", MEASURED_RUN):
        assert number in readme, number


def test_log_lines_have_no_source_tag_and_no_wrap():
    buf = io.StringIO()
    console = cli._Console(file=buf, width=80, highlight=False, soft_wrap=True)
    msg = "pid              ideal   5 experiment(s), 6 s, 2 diverged and a long tail that passes eighty columns"
    console.log(msg)
    lines = buf.getvalue().splitlines()
    assert len(lines) == 1 and lines[0].endswith(msg) and ".py:" not in lines[0]


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("run")
    scenario = tmp / FIG4.name
    scenario.write_text(FIG4.read_text().replace("duration = 10.0", "duration = 0.5", 1))
    out = tmp / "out"
    assert cli.main(["run", str(scenario), "--out", str(out), "--quiet"]) == 0
    return out


def test_run_writes_report_html(run_dir):
    page = run_dir / "report.html"
    assert page.is_file() and 1e6 < page.stat().st_size < 20e6
    text = page.read_text()
    assert 'id="flight"' in text and 'data-figure="sg-0"' in text and "Metrics" in text


def test_animate_a_run_to_gif(run_dir, tmp_path, capsys):
    from PIL import Image

    gif = tmp_path / "flight.gif"
    assert cli.main(["animate", str(run_dir), "--out", str(gif), "--fps", "6"]) == 0
    out = " ".join(capsys.readouterr().out.split())  # a long path is wrapped onto its own line at 80 columns
    assert f"wrote {gif}" in out
    with Image.open(gif) as im:
        assert im.n_frames == 4 and im.size[0] > 300  # 0.5 s at 6 fps: frames at 0, 1/6, 2/6, 3/6 s
    assert sorted(p.name for p in tmp_path.iterdir()) == ["flight.gif"]  # no temporary left


def _one_line(err: str) -> str:
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("quadlaw: error: ") and "Traceback" not in err, err
    return lines[0]


def test_animate_refuses_bad_input(run_dir, tmp_path, monkeypatch, capsys):
    def fails(*argv):
        assert cli.main(["animate", *argv]) == 2
        return _one_line(capsys.readouterr().err)

    assert "must end in .mp4 or .gif" in fails(str(run_dir), "--out", str(tmp_path / "x.avi"))
    assert "no such file or directory" in fails(str(tmp_path / "missing"), "--out", str(tmp_path / "x.gif"))
    assert "--controller se3: no such flight; flights: " in fails(
        str(run_dir), "--controller", "se3", "--out", str(tmp_path / "x.gif"))
    assert "--vehicle 3: " in fails(str(run_dir), "--vehicle", "3", "--out", str(tmp_path / "x.gif"))
    (tmp_path / "two" / "a").mkdir(parents=True)
    (tmp_path / "two" / "b").mkdir()
    for g in "ab":
        (tmp_path / "two" / g / "result.npz").write_bytes((run_dir / "result.npz").read_bytes())
    assert "choose one with --group: a, b" in fails(str(tmp_path / "two"), "--out", str(tmp_path / "x.gif"))
    monkeypatch.setattr("shutil.which", lambda name, *a, **k: None)
    line = fails(str(run_dir), "--out", str(tmp_path / "x.mp4"))
    assert "needs ffmpeg" in line and "x.gif" in line
    assert not any(p.suffix in (".gif", ".mp4") for p in tmp_path.iterdir())
