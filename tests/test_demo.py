"""The README's main job: a real server, the STL Pioneer over Zenoh, an outcome and a picture."""

from __future__ import annotations

import pytest
from conftest import run_cli

pytestmark = pytest.mark.slow  # each runs the demo end to end (a server and a whole run)


def test_demo_runs_server_and_stl_pioneer_and_writes_picture(tmp_path):
    out = tmp_path / "trail.png"
    r = run_cli("demo", "--steps", "40", "-o", str(out), timeout=120)
    assert r.returncode == 0, r.stderr
    first = r.stdout.splitlines()[0]
    assert first.startswith("demo: s1.world: stopped at 4.0 s sim time, ")
    assert "(pioneer r0, idiotypic, genome epuck-evolved.txt, 40 cycles" in first
    assert "over Zenoh" in first and "collisions" in first
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_demo_with_a_missing_genome_is_one_line(tmp_path):
    r = run_cli("demo", "--genome", str(tmp_path / "none.txt"), "-o", str(tmp_path / "x.png"))
    assert r.returncode == 2
    assert r.stderr.strip().endswith("none.txt: no such file") and r.stderr.count("\n") == 1


def test_demo_records_the_world_and_the_mind(tmp_path):
    pytest.importorskip("rerun")
    from collections import Counter

    from rerun.chunk import RrdReader

    rrd = tmp_path / "demo.rrd"
    r = run_cli("demo", "--steps", "40", "-o", str(tmp_path / "t.png"), "--record", str(rrd),
                timeout=120)  # fmt: skip
    assert r.returncode == 0, r.stderr
    rows = Counter()
    for ch in RrdReader(str(rrd)).stream():
        rows[ch.entity_path] += ch.num_rows
    assert rows["/world/walls"] == 1 and rows["/mind/r0/antigen"] == 40
    assert rows["/world/robots/r0/pose"] >= 39  # the last step may end with the client


def test_the_showcase_reaches_the_goal_with_its_default_seed(tmp_path):
    # the README's first command: the idiotypic Pioneer, the shipped genome, S1, seed 1
    r = run_cli("demo", "-o", str(tmp_path / "trail.png"), timeout=300)
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines()[0].startswith("demo: s1.world: goal at "), r.stdout
