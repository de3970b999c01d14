"""The suite's hand-out order (conftest.SLOW_FIRST) names files that exist."""

from __future__ import annotations

from pathlib import Path

from conftest import SLOW_FIRST


def test_every_file_handed_out_first_exists():
    here = Path(__file__).resolve().parent
    assert [name for name in SLOW_FIRST if not (here / name).is_file()] == []
    assert len(set(SLOW_FIRST)) == len(SLOW_FIRST)
