"""Tests of quadlaw.report: colours, atomic files, markdown tables, tracking figures."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest

import quadlaw
from quadlaw.registry import CONTROLLERS
from quadlaw.report import (
    CONTROLLER_COLORS,
    NA,
    REFERENCE_COLOR,
    REFERENCE_LINESTYLE,
    atomic_path,
    controller_color,
    markdown_table,
    new_figure,
    plot_tracking,
    save_figure,
    write_text_atomic,
)
from quadlaw.report.colors import _RESERVE


# ----------------------------------------------------------------------------- colours
def test_colours_distinct_and_one_per_registered_controller():
    assert len(set(CONTROLLER_COLORS.values())) == len(CONTROLLER_COLORS)
    names = CONTROLLERS.names()
    colours = [controller_color(n) for n in names]
    assert len(set(colours)) == len(names), (
        "every registered controller needs its own entry in CONTROLLER_COLORS"
    )
    assert REFERENCE_COLOR not in colours


def test_colours_stable():
    for name, colour in CONTROLLER_COLORS.items():
        assert controller_color(name) == colour
    # an unknown name gets the same reserve colour every time (depends on the name only)
    a, b = controller_color("my-controller"), controller_color("my-controller")
    assert a == b and a in _RESERVE
    assert a not in CONTROLLER_COLORS.values()


# ----------------------------------------------------------------------------- atomic files
def test_write_text_atomic_leaves_no_temp_files(tmp_path):
    target = tmp_path / "sub" / "report.md"
    write_text_atomic(target, "first\n")
    write_text_atomic(target, "second ü\n")
    assert target.read_text(encoding="utf-8") == "second ü\n"
    assert os.listdir(target.parent) == ["report.md"]


def test_atomic_path_failure_keeps_old_file(tmp_path):
    target = tmp_path / "table.csv"
    write_text_atomic(target, "old")
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        tmp.write_text("half writ")
        raise RuntimeError("crash while writing")
    assert target.read_text() == "old"
    assert os.listdir(tmp_path) == ["table.csv"]


def test_save_figure_png_and_svg_atomically(tmp_path):
    fig, axes = new_figure(1, 1)
    axes[0, 0].plot([0, 1], [0, 1])
    png, svg = save_figure(fig, tmp_path / "fig.png")
    assert png.name == "fig.png" and svg.name == "fig.svg"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert b"<svg" in svg.read_bytes()[:2000]
    assert sorted(os.listdir(tmp_path)) == ["fig.png", "fig.svg"]
    # same figure, same bytes (no dates in the metadata)
    first = svg.read_bytes()
    save_figure(fig, tmp_path / "fig")
    assert svg.read_bytes() == first


# ----------------------------------------------------------------------------- tables
def test_markdown_table_formats_na():
    rows = [
        {"a": 1.23456789, "b": None, "c": float("nan")},
        {"a": np.float64(2.0), "b": np.nan, "c": "x|y", "d": True},
    ]
    text = markdown_table(rows)
    lines = text.strip().splitlines()
    assert lines[0] == "| a | b | c | d |"
    assert lines[1] == "| --- | --- | --- | --- |"
    assert lines[2] == f"| 1.235 | {NA} | {NA} | {NA} |"  # missing key -> n/a too
    assert lines[3] == f"| 2 | {NA} | x\\|y | yes |"


def test_markdown_table_sequences_columns_and_align():
    text = markdown_table([[1, "nan"], [math.inf, None]], columns=["x", "y"], align={"x": "r"})
    assert text.splitlines() == ["| x | y |", "| ---: | --- |", f"| 1 | {NA} |", f"| inf | {NA} |"]
    with pytest.raises(ValueError):
        markdown_table([[1, 2]])
    with pytest.raises(ValueError):
        markdown_table([[1]], columns=["x", "y"])


# ----------------------------------------------------------------------------- figures
def test_plot_tracking_colours_gids_and_reference():
    _fig, axes = new_figure(1, 1)
    t = np.linspace(0, 1, 11)
    lines = plot_tracking(
        axes[0, 0],
        {"pid": (t, t**2), "fl-pd": (t, t)},
        (t, np.ones_like(t)),
        xlabel="t (s)",
        ylabel="x (m)",
        gid_suffix=" [ideal]",
    )
    assert set(lines) == {"pid [ideal]", "fl-pd [ideal]", "reference [ideal]"}
    assert lines["pid [ideal]"].get_color() == CONTROLLER_COLORS["pid"]
    assert lines["reference [ideal]"].get_linestyle() == REFERENCE_LINESTYLE
    np.testing.assert_array_equal(lines["pid [ideal]"].get_ydata(), t**2)
    assert axes[0, 0].get_xlabel() == "t (s)" and axes[0, 0].get_ylabel() == "x (m)"


def test_save_figure_svgz_is_the_same_svg_gzipped_and_repeatable(tmp_path):
    import gzip

    fig, _ = new_figure(1, 1)
    fig.axes[0].plot([0, 1, 2], [0, 1, 4])
    _, svg = save_figure(fig, tmp_path / "a.png")
    png, svgz = save_figure(fig, tmp_path / "b", svgz=True)
    assert svgz.name == "b.svgz" and png.name == "b.png"
    assert gzip.decompress(svgz.read_bytes()) == svg.read_bytes()
    first = svgz.read_bytes()
    save_figure(fig, tmp_path / "b.svgz", svgz=True)
    assert svgz.read_bytes() == first  # no time stamp in the gzip header
    with pytest.raises(quadlaw.ParameterError, match="svgz must be True or False"):
        save_figure(fig, tmp_path / "c", svgz="yes")
