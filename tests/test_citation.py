"""The paper's reference, as far as its text gives one, is the same in README.md, CITATION.cff
and REPORT.md: its title and keywords, and that the text names no authors, venue or year (the
newest work it cites named instead); checked against the paper's text where it is at hand."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import yaml

from quadlaw_experiments import definitions as D
from quadlaw_experiments import report

ROOT = Path(__file__).resolve().parents[1]
PAPER_TEXT = Path("/work/shared/paper")


def _flat(text: str) -> str:
    return " ".join(text.replace("> ", " ").split())


def test_citation_cff_gives_the_papers_title_keywords_and_what_its_text_lacks():
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text())
    assert cff["cff-version"] == "1.2.0" and cff["license"] == "MIT"
    (ref,) = cff["references"]
    assert ref["title"] == D.PAPER_TITLE and tuple(ref["keywords"]) == D.PAPER_KEYWORDS
    assert D.PAPER_NEWEST_CITATION in _flat(ref["notes"]) and f"names no {D.PAPER_NOT_IN_TEXT}" in _flat(ref["notes"])
    assert not re.search(r"\b(19|20)\d\d\b", str(ref["authors"]))  # no year guessed into the authors either
    assert "year" not in ref and "journal" not in ref and "conference" not in ref


def test_readme_and_report_say_the_same():
    readme = _flat((ROOT / "README.md").read_text())
    ref = report.paper_reference()
    for text in (readme, ref):
        assert f"*{D.PAPER_TITLE}*" in text
        assert "; ".join(D.PAPER_KEYWORDS) in text
        assert f"names no {D.PAPER_NOT_IN_TEXT}" in text and D.PAPER_NEWEST_CITATION in text


@pytest.mark.skipif(not PAPER_TEXT.is_dir(), reason="the paper's text is not on this machine")
def test_the_stated_reference_is_what_the_papers_text_holds():
    text = "\n".join(p.read_text(errors="replace") for p in sorted(PAPER_TEXT.glob("*.txt")))
    assert text.lstrip().startswith(D.PAPER_TITLE)
    keywords = re.search(r"Keywords:\s*(.+)", text).group(1)
    assert tuple(k.strip() for k in keywords.split(";") if k.strip()) == D.PAPER_KEYWORDS
    years = [int(y) for y in re.findall(r"\((\d{4})\)", text)]
    newest = re.search(r"(\d{4})", D.PAPER_NEWEST_CITATION).group(1)
    assert max(years) == int(newest) and D.PAPER_NEWEST_CITATION in text
