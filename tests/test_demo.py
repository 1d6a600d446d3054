"""The README's main job: a real server and a controller over Zenoh, an outcome and a picture."""

from __future__ import annotations

from conftest import run_cli


def test_demo_runs_server_and_controller_and_writes_picture(tmp_path):
    out = tmp_path / "trail.png"
    r = run_cli("demo", "--steps", "40", "-o", str(out), timeout=120)
    assert r.returncode == 0, r.stderr
    first = r.stdout.splitlines()[0]
    assert first.startswith("demo: s1.world: running after 4.0 s sim time (40 steps")
    assert "over Zenoh" in first and "collisions" in first
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
