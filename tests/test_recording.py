"""Record and replay at the wire: a seeded run kept in MCAP, played again, the same bytes."""

from __future__ import annotations

import threading
from pathlib import Path

import pytest
from conftest import WORLDS, run_cli
from serverfix import free_port, server_fixture  # noqa: F401
from zenstage.proxies import wire
from zenstage.tools.viewing import recording

pytestmark = pytest.mark.slow  # a server, a run and a recording each

S1 = str(WORLDS / "s1.world")


def _recorder(endpoint: str, out: Path) -> tuple[threading.Thread, threading.Event, dict]:
    stop, ready, res = threading.Event(), threading.Event(), {}

    def go() -> None:
        res.update(recording.record(endpoint, out, stop=stop, ready=ready, duration=60))

    t = threading.Thread(target=go, daemon=True)
    t.start()
    assert ready.wait(30)  # generous: it connects and asks for the scene first
    return t, stop, res


def _poses(msgs) -> list[tuple[int, list]]:
    out = []
    for key, ns, payload in msgs:
        if key.endswith("/r0/bundle"):
            b = wire.unpack(payload)
            pos = next(body["pos"] for i, _, body in b["devices"] if i == "position2d")
            out.append((ns, pos))
    return out


def test_a_recorded_run_replays_to_the_same_bytes(server, tmp_path):
    srv = server(S1, "--quit-time", "6")
    first = tmp_path / "run.mcap"
    t, _, res = _recorder(srv.endpoint, first)
    r = run_cli("run", "client/examples/wander.py", "--connect", srv.endpoint, "--seed", "3",
                timeout=60)  # fmt: skip
    assert r.returncode == 0, r.stderr
    t.join(30)  # the recorder stops at the episode's end
    assert not t.is_alive() and res["messages"] > 0
    msgs = recording.read(first)
    keys = {k for k, _, _ in msgs}
    assert {"s1/r0/bundle", "s1/sim/clock", "s1/r0/ready"} <= keys, keys
    poses = _poses(msgs)
    assert len(poses) >= 60 and poses[-1][0] == 6 * recording.NS  # every step to quit_time
    assert poses[-1][1] != poses[0][1]  # the robot moved

    # play it again, as fast as possible, and record what a passive client receives
    ep = f"tcp/127.0.0.1:{free_port()}"
    second = tmp_path / "again.mcap"
    player = threading.Thread(
        target=recording.replay, args=(first, ep, 0.0, 20.0), kwargs={"log": lambda *_: None}
    )
    player.start()
    t2, stop2, _ = _recorder(ep, second)
    player.join(60)
    t2.join(30)  # it stops at the replayed episode's end, with all of it (stopping it sooner
    stop2.set()  # could cut off the last samples in flight)
    t2.join(10)
    again = recording.read(second)
    assert [(k, n, p) for k, n, p in again] == [(k, n, p) for k, n, p in msgs]
    assert _poses(again) == poses  # bit for bit


def test_a_truncated_recording_is_one_line_naming_the_file(server, tmp_path):
    srv = server(S1, "--quit-time", "2")
    out = tmp_path / "run.mcap"
    t, _, _ = _recorder(srv.endpoint, out)
    run_cli("run", "client/examples/wander.py", "--connect", srv.endpoint, timeout=60)
    t.join(30)
    data = out.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    r = run_cli("replay", str(cut), "--wait", "0")
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert f"{cut}: not a complete MCAP recording (broken after " in r.stderr
    r = run_cli("replay", str(tmp_path / "none.mcap"))
    assert r.returncode == 2 and "none.mcap: no such file" in r.stderr
