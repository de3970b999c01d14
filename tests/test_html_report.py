"""report.html: a self-contained page (unit tests of the file), then the page in a real
headless browser (Debian's chromium and chromedriver through selenium; skipped with the reason
when either is absent). The browser test keeps a screenshot in tests/artifacts/report.png."""

from __future__ import annotations

import base64
import re
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest

import quadlaw
from quadlaw.errors import ParameterError
from quadlaw.references import Circle, Step
from quadlaw.report.flight import downsample_indices, flight_of
from quadlaw.report.html import load_results, write_html_report

ARTIFACTS = Path(__file__).resolve().parent / "artifacts"
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
CHROMEDRIVER = shutil.which("chromedriver")


@pytest.fixture(scope="module")
def groups(paper):
    step = {c: quadlaw.simulate(paper, c, Step(end=(2.0, 0, 0)), duration=2.0) for c in ("fl-pd", "pid")}
    circle = {"fl-pd": quadlaw.simulate(paper, "fl-pd", Circle(radius=1.0, frequency=0.25), duration=3.0)}
    return {"step": step, "circle": circle}


@pytest.fixture(scope="module")
def page(groups, tmp_path_factory):
    rows = [{"claim": "C1", "verdict": "supported"}, {"claim": "C2", "verdict": "not supported"}]
    metrics = [{"run": k, "rmse (m)": float(r.metrics["rmse"][0])} for g in groups.values() for k, r in g.items()]
    path = tmp_path_factory.mktemp("html") / "report.html"
    write_html_report(path, groups, {"Claims": rows, "Metrics": metrics}, title="test report", max_points=150)
    return path


def _figures(text: str) -> dict[str, dict]:
    from quadlaw.report.html import read_figures

    return read_figures(text)


def _length(v) -> int:
    if isinstance(v, dict) and "bdata" in v:
        return len(base64.b64decode(v["bdata"])) // np.dtype(v["dtype"]).itemsize
    return len(v)


def test_page_is_self_contained_small_and_has_every_figure(page):
    text = page.read_text()
    assert page.stat().st_size < 20e6
    assert not re.search(r'<script[^>]+src=|<link[^>]+href="?https?:', text)  # nothing fetched
    assert text.count("Plotly.newPlot") == 2 and len(re.findall(r"plotly\.js v\d", text)) <= 1  # embedded once
    figs = _figures(text)
    assert sorted(figs) == ["fl-0", "fl-1", "plotly-template", "sg-0", "sg-1"]
    assert 'class="verdict ok">supported<' in text and 'class="verdict bad">not supported<' in text
    for fig in figs.values():
        for trace in fig.get("data", []) if isinstance(fig.get("data"), list) else []:
            for k in ("x", "y", "z"):
                if k in trace:
                    assert _length(trace[k]) <= 150
    sig = figs["sg-0"]
    names = {t["name"] for t in sig["data"]}
    assert names == {"fl-pd", "pid", "reference"}
    assert len(sig["data"]) == 2 * 13 + 3  # 13 panels per flight, the reference on x, y, z
    fl = figs["fl-0"]
    assert len(fl["frames"]) == 120 and fl["layout"]["sliders"][0]["steps"][-1]["label"] == "2.00"


def test_slider_frames_move_the_vehicle_along_its_flight(groups, page):
    fl = _figures(page.read_text())["fl-1"]  # the circle
    moving = fl["quadlaw"]["moving"]
    body0, body_end = fl["frames"][0]["data"][0], fl["frames"][-1]["data"][0]
    assert fl["frames"][0]["traces"] == moving
    f = flight_of(groups["circle"]["fl-pd"])
    centre = np.array([body_end[k][1] for k in "xyz"])  # hub, centre, hub, gap, ...
    np.testing.assert_allclose(centre, f.position[-1], atol=2e-3)
    assert np.linalg.norm(centre - np.array([body0[k][1] for k in "xyz"])) > 0.5


def test_flight_geometry(groups):
    r = groups["step"]["fl-pd"]
    f = flight_of(r)
    arms = np.linalg.norm(f.rotors - f.position[:, None, :], axis=-1)
    np.testing.assert_allclose(arms, f.arm_drawn)
    thrust = np.linalg.norm(f.thrust_tip - f.position, axis=-1)
    np.testing.assert_allclose(np.median(thrust), 1.5 * f.arm_drawn, rtol=1e-6)
    # the thrust vector is b3: perpendicular to both arms
    b3 = f.thrust_tip - f.position
    for k in range(4):
        assert np.abs(np.einsum("si,si->s", b3, f.rotors[:, k] - f.position)).max() < 1e-9
    assert len(downsample_indices(10_001, 2000)) <= 2000 and len(downsample_indices(5, 2000)) == 5


def test_bad_input_is_refused(tmp_path, groups):
    with pytest.raises(ParameterError, match="results must be"):
        write_html_report(tmp_path / "r.html", [1, 2])
    with pytest.raises(ParameterError, match="max_points must be an int >= 2, got 1"):
        write_html_report(tmp_path / "r.html", groups["step"], max_points=1)
    with pytest.raises(ParameterError, match="a table must be"):
        write_html_report(tmp_path / "r.html", groups["step"], {"bad": 3})
    with pytest.raises(ParameterError, match="does not exist"):
        load_results(tmp_path / "missing")
    assert not (tmp_path / "r.html").exists()


def test_load_results_groups_by_folder(tmp_path, groups):
    groups["step"]["pid"].save(tmp_path / "data" / "exp1" / "pid__ideal.npz")
    groups["step"]["fl-pd"].save(tmp_path / "data" / "exp1" / "fl-pd__rotors.npz")
    loaded = load_results(tmp_path / "data")
    assert list(loaded) == ["exp1"] and sorted(loaded["exp1"]) == ["fl-pd (rotors)", "pid (ideal)"]


