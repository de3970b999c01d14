"""The progress display: plain lines off a terminal (no source tags, at most 80 columns),
live rows on one, nothing under --quiet, the compile notice folded in, and the commands
that use it (a flight shown in chunks equals one call)."""

from __future__ import annotations

import io
import re
from pathlib import Path

import numpy as np

from quadlaw import _compile, cli
from quadlaw.progress import Display, Progress
from quadlaw.scenario import load_scenario
from quadlaw.sim import SimResult

ROOT = Path(__file__).resolve().parents[1]
SOURCE_TAG = re.compile(r"\w+\.py:\d+")


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def _short_scenario(tmp_path: Path, duration: float = 0.3) -> Path:
    text = (ROOT / "examples" / "fig6_circle.toml").read_text()
    assert "duration = 10.0" in text
    path = tmp_path / "circle.toml"
    path.write_text(text.replace("duration = 10.0", f"duration = {duration}", 1))
    return path


def check_plain(text: str) -> list[str]:
    lines = text.splitlines()
    assert lines, "nothing printed"
    for line in lines:
        assert len(line) <= 80, line
        assert not SOURCE_TAG.search(line), line
    return lines


def test_plain_lines_per_phase_wrapped_at_words_and_the_compile_notice_through_it():
    buf = io.StringIO()
    long_note = "a note " + " ".join(f"word{i}" for i in range(40))
    with Display(stream=buf, every=3600.0) as shown:
        shown.note(long_note)
        with shown.phase("experiments", total=3, unit="flights") as phase:
            for _ in range(3):
                phase.advance(detail="a detail only a terminal shows")
        with shown.phase("files") as phase:
            phase.advance(2)
        _compile.say("compiling the simulation kernel for the cascade controllers (once per machine; cached in /x)")
        _compile.say("compiled in 1.5 s")
    assert _compile.LISTENERS == []  # closed: the notice goes back to stderr
    lines = check_plain(buf.getvalue())
    k = next(i for i, line in enumerate(lines) if line.startswith("experiments"))
    assert k > 1 and " ".join(lines[:k]).split() == long_note.split()  # wrapped between words, all there
    assert lines[k].startswith("experiments: 3/3 flights (100 %), ") and lines[k].endswith(" s, done")
    assert lines[k + 1].startswith("files: 2, ") and lines[k + 1].endswith(" s, done")
    assert "compiling the simulation kernel" in lines[k + 2] and lines[-1] == "compiled in 1.5 s"
    assert "detail" not in buf.getvalue()


def test_quiet_prints_nothing_not_even_the_compile_notice(capsys):
    buf = io.StringIO()
    with Display(stream=buf, quiet=True) as shown, shown.phase("experiments", total=2) as phase:
        phase.advance(2)
        shown.note("hello")
        _compile.say("compiling something (once per machine; cached in /x)")
    assert buf.getvalue() == "" and capsys.readouterr().err == ""


def test_a_terminal_gets_one_row_per_phase_and_the_compile_notice_on_one_line():
    term = Terminal()
    with Display(stream=term) as shown:
        with shown.phase("experiments", total=4, unit="flights") as phase:
            _compile.say("compiling the simulation kernel for the SE(3) controllers (once per machine; cached in /x)")
            _compile.say("compiled in 2.0 s")
            phase.advance(4, detail="fl-pd (ideal)")
        with shown.phase("figures", total=2, unit="figures") as phase:
            phase.advance(2)
    text = re.sub(r"\x1b\[[0-9;?]*[A-Za-z]", "", term.getvalue())  # the screen's text, no escapes
    assert "4/4 flights" in text and "2/2 figures" in text
    assert any(line.strip() == "compiled the simulation kernel for the SE(3) controllers in 2.0 s"
               for line in text.splitlines())  # one line: the start's detail folded into the end's
    assert "Traceback" not in text and not SOURCE_TAG.search(text)


def test_progress_of_a_study_is_a_one_phase_display():
    buf = io.StringIO()
    with Progress(10, label="sweep", stream=buf, every=0.0) as p:
        p.advance(4)
        p.total += 2  # a sweep's refinement adds runs
        p.advance(8)
    lines = check_plain(buf.getvalue())
    assert lines[0].startswith("sweep: 4/10 runs (40 %)") and lines[-1].startswith("sweep: 12/12 runs (100 %)")


def test_run_piped_shows_its_phases_quiet_shows_nothing_and_the_chunked_flight_is_one_call(tmp_path, capsys):
    scenario = _short_scenario(tmp_path)
    assert cli.main(["run", str(scenario), "--out", str(tmp_path / "o"), "--full-precision"]) == 0
    out, err = capsys.readouterr()
    lines = check_plain(err)
    done = [ln for ln in lines if ln.endswith(" s, done")]  # (a slow machine adds lines between)
    assert [ln.split(":")[0] for ln in done] == ["flight", "files"], err
    assert done[0].startswith("flight: 300/300 periods (100 %)") and "summary" in out
    saved = SimResult.load(tmp_path / "o" / "result.npz")
    one = load_scenario(scenario).run()
    assert np.array_equal(saved.state, one.state) and np.array_equal(saved.metrics["rmse"], one.metrics["rmse"])
    assert cli.main(["run", str(scenario), "--out", str(tmp_path / "q"), "--quiet"]) == 0
    assert capsys.readouterr() == ("", "")
    assert cli.main(["demo", "--out", str(tmp_path / "d"), "--quiet"]) == 0
    assert capsys.readouterr() == ("", "")
