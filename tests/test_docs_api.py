"""The API pages' docstrings: argument lines become numpy Parameters sections (mkdocstrings
draws them as tables, mkdocs.yml's docstring_section_style), Sphinx roles become links."""

from __future__ import annotations

import re
import sys
from pathlib import Path

import pytest

griffe = pytest.importorskip("griffe")
ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def package():
    ext = griffe.load_extensions(f"{ROOT / 'docs' / '_ext' / 'sphinx_roles.py'}:SphinxRoles")
    return griffe.load("quadlaw", search_paths=[str(ROOT / "src")], extensions=ext,
                       docstring_parser=griffe.Parser.numpy)


def _sections(obj) -> dict[str, list[str]]:
    return {s.kind.value: [item.name for item in s.value] for s in obj.docstring.parse(griffe.Parser.numpy)
            if s.kind.value in ("parameters", "attributes")}


def test_simulate_documents_every_parameter_in_one_table(package):
    fn = package["sim.simulate.simulate"]
    documented = _sections(fn)["parameters"]
    assert documented == [p.name for p in fn.parameters]  # 'bounds : ...; seed : ...' split in two
    assert "Same seed, same result" in fn.docstring.parse(griffe.Parser.numpy)[0].value  # prose kept


def test_a_dataclass_documents_its_fields_and_a_written_attributes_section_stays(package):
    assert set(_sections(package["control.user.UserController"])["parameters"]) == {
        "step", "gains", "state_size", "name", "layout", "debug"}
    attrs = _sections(package["disturbances.wind.DrydenWind"])["attributes"]
    assert attrs[:2] == ["mean", "altitude"] and not any(" " in a for a in attrs)  # prose is not an item


def test_lines_that_are_not_parameters_stay_a_list_and_headings_are_not_sections():
    sys.path.insert(0, str(ROOT / "docs" / "_ext"))
    from sphinx_roles import _arguments

    text = "Intro.\n\nNotes on it\n-----------\nx : a parameter\n    continued\nother : not one\n\nEnd."
    out = _arguments(text, {"x"})
    assert "* `other`: not one" in out and "**Notes on it**" in out and "-----------" not in out
    assert out.endswith("Parameters\n----------\nx\n    a parameter\n    continued")


def test_no_raw_sphinx_role_is_left(package):
    role = re.compile(r":(?:func|class|meth|mod|data|attr|exc):`")

    def walk(obj):
        if obj.docstring is not None:
            assert not role.search(obj.docstring.value), obj.path
        for m in obj.members.values():
            if not m.is_alias:
                walk(m)

    walk(package)


def test_names_sharing_a_line_get_a_row_each_with_their_own_default(package):
    # 'duration, dt, control_rate : ...' and 'check, jit : ...' in rmse_gradient's docstring
    fn = package["gradient.rmse_gradient"]
    section = next(s for s in fn.docstring.parse(griffe.Parser.numpy) if s.kind.value == "parameters")
    rows = {item.name: item for item in section.value}
    assert [item.name for item in section.value] == [p.name for p in fn.parameters]
    for name, default in (("duration", "10.0"), ("dt", "0.001"), ("check", "True"), ("jit", "False")):
        assert str(rows[name].default) == default, name
