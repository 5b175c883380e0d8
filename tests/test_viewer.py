"""``swarmshape view``: the replay page in a real browser (Playwright driving Debian's Chromium)."""

from __future__ import annotations

import json
import os
import shutil

import numpy as np
import pytest

from swarmshape.cli import main
from swarmshape.record import load_run

pytest.importorskip("playwright")
CHROMIUM = os.environ.get("SWARMSHAPE_CHROMIUM") or shutil.which("chromium") or shutil.which("chromium-browser")
pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="no Chromium (Debian: apt install chromium)")


@pytest.fixture(scope="session")
def browser_type_launch_args(browser_type_launch_args):
    """Playwright cannot download its own browsers here: it drives the system's Chromium."""
    return {**browser_type_launch_args, "executable_path": CHROMIUM, "args": ["--no-sandbox"]}


@pytest.fixture(scope="module")
def page_file(tmp_path_factory):
    """A split-and-merge run among obstacles (regions, leaders, events), its replay page written."""
    out = tmp_path_factory.mktemp("view") / "run"
    assert main(["run", "ch6-split-rejoin-40", "--max-time", "12", "--out", str(out), "--no-plot", "--quiet",
                 "--view", "--no-open"]) == 0
    return out


@pytest.fixture
def viewer(page, page_file):
    errors = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.set_viewport_size({"width": 1200, "height": 800})
    page.goto((page_file / "replay.html").as_uri())
    page.wait_for_function("window.swarmViewer !== undefined")
    yield page
    assert errors == []


def test_the_page_is_the_runs_own_offline_file(page_file):
    html = (page_file / "replay.html").read_text()
    assert "http://" not in html and "https://" not in html  # nothing fetched: works offline
    assert "replay.html" in json.loads((page_file / ".swarmshape-run.json").read_text())["files"]


def test_play_scrub_step_and_the_event_list_change_the_frame(viewer):
    page = viewer
    assert page.evaluate("swarmViewer.frame") == 0
    page.click("#play")
    page.wait_for_function("swarmViewer.frame > 3")
    page.click("#play")  # pause
    assert not page.evaluate("swarmViewer.playing")
    frames = page.evaluate("swarmViewer.frames")
    page.fill("#scrub", str(frames // 2))
    page.dispatch_event("#scrub", "input")
    assert page.evaluate("swarmViewer.frame") == frames // 2
    page.click("#fwd")
    assert page.evaluate("swarmViewer.frame") == frames // 2 + 1
    page.keyboard.press("ArrowLeft")
    assert page.evaluate("swarmViewer.frame") == frames // 2
    split = page.locator("#events li", has_text="split").first
    t_event = float(split.get_attribute("data-t"))
    split.click()
    f = page.evaluate("swarmViewer.frame")
    assert page.evaluate(f"swarmViewer.time({f})") == pytest.approx(t_event, abs=0.06)
    assert "frame" in page.inner_text("#clock")


def test_agent_pixels_are_where_the_trajectory_puts_them(viewer, page_file):
    """Each agent of a frame, mapped by the page's fit of the arena, is drawn in its group's colour there."""
    page = viewer
    page.uncheck("#trails")
    page.uncheck("#regionsToggle")
    k = 40
    page.evaluate(f"swarmViewer.setFrame({k})")
    png = page.locator("#canvas").screenshot()
    import io

    from PIL import Image

    img = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)
    r = load_run(page_file)
    pos = r.frames["positions"][k]
    box = page.evaluate("[document.getElementById('canvas').width, document.getElementById('canvas').height]")
    assert img.shape[1] == box[0] and img.shape[0] == box[1]
    hits = 0
    for x, y in pos[:30]:
        cx, cy = page.evaluate(f"swarmViewer.toCanvas({float(x)}, {float(y)})")
        px = img[int(round(cy)) - 1:int(round(cy)) + 2, int(round(cx)) - 1:int(round(cx)) + 2].reshape(-1, 3)
        # an agent's colour: far from the white floor and the grey obstacles, saturated
        hits += bool(np.any((px.max(axis=1) - px.min(axis=1)) > 60))
    assert hits == 30
    # the page's mapping is the arena fitted into the canvas, y up: check it against the arena's corners
    (x0, y0), (x1, y1) = page.evaluate("[swarmViewer.toCanvas(0, 0), swarmViewer.toCanvas(40, 40)]")
    assert x1 > x0 and y1 < y0


def test_zoom_and_pan_move_the_view(viewer):
    page = viewer
    before = page.evaluate("swarmViewer.toCanvas(20, 20)")
    page.mouse.move(400, 300)
    page.mouse.wheel(0, -400)
    zoomed = page.evaluate("swarmViewer.toCanvas(30, 30)")
    page.mouse.down()
    page.mouse.move(450, 330)
    page.mouse.up()
    panned = page.evaluate("swarmViewer.toCanvas(30, 30)")
    assert panned[0] - zoomed[0] == pytest.approx(50, abs=1) and panned[1] - zoomed[1] == pytest.approx(30, abs=1)
    page.click("#fit")
    assert page.evaluate("swarmViewer.toCanvas(20, 20)") == pytest.approx(before)


def test_sensor_rays_are_drawn_on_demand(viewer):
    page = viewer
    page.evaluate("swarmViewer.setFrame(10)")
    plain = page.locator("#canvas").screenshot()
    page.check("#rays")
    assert page.locator("#canvas").screenshot() != plain


def test_view_refuses_a_directory_that_is_not_a_run(tmp_path, capsys):
    assert main(["view", str(tmp_path), "--no-open"]) == 2
    assert "not a swarmshape run directory" in capsys.readouterr().err
