"""The Rerun view: what a recording of a world holds, read back from the .rrd file."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest
from conftest import ROOT, WORLDS, run_cli
from serverfix import server_fixture  # noqa: F401
from zenstage.proxies import wire
from zenstage.server.service.devices import DeviceServer
from zenstage.server.sim import world as world_mod

rr = pytest.importorskip("rerun")
from rerun.chunk import RrdReader  # noqa: E402
from zenstage.tools.viewing import view  # noqa: E402

STEPS = 30


def _read(path) -> tuple[Counter, dict]:
    rows, last = Counter(), {}
    for ch in RrdReader(str(path)).stream():
        rows[ch.entity_path] += ch.num_rows
        last[ch.entity_path] = ch.to_record_batch()
    return rows, last


def test_a_world_logs_its_scene_once_and_every_step(tmp_path):
    w = world_mod.load(str(WORLDS / "s1.world"), 1)
    dev = DeviceServer(w, "s1")
    out = tmp_path / "s1.rrd"
    rec = rr.RecordingStream("zenstage-test")
    rec.save(str(out))
    log = view.RerunLog(rec)
    log.log_scene(wire.unpack(dev.sim_request(wire.SIM_SCENE, wire.pack({}))))
    w.set_speed("r0", 0.3, 0.0, 0.4)
    for _ in range(STEPS):
        w.step()
        log.log_step("r0", wire.unpack(dev.robot_data("r0", False)[1]))
    rec.flush()
    rec.disconnect()
    rows, last = _read(out)
    for once in ("/world/walls", "/world/goals", "/world/info"):
        assert rows[once] == 1, once
    for every in ("/world/robots/r0/body", "/world/robots/r0/pose", "/world/robots/r0/ranger0",
                  "/cameras/r0/blobfinder0", "/episode/time"):  # fmt: skip
        assert rows[every] == STEPS, (every, rows[every])
    # the last step's sonar rays are as long as the last readings, from where the robot is
    strips = last["/world/robots/r0/ranger0"].column("LineStrips2D:strips")[-1].as_py()
    seg = np.asarray(strips, dtype=float)
    lengths = np.hypot(*(seg[:, 1] - seg[:, 0]).T)
    ranges = w.ranger_reading(w.by_name["r0.ranger:0"]).ranges
    assert len(seg) == 16 and np.allclose(lengths, ranges, atol=1e-5)
    x, y, _ = w.poses[0]  # rays start on the body (y negated: Rerun's 2-D views point y down)
    assert np.all(np.hypot(seg[:, 0, 0] - x, seg[:, 0, 1] + y) < 0.3)
    walls = last["/world/walls"].column("LineStrips2D:strips")[0].as_py()
    assert len(walls) == len(w.scene.ray_segments()[0].edges)


@pytest.mark.slow
def test_view_saves_a_live_server_run(server, tmp_path):
    srv = server(str(WORLDS / "s1.world"), "--quit-time", "5")
    out = tmp_path / "live.rrd"
    import subprocess
    import sys

    viewer = subprocess.Popen(
        [sys.executable, "-m", "zenstage.tools.cli", "view", "--connect", srv.endpoint,
         "--save", str(out), "--duration", "15"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    assert viewer.stdout.readline().startswith("zenstage view: watching s1")
    r = run_cli("run", "client/examples/wander.py", "--connect", srv.endpoint, timeout=60)
    assert r.returncode == 0, r.stderr
    o, e = viewer.communicate(timeout=60)
    assert viewer.returncode == 0, e
    rows, _ = _read(out)
    assert rows["/world/walls"] == 1 and rows["/world/robots/r0/pose"] >= 40, rows


@pytest.mark.slow
def test_view_without_a_server_is_one_line(tmp_path):
    r = run_cli("view", "--connect", "tcp/127.0.0.1:9", "--save", str(tmp_path / "x.rrd"),
                "--timeout", "1")  # fmt: skip
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert "tcp/127.0.0.1:9" in r.stderr


@pytest.mark.slow
def test_view_of_a_replayed_recording(server, tmp_path):
    import threading

    from serverfix import free_port
    from zenstage.tools.viewing import recording

    srv = server(str(WORLDS / "s1.world"), "--quit-time", "4")
    mcap = tmp_path / "run.mcap"
    stop, ready, res = threading.Event(), threading.Event(), {}
    t = threading.Thread(
        target=lambda: res.update(recording.record(srv.endpoint, mcap, stop=stop, ready=ready)),
        daemon=True,
    )
    t.start()
    assert ready.wait(30)  # generous: it connects and asks for the scene first
    assert run_cli("run", "client/examples/wander.py", "--connect", srv.endpoint).returncode == 0
    t.join(30)
    ep = f"tcp/127.0.0.1:{free_port()}"
    import subprocess
    import sys

    player = subprocess.Popen(
        [sys.executable, "-m", "zenstage.tools.cli", "replay", str(mcap), "--listen", ep,
         "--speedup", "10", "--wait", "30"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    out = tmp_path / "replayed.rrd"
    r = run_cli("view", "--connect", ep, "--save", str(out), "--duration", "8", timeout=60)
    player.communicate(timeout=60)
    assert r.returncode == 0 and player.returncode == 0, r.stderr
    rows, _ = _read(out)
    bundles = sum(k.endswith("/r0/bundle") for k, _, _ in recording.read(mcap))
    assert bundles >= 40  # 4 s of steps (and the first data, if the recorder was in time)
    assert rows["/world/walls"] == 1 and rows["/world/robots/r0/pose"] == bundles, rows


def test_the_controllers_mind_is_logged_every_cycle(tmp_path):
    from zenstage.client.stl import mindview
    from zenstage.client.stl import run as stl_run
    from zenstage.proxies import PlayerClient
    from zenstage.server.service.inprocess import InProcessTransport

    w = world_mod.load(str(WORLDS / "s1.world"), 1)
    client = PlayerClient(transport=InProcessTransport(w), robot="r0")
    out = tmp_path / "mind.rrd"
    rec = mindview.open_stream("s1", None, str(out))
    mind = mindview.MindLog(rec, "r0")
    lines = tmp_path / "run.jsonl"
    try:
        o = stl_run.run(ROOT / "genomes" / "epuck-evolved.txt", "pioneer", client=client,
                        seed=1, max_cycles=STEPS, trace=mind, log=lines)  # fmt: skip
    finally:
        client.close()
    rec.flush()
    rec.disconnect()
    assert o.cycles == STEPS == mind.cycles
    rows, last = _read(out)
    for field in ("antigen", "antibody", "reward", "wheels/left", "wheels/right",
                  "concentrations", "P"):  # fmt: skip
        assert rows[f"/mind/r0/{field}"] == STEPS, field
    assert 1 <= rows["/mind/r0/choices"] <= STEPS
    # the last cycle's concentrations are the network's, as --log wrote them
    import json

    final = json.loads(lines.read_text().splitlines()[-1])
    bars = last["/mind/r0/concentrations"].column("BarChart:values")[-1].as_py()[0]["buffer"]
    assert np.allclose(bars, final["c"], atol=1e-4)
