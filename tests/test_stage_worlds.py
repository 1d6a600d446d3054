"""Constructs that Stage's own world files use, read the way Stage reads them.

``tests/data/stage/`` holds Stage's ``roomba.world`` and ``irobot.inc`` verbatim, and a small
world with ``color "random"`` and ``name 1``. Stage finds ``map.inc`` and ``bitmaps/cave.png``
through ``STAGEPATH``; so does zenstage, here pointed at ``../shared/stage-worlds/``.
"""

from __future__ import annotations

import math
import os
import subprocess
from pathlib import Path

import pytest
from conftest import STAGE_WORLDS
from serverfix import ZENSTAGE
from zenstage.proxies import BumperProxy, PlayerClient, Position2dProxy
from zenstage.server.service.inprocess import InProcessTransport
from zenstage.server.sim import world
from zenstage.server.sim.worldfile import WorldFileError

DATA = Path(__file__).resolve().parent / "data" / "stage"
ROOMBA = DATA / "roomba.world"
CONSTRUCTS = DATA / "constructs.world"


@pytest.fixture
def stagepath(monkeypatch):
    monkeypatch.setenv("STAGEPATH", str(STAGE_WORLDS))


def test_roomba_world_loads_through_stagepath(stagepath) -> None:
    w = world.load(str(ROOMBA), 0)
    # irobot.inc gives size four values; Stage reads three, and so do we (with a warning)
    assert [str(x) for x in w.wf.warnings] == [
        f"{DATA / 'irobot.inc'}:28: warning: 'size' has 4 values; only the first 3 are used"
    ]
    assert [(m.name, m.kind) for m in w.models] == [
        ("cave", "model"),
        ("r0", "position"),
        ("r0.bumper:0", "bumper"),
    ]
    r0 = w.by_name["r0"]
    assert r0.pose2d == pytest.approx((-6.946, -6.947, math.radians(45.0)))
    (bumpers,) = w.of_kind["bumper"]
    assert [b.length for b in bumpers.bumpers] == [0.33, 0.33]
    assert [math.degrees(b.pose[-1]) for b in bumpers.bumpers] == pytest.approx([45.0, -45.0])
    assert w.by_name["cave"].entity.read_string("bitmap", "") == "bitmaps/cave.png"


def test_roomba_drives_and_serves_its_bumpers(stagepath) -> None:
    c = PlayerClient(transport=InProcessTransport(world.load(str(ROOMBA), 0)))
    pos, bump = Position2dProxy(c, 0), BumperProxy(c, 0)
    c.Read()
    x0, y0 = pos.GetXPos(), pos.GetYPos()
    for _ in range(20):
        pos.SetSpeed(0.3, 0.0)
        c.Read()
    moved = math.hypot(pos.GetXPos() - x0, pos.GetYPos() - y0)
    assert moved == pytest.approx(0.3 * 19 * 0.1, abs=0.05)
    assert bump.GetCount() == 2 and bump.GetPose(1).length == pytest.approx(0.33)


def test_without_stagepath_the_missing_include_is_one_line(monkeypatch) -> None:
    monkeypatch.delenv("STAGEPATH", raising=False)
    with pytest.raises(WorldFileError) as e:
        world.load(str(ROOMBA), 0)
    msg = str(e.value)
    assert msg.startswith(f'{ROOMBA}:6:9: cannot open include file "map.inc" (looked for ')
    assert "\n" not in msg


@pytest.mark.slow
def test_roomba_renders_from_the_command_line(tmp_path) -> None:
    env = dict(os.environ, STAGEPATH=str(STAGE_WORLDS))
    out = tmp_path / "roomba.png"
    r = subprocess.run(
        [*ZENSTAGE, "render", str(ROOMBA), "-o", str(out)],
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
    )
    assert r.returncode == 0, r.stderr
    assert out.stat().st_size > 1000
    assert "Traceback" not in r.stderr


def test_numbers_as_names_and_random_colours() -> None:
    w = world.load(str(CONSTRUCTS), 0)
    assert [str(x) for x in w.wf.warnings] == []
    names = [m.name for m in w.models]
    assert names[:3] == ["1", "2", "three"]  # Stage reads an unquoted number's text
    colours = [m.color for m in w.models]
    assert all(0.0 <= v <= 1.0 for c in colours for v in c)
    assert len(set(colours)) == len(colours)  # one colour per model ...
    again = world.load(str(CONSTRUCTS), 5)
    assert [m.color for m in again.models] == colours  # ... the same at every load and seed


@pytest.mark.slow
def test_stages_three_benchmark_worlds_load_and_run(tmp_path) -> None:
    """``zenstage bench stage``'s worlds, unpacked from the anchor's Stage tarball: simple
    (2 Pioneers with sonar and laser), cave (100 fancy Pioneers) and hospital (1,000 IR
    robots) load and step with every robot moving and every ranger cast."""
    from zenstage.tools.bench import stage

    root = stage.unpack(str(tmp_path))
    want = {"simple": (2, 392), "cave": (100, 19_600), "hospital": (1000, 12_000)}
    for name, rel in stage.STAGE_WORLDS.items():
        c = stage._case(root / rel, 2)
        assert (c["robots"], c["rays_per_step"]) == want[name], name
        assert c["x_real_time"] > 0 and c["baseline_1_thread_x_real_time"] > 0
