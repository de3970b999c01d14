"""The HTML report is navigable: groups in the order given (the paper's figure order), the first
one open, a contents line, ablations in colours and dashes of their own, links to the rules."""

from __future__ import annotations

import re

import pytest

import quadlaw
from quadlaw.report.colors import CONTROLLER_COLORS
from quadlaw.report.html import _flights, write_html_report


@pytest.fixture(scope="module")
def flown(paper):
    step = quadlaw.references.Step(end=(1.0, 0.0, 0.0))
    full = quadlaw.simulate(paper, "fl-pd", step, duration=0.3)
    ablated = quadlaw.simulate(paper, quadlaw.make_controller("fl-pd", ablate=("A",)), step, duration=0.3)
    return full, ablated


def test_an_ablation_gets_its_own_colour_and_dash(flown):
    full, ablated = flown
    assert ablated.config["controller"] == full.config["controller"]  # both configured as fl-pd
    fl = _flights({"fl-pd (ideal)": full, "fl-pd-noA (ideal)": ablated})
    assert [f["color"] for f in fl] == [CONTROLLER_COLORS["fl-pd"], CONTROLLER_COLORS["fl-pd-noA"]]
    assert [f["dash"] for f in fl] == ["solid", "dashdot"]


def test_every_variant_the_paper_draws_has_a_colour_of_its_own_on_the_page(flown):
    """quadlaw paper labels its variants by their own names (configured as the registered
    controller); each needs an entry in CONTROLLER_COLORS, or the page draws it in its base's
    colour and line (pid-tilt was pid's red, solid)."""
    from quadlaw_experiments import definitions as D

    drawn = [v for v in D.VARIANTS if D.MODE_SEP not in v]  # the mode variants are rows, not lines
    assert "pid-tilt" in drawn and all(v in CONTROLLER_COLORS for v in drawn), [v for v in drawn if v not in CONTROLLER_COLORS]
    full, _ = flown
    fl = _flights({"pid (ideal)": full, "pid-tilt (ideal)": full})
    assert fl[0]["color"] != fl[1]["color"] and fl[1]["dash"] == "dashdot"


def test_the_3d_trails_keep_each_flights_dash(flown):
    """In the 3-D view a variant's trail is dash-dot and the rest solid, as in the signal panels."""
    from quadlaw.report.html import _flight_figure

    full, ablated = flown
    fig = _flight_figure(_flights({"fl-pd (ideal)": full, "fl-pd-noA (ideal)": ablated}), 400, 10)
    trails = {t["name"]: t["line"]["dash"] for t in fig["data"] if t["name"].endswith(" trail")}
    assert trails == {"fl-pd (ideal) trail": "solid", "fl-pd-noA (ideal) trail": "dashdot"}


def test_groups_keep_their_order_the_first_open_and_links_shown(flown, tmp_path):
    full, ablated = flown
    groups = {"fig4_step": {"fl-pd": full}, "fig5_step": {"fl-pd": full}, "ablation_circle": {"fl-pd-noA": ablated}}
    page = write_html_report(tmp_path / "r.html", groups, links={"REPORT.md: rules and verdicts": "REPORT.md"}).read_text()
    heads = re.findall(r'<details class="group" id="group-(\d)"( open)?><summary><h3>([^<]+)</h3>', page)
    assert heads == [("0", " open", "fig4_step"), ("1", "", "fig5_step"), ("2", "", "ablation_circle")]
    assert '<a href="#group-2">ablation_circle</a>' in page  # the contents line
    assert '<a href="REPORT.md">REPORT.md: rules and verdicts</a>' in page


def test_groups_read_on_demand_give_the_same_page_in_the_given_order(flown, tmp_path):
    """result_files() reads each group while its figures are built (one group in memory): the
    page is byte for byte the one of the results loaded at once; ordered() sets the groups'
    order as the paper's experiments do (fig. 4 first, the others after)."""
    from quadlaw.report.html import load_results, result_files

    full, ablated = flown
    for group, res in (("b_fig5", full), ("a_ablation", ablated), ("c_fig4", full)):
        (tmp_path / "data" / group).mkdir(parents=True)
        res.save(tmp_path / "data" / group / "fl-pd__ideal.npz")
    lazy = result_files(tmp_path / "data").ordered(["c_fig4", "b_fig5"])
    assert list(lazy) == ["c_fig4", "b_fig5", "a_ablation"]
    eager = load_results(tmp_path / "data")
    eager = {g: eager[g] for g in ["c_fig4", "b_fig5", "a_ablation"]}
    one = write_html_report(tmp_path / "lazy.html", lazy).read_bytes()
    two = write_html_report(tmp_path / "eager.html", eager).read_bytes()
    assert one == two


def test_the_paper_orders_groups_as_its_experiments():
    pytest.importorskip("quadlaw_experiments")
    from quadlaw_experiments import definitions as D

    names = [e.name for e in D.paper_experiments(False)]
    assert names[0].startswith("fig4") and names.index("ablation_circle_yaw") > names.index("fig8_sin_x")
