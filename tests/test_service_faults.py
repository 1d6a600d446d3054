"""Faults against a real ``zenstage serve``: dead clients, a dead server, no server, bad worlds,
a busy port, and 10,000 malformed inputs while a lockstep client keeps driving."""

from __future__ import annotations

import json
import math
import random
import sys
import threading
import time

import pytest
import zenoh
from conftest import STAGE_WORLDS, WORLDS, run_cli
from fuzzpayloads import GET_KEYS, PUT_KEYS, check_reply, fuzz_payload, ready_payload
from serverfix import (  # noqa: F401
    NOT_RUNNING,
    STOP_TIMEOUT,
    ZENSTAGE,
    free_port,
    server_fixture,
    spawn_fixture,
)
from zenstage.proxies import (
    PlayerClient,
    PlayerError,
    Position2dProxy,
    RangerProxy,
    SimulationProxy,
    wire,
)
from zenstage.server.service.zenoh_service import JOIN_GRACE

pytestmark = pytest.mark.slow  # servers killed, stopped and fuzzed: many seconds each

S1 = str(WORLDS / "s1.world")
SIMPLE = str(STAGE_WORLDS / "simple.world")
CONNECT_S = 10.0
READ_S = 15.0
#: The issue's figures (s): a dead lockstep client dropped within 1 s, a dead server noticed
#: by a client blocked in Read within 2 s; each test prints its measured figure beside them.
DROP_FIGURE = 1.0
SERVER_DEATH_FIGURE = 2.0
#: The bounds asserted (s): generous, so a loaded machine cannot fail them, yet well under
#: Zenoh's 10 s lease and the read timeouts here (15 s, 30 s), so a peer found dead only by a
#: timeout still fails.
DROP_BOUND = 5.0
SERVER_DEATH_BOUND = 5.0
#: A client with no server gives up after its 2 s; allow a loaded machine plenty beyond that.
NO_SERVER_BOUND = 20.0
#: A request to a stopped server gives up after its 0.5 s; under the default 5 s, so the
#: timeout it was given is the one it kept.
STOPPED_BOUND = 4.0


def connect(endpoint: str, robot: str | None = None, **kw) -> PlayerClient:
    c = PlayerClient(robot=robot, connect=endpoint, timeout=CONNECT_S, **kw)
    c.SetReadTimeout(READ_S)
    return c


def stats(c: PlayerClient) -> dict:
    key = wire.sim_request_key(c.prefix, "stats")
    return wire.unpack(c.transport.request(key, wire.pack({}), 5.0))


def one_line(text: str) -> str:
    lines = text.strip().splitlines()
    assert len(lines) == 1, text
    assert "Traceback" not in text
    return lines[0]


# ---------------------------------------------------------------------------------------------
# no server, unknown robot, bad world, busy port
# ---------------------------------------------------------------------------------------------
def test_no_server():
    port = free_port()
    t0 = time.monotonic()
    with pytest.raises(PlayerError) as e:
        PlayerClient("127.0.0.1", port, "r0")
    took = time.monotonic() - t0
    assert e.value.GetErrorStr() == (
        f"no zenstage server at tcp/127.0.0.1:{port} after 2.0 s "
        "(start one with: zenstage serve WORLD)"
    )
    assert e.value.GetErrorFun() == "PlayerClient"
    assert 1.9 < took < NO_SERVER_BOUND
    # the same through the CLI: one line, exit 2
    r = run_cli(
        "run", "client/examples/wander.py", "--connect", f"tcp/127.0.0.1:{port}", timeout=60
    )
    assert r.returncode == 2
    assert one_line(r.stderr) == (
        f"zenstage: no zenstage server at tcp/127.0.0.1:{port} after 2.0 s "
        "(start one with: zenstage serve WORLD)"
    )


