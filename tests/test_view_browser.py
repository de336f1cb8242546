"""The viewer's page in a real headless Chromium (issue 17): loaded from a file with no network,
no console error, every layer present and toggling, a click on a known node showing its id, the
screenshot agreeing with the camera's projection of known points (computed here from the
camera's matrices, not by three.js), and a 1024 x 768 tablet with touch events.

Skipped only when no Chromium is installed (``make test`` installs Debian's ``chromium``); in CI
(``CI`` set) a missing browser is a failure."""

from __future__ import annotations

import io
import math
import os
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
from view_browser import Browser, find_chromium  # noqa: E402
from view_project import REPORT_NODES, make_project  # noqa: E402

from egg.view import run_view  # noqa: E402

CHROMIUM = find_chromium()
if CHROMIUM is None:
    if os.environ.get("CI"):
        raise RuntimeError("no chromium found; CI must run the browser tests (apt-get install chromium)")
    pytest.skip("no chromium found (install Debian's chromium, or set EGG_CHROMIUM)", allow_module_level=True)

LAYERS = ("surface", "members", "plane", "sim", "supports", "fab", "report")


@pytest.fixture(scope="module")
def project(tmp_path_factory):
    folder = tmp_path_factory.mktemp("view-browser")
    design = make_project(folder)
    return design, run_view(folder)


@pytest.fixture(scope="module")
def browser():
    b = Browser(CHROMIUM)
    yield b
    b.close()


@pytest.fixture
def page(browser, project):
    """The page freshly loaded at 1024 x 768 (desktop)."""
    browser.errors.clear()
    browser.open(project[1])
    browser.wait_for("window.eggView && window.eggView.ready")
    return browser


def only(b: Browser, *keep: str) -> None:
    for key in LAYERS:
        b.eval(f"eggView.setLayer({key!r}, {str(key in keep).lower()})")


def pixels(b: Browser) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(b.screenshot())).convert("RGB")).astype(int)


def project_point(m: dict, p) -> tuple[float, float]:
    """CSS px of a point from the camera's projection and view matrices (column-major 4x4, as
    WebGL stores them): clip = P V (x, y, z, 1); px = (ndc_x + 1) / 2 W, (1 - ndc_y) / 2 H."""
    P = np.array(m["projection"]).reshape(4, 4).T
    V = np.array(m["view"]).reshape(4, 4).T
    clip = P @ V @ np.append(np.asarray(p, float), 1.0)
    ndc = clip[:3] / clip[3]
    return (ndc[0] + 1) / 2 * m["width"], (1 - ndc[1]) / 2 * m["height"]


def test_page_loads_from_file_without_errors_and_has_every_layer(page):
    layers = page.eval("eggView.layers()")
    assert set(layers) == set(LAYERS)
    assert all(v["visible"] and v["objects"] > 0 for v in layers.values())
    assert page.eval("location.protocol") == "file:"
    assert page.eval("performance.getEntriesByType('resource').filter(e => !e.name.startsWith('data:')).length") == 0
    assert page.errors == []


def test_layers_toggle_from_their_checkboxes(page):
    before = pixels(page)
    for key in LAYERS:
        box = page.eval(f"(() => {{ const r = document.querySelector('input[data-layer={key}]').getBoundingClientRect();"
                        " return [r.x + r.width / 2, r.y + r.height / 2]; })()")
        page.click(*box)
        assert page.eval(f"eggView.layers().{key}.visible") is False, key
    assert page.eval("Object.values(eggView.layers()).some(l => l.visible)") is False
    empty = pixels(page)
    assert (np.abs(empty - before).sum(axis=2) > 30).mean() > 0.02  # the drawing went away
    page.eval("eggView.setLayer('members', true)")
    assert page.eval("document.querySelector('input[data-layer=members]').checked") is True
    assert page.errors == []


def test_a_click_on_a_known_node_shows_its_id(page, project):
    design = project[0]
    only(page, "members", "surface")
    c = design.connection_by_id[12]
    x, y, _ = page.eval(f"eggView.project({list(map(float, c.point))})")
    page.click(x, y)
    assert page.eval("document.getElementById('info-title').textContent") == "connection 12"
    assert "12" in page.eval("document.getElementById('info-table').textContent")
    # a member, clicked midway between two of its connections
    m = design.members[0]
    a, b = (design.connection_by_id[k].point for k in m.connections[1:3])
    mid = m.surface[np.argmin(np.linalg.norm(m.surface - (a + b) / 2, axis=1))]
    page.click(*page.eval(f"eggView.project({list(map(float, mid))})")[:2])
    assert page.eval("eggView.selected().id") == f"member {m.id}"
    # a report node: its verdict
    only(page, "report")
    off = next(k for k, (v, _) in REPORT_NODES.items() if v == "off")
    measured = design.connection_by_id[off].point + np.array(REPORT_NODES[off][1])
    page.click(*page.eval(f"eggView.project({list(map(float, measured))})")[:2])
    sel = page.eval("eggView.selected()")
    assert sel["info"]["connection"] == off and sel["info"]["verdict"] == "off"
    assert page.errors == []