# -- in a real browser ----------------------------------------------------------------------------
def _driver():
    if not (CHROMIUM and CHROMEDRIVER):
        pytest.skip("chromium and chromedriver not found (Debian: apt-get install chromium chromium-driver); "
                    ".ci/run installs them")
    webdriver = pytest.importorskip("selenium.webdriver", reason="selenium is not installed (the test extra has it)")
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    for a in ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
              "--disable-background-networking", "--disable-component-update", "--disable-sync",
              "--enable-unsafe-swiftshader", "--window-size=1400,1100"):
        opts.add_argument(a)
    opts.add_argument(f"--user-data-dir={tempfile.mkdtemp(prefix='quadlaw-chromium-')}")
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    return webdriver.Chrome(service=Service(CHROMEDRIVER), options=opts)


def test_page_in_a_headless_browser(page):
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import WebDriverWait

    driver = _driver()
    try:
        t0 = time.perf_counter()
        driver.get(page.as_uri())
        WebDriverWait(driver, 60).until(lambda d: d.execute_script("return !!(window.quadlawReport||{}).ready"))
        load = time.perf_counter() - t0
        driver.execute_script("return window.quadlawReport.renderAll()")  # the lazily drawn signal plots
        WebDriverWait(driver, 60).until(
            lambda d: d.execute_script("return window.quadlawReport.rendered === window.quadlawReport.plots"))
        expected = driver.execute_script("return window.quadlawReport.plots")
        assert expected == 3  # the 3-D view and one signal figure per group
        assert len(driver.find_elements(By.CSS_SELECTOR, "div.js-plotly-plot")) == expected
        assert driver.execute_script("return document.querySelectorAll('#flight .gl-container canvas').length") >= 1
        from quadlaw.report.html import read_figures, trace_values

        stored = read_figures(page.read_text())["sg-0"]["data"]  # the rounded traces as integer steps
        drawn = driver.execute_script("return document.getElementById('sig-0').data.map(function(t){return [t.x, t.y];})")
        steps = [k for k, tr in enumerate(stored) if isinstance(tr["y"], dict) and "d" in tr["y"]]
        assert steps and len(drawn) == len(stored)
        trails = read_figures(page.read_text())["fl-0"]["data"]
        shown = driver.execute_script("return document.getElementById('flight').data.map(function(t){return t.x;})")
        stepped = [k for k, tr in enumerate(trails) if isinstance(tr.get("x"), dict) and "d" in tr["x"]]
        assert stepped  # the 3-D view's trails too
        for k in stepped:
            np.testing.assert_allclose(np.array(shown[k], dtype=float), trace_values(trails[k]["x"]), rtol=1e-12)
        for k in steps:  # the page's script adds the steps up as trace_values does
            np.testing.assert_allclose(np.array(drawn[k][1], dtype=float), trace_values(stored[k]["y"]), rtol=1e-12)
            if isinstance(stored[k].get("x"), dict) and "d" in stored[k]["x"]:
                np.testing.assert_allclose(np.array(drawn[k][0], dtype=float), trace_values(stored[k]["x"]), rtol=1e-12)

        read = "var d=document.getElementById('flight'), i=window.quadlawReport.moving[0]; return [d.data[i].x, d.data[i].y, d.data[i].z];"
        before = driver.execute_script(read)
        driver.execute_script("document.getElementById('flight').scrollIntoView()")
        rail = driver.find_element(By.CSS_SELECTOR, "#flight .slider-rail-touch-rect")
        w = rail.size["width"]
        ActionChains(driver).move_to_element_with_offset(rail, int(w * 0.3), 0).click().perform()  # 80 % of the way
        WebDriverWait(driver, 10).until(lambda d: d.execute_script(read) != before)
        after = driver.execute_script(read)
        moved = np.hypot(after[0][1] - before[0][1], after[1][1] - before[1][1])
        assert moved > 0.5  # the vehicle's centre moved along the 2 m step
        active = driver.execute_script("return document.getElementById('flight').layout.sliders[0].active")
        assert 0.6 * 120 < active < 120  # the slider is where it was clicked

        ARTIFACTS.mkdir(exist_ok=True)
        shot = ARTIFACTS / "report.png"
        driver.save_screenshot(str(shot))
        print(f"\nreport.html: {page.stat().st_size} bytes, loaded in {load:.2f} s; screenshot {shot}")
        errors = [e for e in driver.get_log("browser") if e["level"] == "SEVERE"]
        assert errors == [], errors
    finally:
        driver.quit()


def test_a_page_over_the_size_limit_is_rebuilt_with_fewer_points(groups, tmp_path, monkeypatch):
    import quadlaw.report.html as H

    full = write_html_report(tmp_path / "full.html", groups)
    size = full.stat().st_size
    figures = sum(len(b) for b in re.findall(r'<script type="application/gzip" id="(?:fl|sg)-\d+">(.*?)</script>',
                                              full.read_text(), re.DOTALL))
    limit = size - figures // 2  # half the figures' bytes must go
    monkeypatch.setattr(H, "MAX_PAGE_BYTES", limit)
    small = write_html_report(tmp_path / "small.html", groups)
    assert small.stat().st_size <= limit < size
    points = [int(re.search(r"at most (\d+) points per trace", p.read_text()).group(1)) for p in (full, small)]
    assert H.MIN_SHRUNK_POINTS <= points[1] < points[0]
    assert set(_figures(small.read_text())) == set(_figures(full.read_text()))  # every figure still there