def test_bad_world_and_busy_port(server, write_world, tmp_path):
    r = run_cli(
        "serve", str(tmp_path / "nowhere.world"), "--listen", f"tcp/127.0.0.1:{free_port()}"
    )
    assert r.returncode == 2 and "nowhere.world" in one_line(r.stderr)
    bad = write_world('define bot position (\n  size [0.4 0.4\n)\nbot( name "r0" )\n')
    r = run_cli("serve", bad, "--listen", f"tcp/127.0.0.1:{free_port()}")
    assert r.returncode == 2 and f"{bad}:" in one_line(r.stderr)
    # a port already in use: by another zenstage server ...
    srv = server(S1)
    r = run_cli("serve", S1, "--listen", srv.endpoint, timeout=60)
    assert r.returncode == 2
    assert one_line(r.stderr) == (
        f"zenstage: cannot listen on {srv.endpoint}: {srv.endpoint} is already in use "
        "(another zenstage serve?)"
    )
    assert srv.proc.alive()
    # ... and a bad endpoint
    r = run_cli("serve", S1, "--listen", "nonsense", timeout=60)
    assert r.returncode == 2 and "nonsense" in one_line(r.stderr)


def test_unknown_robot(server):
    endpoint, _ = server(SIMPLE)
    with pytest.raises(PlayerError) as e:
        connect(endpoint, "r9")
    assert e.value.GetErrorStr() == 'unknown robot "r9" (known: r0, r1)'
    r = run_cli("run", "client/examples/wander.py", "--connect", endpoint, "--robot", "r9")
    assert r.returncode == 2
    assert one_line(r.stderr) == 'zenstage: unknown robot "r9" (known: r0, r1)'


# ---------------------------------------------------------------------------------------------
# dead client, dead server
# ---------------------------------------------------------------------------------------------
def test_kill9_lockstep_client_is_dropped(server, spawn):
    endpoint, _ = server(SIMPLE)
    with connect(endpoint, "r1") as c:
        Position2dProxy(c).SetSpeed(0.1, 0.0)
        c.Read()
        wanderer = spawn(
            [*ZENSTAGE, "run", "client/examples/wander.py", "--connect", endpoint, "--robot", "r0"]
        )
        # both clients in lockstep: wait until the wanderer has joined and drives the clock too
        deadline = time.monotonic() + 30
        while len(stats(c)["sync_clients"]) < 2:
            assert wanderer.alive() and time.monotonic() < deadline, wanderer.output()
            time.sleep(0.05)
        k = c.step
        for _ in range(30):
            c.Read()
            assert c.step == k + 1, "a step was skipped with two lockstep clients"
            k = c.step
        assert wanderer.alive()
        wanderer.kill9()
        t0 = time.monotonic()
        dropped_after = None
        while dropped_after is None:
            c.Read()
            assert c.step == k + 1
            k = c.step
            if len(stats(c)["sync_clients"]) == 1:
                dropped_after = time.monotonic() - t0
            assert time.monotonic() - t0 < 10, "the dead client was never dropped"
        # the survivor keeps getting every step, as fast as before
        t1 = time.monotonic()
        for _ in range(50):
            c.Read()
            assert c.step == k + 1
            k = c.step
        assert time.monotonic() - t1 < 10
    print(
        f"dead lockstep client dropped after {dropped_after * 1000:.0f} ms "
        f"(issue: {DROP_FIGURE:g} s)"
    )
    assert dropped_after < DROP_BOUND


#: A process of threads that wake every millisecond, and a main thread that waits.
WAKING_THREADS = """
import threading, time
def wake():
    while True:
        time.sleep(0.001)
for _ in range(4):
    threading.Thread(target=wake, daemon=True).start()
print("ready", flush=True)
threading.Event().wait()
"""


def test_pause_stops_every_thread(spawn):
    # kill(SIGSTOP) returns before a process with threads has stopped (one thread takes the
    # signal and stops the rest when it runs): the stopped-server test needs them all stopped
    proc = spawn([sys.executable, "-c", WAKING_THREADS])
    assert proc.wait_line("ready", CONNECT_S), proc.output()
    proc.pause()
    states = proc.thread_states()
    assert len(states) == 5
    assert all(s in NOT_RUNNING for s in states), states
    proc.resume()
    deadline = time.monotonic() + STOP_TIMEOUT
    while "T" in proc.thread_states():
        assert time.monotonic() < deadline, f"still stopped: {proc.thread_states()}"
        time.sleep(0.001)
    assert proc.alive()


