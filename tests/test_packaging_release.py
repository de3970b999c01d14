"""The release's packaging: a changelog, numba pinned below the next untested release, and CI
smoke-testing the installed wheel between the README's test line and the docs build."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import numba

ROOT = Path(__file__).resolve().parents[1]


def test_numba_has_an_upper_bound_the_installed_one_meets():
    deps = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["dependencies"]
    (spec,) = [d for d in deps if d.startswith("numba")]
    m = re.fullmatch(r"numba>=([\d.]+),<([\d.]+)", spec)
    assert m, spec
    version = tuple(int(x) for x in numba.__version__.split(".")[:2])
    lower, upper = (tuple(int(x) for x in g.split(".")[:2]) for g in m.groups())
    assert lower <= version < upper


def test_changelog_keeps_a_changelog():
    text = (ROOT / "CHANGELOG.md").read_text()
    assert text.startswith("# Changelog") and "Keep a Changelog" in text
    assert "## [Unreleased]" in text and re.search(r"^## \[0\.1\.0\] - \d{4}-\d\d-\d\d$", text, re.M)
    for section in ("### Added", "### Changed", "### Fixed"):
        assert section in text


def test_ci_smoke_tests_the_wheel_after_the_test_line_and_before_the_docs():
    ci = (ROOT / ".ci" / "run").read_text()
    test_line = ci.index('python -m pip install -e ".[test]" && python -m pytest')
    wheel = ci.index("python -m pip wheel --quiet --no-deps . -w")
    docs = ci.index("mkdocs build --strict")
    assert test_line < wheel < docs
    smoke = ci[wheel:docs]
    for step in ('"$venv/quadlaw" --help', '"$venv/quadlaw" paper --help', '"$venv/quadlaw" run ', "site-packages"):
        assert step in smoke, step