def test_screenshot_agrees_with_the_projection_of_known_points(page, project):
    design = project[0]
    only(page, "supports")
    page.eval("document.getElementById('ids').click()")  # no id labels over the nodes
    page.eval("document.getElementById('panel').classList.add('collapsed')")
    m = page.eval("eggView.matrices()")
    img = pixels(page)
    teal = np.array([0x0b, 0x72, 0x85])
    background = np.array([0xf4, 0xf5, 0xf7])
    seen = 0
    for s in design.supports:
        x, y = project_point(m, s.point)
        assert np.allclose(page.eval(f"eggView.project({list(map(float, s.point))})")[:2], (x, y), atol=0.5)
        if not (300 < x < 1016 and 8 < y < 640):
            continue  # under the panel or the legend
        patch = img[int(round(y)) - 1:int(round(y)) + 2, int(round(x)) - 1:int(round(x)) + 2].reshape(-1, 3)
        assert np.abs(patch - teal).sum(axis=1).min() < 40, (s.connection, x, y, patch)
        seen += 1
    assert seen >= 3
    # far from every support: the background
    pts = np.array([project_point(m, s.point) for s in design.supports])
    probe = next((px, py) for px in range(320, 1000, 40) for py in range(40, 600, 40)
                 if np.min(np.hypot(pts[:, 0] - px, pts[:, 1] - py)) > 120)
    assert np.abs(img[probe[1], probe[0]] - background).sum() < 12
    assert page.errors == []


def test_tablet_1024x768_with_touch_rotate_pinch_and_tap(browser, project):
    design, path = project
    browser.errors.clear()
    browser.open(path, 1024, 768, touch=True)
    browser.wait_for("window.eggView && window.eggView.ready")
    assert browser.eval("matchMedia('(pointer: coarse)').matches") is True
    assert "width=device-width" in browser.eval("document.querySelector('meta[name=viewport]').content")
    assert browser.eval("[document.documentElement.scrollWidth, document.documentElement.scrollHeight]") == [1024, 768]
    state = browser.eval("eggView.controlsState()")
    dist0 = math.dist(state["position"], state["target"])
    # one finger: the camera turns about the target, at the same distance
    browser.touch("touchStart", [(600, 400)])
    for k in range(1, 9):
        browser.touch("touchMove", [(600 + 20 * k, 400)])
    browser.touch("touchEnd", [])
    turned = browser.eval("eggView.controlsState()")
    assert math.dist(turned["position"], state["position"]) > 0.05 * dist0
    assert math.dist(turned["position"], turned["target"]) == pytest.approx(dist0, rel=1e-3)
    # two fingers apart: zoom in
    browser.touch("touchStart", [(560, 400), (640, 400)])
    for k in range(1, 9):
        browser.touch("touchMove", [(560 - 15 * k, 400), (640 + 15 * k, 400)])
    browser.touch("touchEnd", [])
    zoomed = browser.eval("eggView.controlsState()")
    assert math.dist(zoomed["position"], zoomed["target"]) < 0.8 * dist0
    # a tap on a node shows it
    only(browser, "members")
    browser.eval("eggView.fit(true)")
    c = design.connection_by_id[7]
    x, y, _ = browser.eval(f"eggView.project({list(map(float, c.point))})")
    browser.touch("touchStart", [(x, y)])
    browser.touch("touchEnd", [])
    assert browser.wait_for("eggView.selected() && eggView.selected().id") == "connection 7"
    assert browser.errors == []


def test_a_design_alone_without_its_mesh_still_makes_a_working_page(browser, tmp_path):
    make_project(tmp_path, n_members=4, fab_too=False, sim_too=False, report_too=False)
    (tmp_path / "cylinder-R0.35.ply").unlink()
    path = run_view(tmp_path)
    browser.errors.clear()
    browser.open(path)
    browser.wait_for("window.eggView && window.eggView.ready")
    assert set(browser.eval("eggView.layers()")) == {"members", "plane", "supports"}
    assert set(browser.eval("eggView.missing()")) == {"surface", "sim", "fab", "report"}
    assert browser.eval("document.querySelectorAll('input[data-missing]:disabled').length") == 4
    assert "no surface layer" in browser.eval("document.getElementById('notes').textContent")
    assert browser.errors == []