def test_kill9_server_during_read(server):
    srv = server(S1)
    c = connect(srv.endpoint, read_timeout=30.0)
    holder = connect(srv.endpoint)  # a lockstep client that never reads: the clock stands
    try:
        Position2dProxy(c)
        c.Read()
        holder.Read()
        # a server that hangs (SIGSTOP): a request gives up after SetRequestTimeout
        sim = SimulationProxy(c)
        c.SetRequestTimeout(0.5)
        srv.proc.pause()  # every thread stopped, not only signalled (see Proc.pause)
        try:
            t0 = time.monotonic()
            with pytest.raises(PlayerError) as e:
                sim.GetTime()
            took = time.monotonic() - t0
        finally:
            srv.proc.resume()
        assert e.value.GetErrorFun() == "SimulationProxy::GetTime"
        assert "within 0.5 s" in e.value.GetErrorStr()
        assert 0.45 < took < STOPPED_BOUND
        c.SetRequestTimeout(5)
        assert sim.GetTime() == 0.0  # and answers again once it runs
        error: list[PlayerError] = []
        done = threading.Event()

        def blocked_read() -> None:
            try:
                c.Read()
            except PlayerError as e:
                error.append(e)
            done.set()

        t = threading.Thread(target=blocked_read)
        t.start()
        time.sleep(0.5)
        assert not done.is_set(), "Read returned although the clock stands still"
        srv.proc.kill9()
        t0 = time.monotonic()
        assert done.wait(10), "Read did not notice the dead server"
        took = time.monotonic() - t0
        t.join(5)
        assert error, "Read returned without an error"
        e = error[0]
        assert e.GetErrorFun() == "PlayerClient::Read()"
        assert e.GetErrorStr() == f"server s1 at {srv.endpoint} is gone"
        assert not c.Connected()
        with pytest.raises(PlayerError, match="is gone"):
            c.Read()
    finally:
        c.close()
        holder.close()
    print(
        f"dead server noticed by a blocked Read after {took * 1000:.0f} ms "
        f"(issue: {SERVER_DEATH_FIGURE:g} s)"
    )
    assert took < SERVER_DEATH_BOUND


# ---------------------------------------------------------------------------------------------
# fuzz: 10,000 malformed inputs while a lockstep client drives
# ---------------------------------------------------------------------------------------------
FUZZ_COUNT = 10_000
FUZZ_SEED = 20240611
#: Chosen: a few oversized payloads (each over wire.MAX_PAYLOAD) are enough and cost ~4 MB each.
OVERSIZED = 3


