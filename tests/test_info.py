"""``zenstage info WORLD``: each robot's devices with their indices and poses, and the
controller writer's page (``docs/controllers.md``) that shows it for the bundled robots."""

from __future__ import annotations

import argparse

import pytest
from conftest import ROOT, STAGE_WORLDS, WORLDS
from zenstage.server.sim import world as world_mod
from zenstage.tools import info

DOC = ROOT / "docs" / "controllers.md"


def _lines(world: str) -> list[str]:
    return info.describe(world_mod.load(str(world)))


def _rows(lines: list[str], device: str) -> list[list[str]]:
    """The element rows (index first) printed under ``device``."""
    start = next(k for k, ln in enumerate(lines) if ln.lstrip().startswith(device + " "))
    rows = []
    for ln in lines[start + 1 :]:
        if not ln.startswith("      "):
            break
        cols = ln.split()
        if cols and cols[0].isdigit():
            rows.append(cols)
    return rows


@pytest.mark.parametrize(("world", "name"), [("s1.world", "s1"), ("training.world", "training")])
def test_the_controllers_page_shows_what_info_prints_now(world, name):
    """The page's blocks are ``zenstage info``'s output; rerun it when a robot changes."""
    text = "\n".join(_lines(WORLDS / world))
    assert f"worlds/{world}: {text}\n" in DOC.read_text(encoding="utf-8"), (
        f"docs/controllers.md: paste the output of zenstage info worlds/{world}"
    )
    assert "docs/controllers.md" in (ROOT / "README.md").read_text(encoding="utf-8")


def test_the_pioneer_sonars_in_players_order():
    lines = _lines(WORLDS / "s1.world")
    devices = [ln.split()[0] for ln in lines if ln.startswith("  ") and ln[2] != " "]
    assert devices == ["position2d:0", "ranger:0", "blobfinder:0"]
    sonar = _rows(lines, "ranger:0")
    assert [int(r[0]) for r in sonar] == list(range(16))
    heading = {int(r[0]): float(r[3]) for r in sonar}
    assert heading[0] == 90.0 and heading[7] == -90.0 and heading[15] == 90.0
    assert (heading[3], heading[4]) == (10.0, -10.0)
    assert [r[-1] for r in sonar[:8]] == [
        "left", "front-left", "front-left", "front", "front", "front-right", "front-right", "right"
    ]  # fmt: skip
    assert "id 0 blue (0x0000ff)" in "\n".join(lines)


def test_the_epuck_ir_sensors_clockwise_from_the_front_right():
    lines = _lines(WORLDS / "training.world")
    ir = _rows(lines, "ranger:0")
    assert [r[-1] for r in ir] == [
        "front", "front-right", "right", "rear-right", "rear-left", "left", "front-left", "front"
    ]  # fmt: skip
    text = "\n".join(lines)
    assert "raw values, higher = closer: 4095 at 0 m" in text
    assert "diffwheels:0" in text and "camera:0 epuck_camera: image 52 x 39 px RGB" in text


def test_a_laser_is_one_element_with_a_reading_per_ray():
    text = "\n".join(_lines(STAGE_WORLDS / "simple.world"))
    assert "ranger:1 sicklaser: 1 element," in text
    assert "180 ranges (m), bearings -90.0 to 90.0 deg" in text


@pytest.mark.parametrize(
    ("heading", "word"),
    [(0, "front"), (45, "front-left"), (-90, "right"), (135, "rear-left"), (180, "rear"),
     (-170, "rear"), (-135, "rear-right"), (270, "right")],
)  # fmt: skip
def test_looks(heading, word):
    assert info.looks(heading) == word


def test_info_main_prints_the_world_first(capsys):
    args = argparse.Namespace(world=str(WORLDS / "duo.world"), seed=0)
    assert info.main(args) == 0
    out = capsys.readouterr().out
    assert out.startswith(f'{args.world}: "duo", 2 robots')
    assert "robot r0 (p3dx)" in out and "robot r1 (p3dx)" in out
