"""The web viewer in a real browser: serve, view --web, headless Chromium, a screenshot.

Debian's ``chromium`` (``.ci/run`` installs it) driven by Playwright. Without a chromium this
test skips, unless ``ZENSTAGE_REQUIRE_BROWSER=1`` (CI sets it), when it fails. Rerun's web
viewer takes tens of seconds to start on a 2-core machine with software rendering.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time

import numpy as np
import pytest
from conftest import ROOT, WORLDS, run_cli
from serverfix import free_port, server_fixture  # noqa: F401

pytestmark = pytest.mark.slow  # a real browser

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
#: Rerun's web viewer: how long to wait for it to draw (s)
LOAD_S = 150


def _browser():
    if CHROMIUM is None:
        if os.environ.get("ZENSTAGE_REQUIRE_BROWSER") == "1":
            pytest.fail("no chromium (apt-get install chromium), and ZENSTAGE_REQUIRE_BROWSER=1")
        pytest.skip("no chromium here")
    return pytest.importorskip("playwright.sync_api")


#: what S1 looks like in the viewer: its walls (Stage's gray30) and its goal zone (green)
WALL_RGB, GOAL_RGB = (77, 77, 77), (0, 200, 0)
#: pixels of each that say the world is drawn. Rerun lays its views out by itself, and the
#: world's view shrinks when more views come up: 8,915 wall and 405 goal pixels here, 2,741 and
#: 61 in one CI run; the loading screen has none of either.
WALL_PX, GOAL_PX = 1000, 25


def _drawn(png: bytes) -> tuple[int, int]:
    """Pixels of wall colour and of goal colour in a screenshot (Rerun's loading screen, a
    logo on an empty page, has neither)."""
    import cv2

    img = cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_COLOR)[:, :, ::-1].astype(int)
    wall = int((np.abs(img - WALL_RGB).sum(axis=2) < 30).sum())
    goal = int((np.abs(img - GOAL_RGB).sum(axis=2) < 60).sum())
    return wall, goal


def test_the_web_viewer_shows_the_world(server, tmp_path):
    pw = _browser()
    srv = server(str(WORLDS / "s1.world"), "--quit-time", "30")
    web, grpc = free_port(), free_port()
    viewer = subprocess.Popen(
        [sys.executable, "-m", "zenstage.tools.cli", "view", "--connect", srv.endpoint, "--web",
         "--web-port", str(web), "--grpc-port", str(grpc)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        first = viewer.stdout.readline()
        assert first.startswith("zenstage view: open http://127.0.0.1:"), first
        url = first.split("open ", 1)[1].split(" ", 1)[0]
        assert viewer.stdout.readline().startswith("zenstage view: watching s1")
        r = run_cli("run", "client/examples/wander.py", "--connect", srv.endpoint, timeout=60)
        assert r.returncode == 0, r.stderr
        shot = tmp_path / "viewer.png"
        with pw.sync_playwright() as p:
            b = p.chromium.launch(
                executable_path=CHROMIUM, args=["--no-sandbox", "--enable-unsafe-swiftshader"]
            )
            page = b.new_page(viewport={"width": 1280, "height": 800})
            page.goto(url)
            deadline = time.monotonic() + LOAD_S
            wall = goal = 0
            while time.monotonic() < deadline:
                time.sleep(5)
                wall, goal = _drawn(page.screenshot(path=str(shot)))
                if wall > WALL_PX and goal > GOAL_PX:
                    break
            b.close()
        drawn = wall > WALL_PX and goal > GOAL_PX
        assert drawn, f"no world drawn ({wall} wall, {goal} goal pixels)"
        if os.environ.get("ZENSTAGE_SAVE_SCREENSHOT"):  # the README's picture
            shutil.copy(shot, ROOT / "docs" / "viewer.png")
    finally:
        viewer.terminate()
        viewer.wait(10)