def test_fuzz_while_driving(server):
    endpoint, proc = server(S1)
    rng = random.Random(FUZZ_SEED)
    cfg = zenoh.Config()
    cfg.insert_json5("mode", '"client"')
    cfg.insert_json5("connect/endpoints", json.dumps([endpoint]))
    cfg.insert_json5("scouting/multicast/enabled", "false")
    session = zenoh.open(cfg)
    c = connect(endpoint)
    errors: list[BaseException] = []
    seen: list[int] = []
    stop = threading.Event()

    def drive() -> None:
        """A well-formed lockstep client: it must see every step, one per Read."""
        try:
            pp, sp = Position2dProxy(c), RangerProxy(c)
            c.Read()
            seen.append(c.step)
            while not stop.is_set() or len(seen) < 50:
                turn = 0.6 if min(sp[3], sp[4]) < 0.8 else 0.0
                pp.SetSpeed(0.0 if turn else 0.3, turn)
                c.Read()
                seen.append(c.step)
        except BaseException as e:  # reported by the test
            errors.append(e)

    driver = threading.Thread(target=drive)
    driver.start()
    sent = {"put": 0, "ready": 0, "get": 0, "oversized": 0}
    # every input reaches the server: with Zenoh's default (drop when congested) a loaded
    # machine's full queue dropped the first oversized put and then every later put
    deliver = {"congestion_control": zenoh.CongestionControl.BLOCK}
    t0 = time.monotonic()
    try:
        for i in range(FUZZ_COUNT):
            if errors:
                break
            r = rng.random()
            if i < OVERSIZED:
                key = rng.choice(["s1/r0/position2d/0/cmd", wire.ready_key("s1", "r0"), "s1/foo"])
                session.put(key, b"\x81" + b"\x00" * (wire.MAX_PAYLOAD + 16), **deliver)
                sent["oversized"] += 1
            elif r < 0.55:
                key = rng.choice(PUT_KEYS)
                session.put(key, fuzz_payload(rng, key), **deliver)
                sent["put"] += 1
            elif r < 0.8:
                session.put(wire.ready_key("s1", "r0"), ready_payload(rng), **deliver)
                sent["ready"] += 1
            else:
                key = rng.choice(GET_KEYS)
                payload = fuzz_payload(rng, key)
                if key.endswith("/set_pose") and rng.random() < 0.2:  # well-formed but absurd
                    far = rng.choice([1e308, -1e308, 1e12, 2.0])
                    payload = wire.pack({"name": "r0", "pose": [far, -far, far]})
                for reply in session.get(key, payload=payload, timeout=5.0):
                    check_reply(reply, key)
                sent["get"] += 1
            if i % 500 == 0:
                time.sleep(0.002)  # let the driver's Reads through now and then
        fuzz_s = time.monotonic() - t0
        stop.set()
        driver.join(60)
        assert not driver.is_alive(), "the lockstep client got stuck"
        assert not errors, f"the lockstep client failed: {errors[0]!r}"
        assert proc.alive(), proc.output()
        assert sum(sent.values()) == FUZZ_COUNT
        # every step, one per Read
        assert seen == list(range(seen[0], seen[0] + len(seen)))
        st = stats(c)
        dropped = st["dropped"]
        assert sum(dropped.values()) > 0
        groups = {
            "commands": [k for k in dropped if "/cmd" in k],
            "ready": [k for k in dropped if k.startswith(wire.ready_key("s1", "r0"))],
            "requests": [k for k in dropped if "/req/" in k],
            "unknown keys": [k for k in dropped if k in ("s1/foo", "s1/r0", "s1/sim/cmd")],
        }
        for what, keys in groups.items():
            assert keys and all(dropped[k] > 0 for k in keys), f"no {what} dropped: {dropped}"
        assert list(st["sync_clients"]) == [c.client_id], "an impostor joined the lockstep"
        assert any("is not a lockstep client" in k or "(fuzz" in k for k in dropped), dropped
        # the server still answers, and the client still drives
        sim_pose = wire.sim_request_key("s1", wire.SIM_SET_POSE)
        c.transport.request(
            sim_pose, wire.pack({"name": "r0", "pose": [1.5, 1.0, math.pi / 2]}), 5.0
        )
        pp = Position2dProxy(c)
        pp.SetSpeed(0.2, 0.0)
        c.Read()
        k, y = c.step, pp.GetYPos()
        for _ in range(5):
            c.Read()
        assert c.step == k + 5 and pp.GetYPos() == pytest.approx(y + 0.1, abs=1e-6)
        # an impostor asking for a lockstep snapshot holds the clock for JOIN_GRACE at most
        # (give or take a loaded machine's delays; never for the read timeout, READ_S)
        snap = wire.pack({"robot": "r0", "client": "ghost", "sync": True})
        list(session.get(wire.sim_request_key("s1", wire.SIM_SNAPSHOT), payload=snap, timeout=5))
        assert "ghost" in stats(c)["sync_clients"]
        t1 = time.monotonic()
        c.Read()
        held = time.monotonic() - t1
        assert c.step == k + 6 and "ghost" not in stats(c)["sync_clients"]
        assert held < JOIN_GRACE + 5.0
    finally:
        stop.set()
        driver.join(30)
        c.close()
        session.close()
    print(
        f"fuzz: {FUZZ_COUNT} inputs ({sent}) in {fuzz_s:.1f} s while the client read "
        f"{len(seen)} steps; {sum(dropped.values())} dropped; a ghost held the clock "
        f"{held * 1000:.0f} ms"
    )
