"""Time over Zenoh: lockstep and free-running clocks, several clients, the same trajectory.

Against a real ``zenstage serve`` on loopback: one step per Read in lockstep, two clients on
two robots, two on one robot, Stage's ``speedup``, and a seeded run that is the same over
Zenoh as in-process (``tests/test_service.py`` has the devices).
"""

from __future__ import annotations

import hashlib
import math
import threading
import time

import numpy as np
import pytest
from conftest import STAGE_WORLDS, WORLDS
from serverfix import server_fixture  # noqa: F401  (the "server" fixture)
from zenstage.proxies import (
    CameraProxy,
    DiffWheelsProxy,
    PlayerClient,
    PlayerError,
    Position2dProxy,
    RangerProxy,
    SimulationProxy,
    wire,
)
from zenstage.server.service.inprocess import InProcessTransport
from zenstage.server.sim import world as world_mod

pytestmark = pytest.mark.slow  # multi-second server runs (the fast tier keeps test_service.py)

S1 = str(WORLDS / "s1.world")
TRAINING = str(WORLDS / "training.world")
SIMPLE = str(STAGE_WORLDS / "simple.world")
#: s1.world: r0 starts in room R1 at (1.5, 1.0) facing north; walls 0.1 m thick at x, y = 0, 4.
S1_START = (1.5, 1.0, math.pi / 2)
#: Seconds a client may take to find the server, and a Read to see a step.
CONNECT_S = 10.0
READ_S = 15.0
#: Seconds a free-running server may take to show what it should (it takes a second or less).
FREE_RUN_S = 30.0
#: Step of the bundled worlds (interval_sim 100 ms).
DT = 0.1


def connect(endpoint: str, robot: str | None = None, **kw) -> PlayerClient:
    c = PlayerClient(robot=robot, connect=endpoint, timeout=CONNECT_S, **kw)
    c.SetReadTimeout(READ_S)
    return c


def steps(c: PlayerClient, n: int) -> list[int]:
    """Read ``n`` times; the step numbers seen."""
    out = []
    for _ in range(n):
        c.Read()
        out.append(c.step)
    return out


def wait_for(ok, timeout: float) -> bool:
    """Poll ``ok()`` until it is true (True) or ``timeout`` seconds pass (False)."""
    deadline = time.monotonic() + timeout
    while not ok():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.02)
    return True


def test_lockstep_one_step_per_read(server):
    endpoint, _ = server(S1)
    with connect(endpoint) as c, connect(endpoint, sync=False) as viewer:
        sim = SimulationProxy(c)
        pp = Position2dProxy(c)
        Position2dProxy(viewer)
        c.Read()
        seen = steps(c, 30)
        assert seen == list(range(1, 31))
        # with its one lockstep client not reading, the clock stands still
        t = sim.GetTime()
        time.sleep(0.3)
        assert sim.GetTime() == t == pytest.approx(3.0)
        # the passive client reads the latest step and never holds the clock
        viewer.Read()
        assert viewer.step == 30
        pp.SetSpeed(0.1, 0.0)
        assert steps(c, 20) == list(range(31, 51))
        viewer.Read()
        assert 31 <= viewer.step <= 50
        deadline = time.monotonic() + READ_S
        while viewer.step < 50 and time.monotonic() < deadline:
            viewer.ReadIfWaiting()
            time.sleep(0.01)
        assert viewer.step == 50
        assert not viewer.Peek(100)  # nothing newer: the clock stands still again
        # a resync answer (Read asks for the current data after 1 s) that arrives after newer
        # data must not replace it, or the Read waiting for that step stalls
        snap = wire.sim_request_key(c.prefix, wire.SIM_SNAPSHOT)
        stale = wire.unpack(c.transport.request(snap, wire.pack({"robot": "r0"}), 5.0))
        c.Read()
        for key, payload in stale["messages"]:
            c._deliver(key, payload)  # the path a late answer takes
        assert c._ready_for(51) and c._incoming[("position2d", 0)]["step"] == 51
        assert steps(c, 2) == [52, 53]


def test_two_lockstep_clients_two_robots(server):
    endpoint, _ = server(SIMPLE)
    with pytest.raises(PlayerError, match="has robots r0, r1: choose one with robot=NAME"):
        connect(endpoint)
    a, b = connect(endpoint, "r0"), connect(endpoint, "r1")
    try:
        pa, pb = Position2dProxy(a), Position2dProxy(b)
        a.Read()
        b.Read()
        assert a.step == b.step
        k0 = a.step
        seen: dict[str, list[int]] = {}
        errors: list[BaseException] = []

        def drive(c: PlayerClient, p: Position2dProxy, speed: tuple[float, float]) -> None:
            try:
                p.SetSpeed(*speed)
                seen[c.robot] = steps(c, 40)
            except BaseException as e:  # reported below
                errors.append(e)

        threads = [
            threading.Thread(target=drive, args=(a, pa, (0.3, 0.0))),
            threading.Thread(target=drive, args=(b, pb, (0.0, 0.5))),
        ]
        for t in threads:
            t.start()
        for t in threads:
            t.join(60)
        assert not errors and not any(t.is_alive() for t in threads)
        assert seen["r0"] == seen["r1"] == list(range(k0 + 1, k0 + 41))
        # each robot got its own client's command: r0 drove 1.2 m along 45 deg, r1 turned 2 rad
        d = 0.3 * 40 * DT / math.sqrt(2)
        assert (pa.GetXPos(), pa.GetYPos()) == pytest.approx((-6.946 + d, -6.947 + d), abs=1e-6)
        assert (pb.GetXPos(), pb.GetYPos()) == pytest.approx((-3.946, -6.947), abs=1e-9)
        assert pb.GetYaw() == pytest.approx(math.pi / 4 + 2.0, abs=1e-9)
    finally:
        a.close()
        b.close()


def test_two_clients_one_robot_latest_command_wins(server):
    endpoint, _ = server(S1)
    sim_key = wire.sim_request_key("s1", "stats")
    with connect(endpoint) as a, connect(endpoint) as b:
        pa, pb = Position2dProxy(a), Position2dProxy(b)
        a.Read()
        b.Read()

        def ready_seen(c: PlayerClient, tick: int) -> bool:
            st = wire.unpack(b.transport.request(sim_key, wire.pack({}), 5.0))
            return st["sync_clients"].get(c.client_id, -1) >= tick

        def one_step(first, p_first, v_first, second, p_second, v_second) -> None:
            """``first`` sends its command, then (once the server has it) ``second``."""
            tick = first._clock["tick"]
            p_first.SetSpeed(v_first, 0.0)
            t = threading.Thread(target=first.Read)
            t.start()
            assert wait_for(lambda: ready_seen(first, tick), READ_S), "no ready mark came"
            p_second.SetSpeed(v_second, 0.0)
            second.Read()
            t.join(READ_S)
            assert not t.is_alive()
            assert first.step == second.step

        one_step(a, pa, 0.1, b, pb, 0.3)
        assert pa.GetXSpeed() == pb.GetXSpeed() == pytest.approx(0.3)  # b's came later
        one_step(b, pb, 0.4, a, pa, 0.2)
        assert pa.GetXSpeed() == pb.GetXSpeed() == pytest.approx(0.2)  # now a's came later
        assert pa.GetYPos() == pytest.approx(S1_START[1] + 0.05, abs=1e-9)
        assert (pa.GetXPos(), pa.GetYPos()) == (pb.GetXPos(), pb.GetYPos())


def test_free_running(server):
    endpoint, _ = server(S1, "--speedup", "10")
    with connect(endpoint, sync=False) as viewer:
        sim = SimulationProxy(viewer)
        pp = Position2dProxy(viewer)
        # time advances with no Read at all, faster than real time and never past 10 x: the
        # wall time is bracketed around each GetTime (a loaded machine delays the answers, and
        # steps late, so only the lower bound allows for load: 1.5 x still tells speedup 10
        # from none)
        before0, t0, after0 = time.monotonic(), sim.GetTime(), time.monotonic()
        deadline = after0 + FREE_RUN_S
        t1 = t0
        while t1 < t0 + 10.0 and time.monotonic() < deadline:
            time.sleep(0.1)
            before1, t1, after1 = time.monotonic(), sim.GetTime(), time.monotonic()
        slowest, fastest = (t1 - t0) / (after1 - before0), (t1 - t0) / (before1 - after0)
        assert slowest > 1.5, f"sim time ran at {slowest:.1f} x real time"
        assert fastest < 12.0, f"sim time ran at {fastest:.1f} x real time"
        # a passive client reads newer and newer steps and never holds the clock
        viewer.Read()
        seen = steps(viewer, 20)
        assert all(b > a for a, b in zip(seen, seen[1:], strict=False))
        pp.SetSpeed(0.2, 0.0)  # a passive client's command goes out at once, with no Read
        y0 = sim.GetPose2d("r0")[1]
        assert wait_for(lambda: sim.GetPose2d("r0")[1] > y0 + 0.2, FREE_RUN_S)
        # a lockstep client cannot hold a free-running clock either: time runs on while it
        # does not read
        with connect(endpoint) as c:
            c.Read()
            k = c.step
            assert wait_for(lambda: sim.GetTime() > (k + 5) * DT + 1e-9, FREE_RUN_S)
            c.Read()
            assert c.step > k + 5


# ---------------------------------------------------------------------------------------------
# repeatability: one seed, one command sequence, the same trajectory over both transports
# ---------------------------------------------------------------------------------------------
WANDER_STEPS = 300


def wander(c: PlayerClient) -> list[tuple]:
    """A sonar wanderer (commands depend on the sensed data); the pose and sonars per step."""
    pp, sp = Position2dProxy(c), RangerProxy(c)
    rng = np.random.default_rng(11)
    trail, turn = [], 0.0
    for k in range(WANDER_STEPS):
        c.Read()
        r = sp.GetRanges()
        trail.append((c.step, pp.GetXPos(), pp.GetYPos(), pp.GetYaw(), pp.GetStall(), *r))
        front = r[:8]
        if front.min() < 0.7:
            pp.SetSpeed(0.05, -0.8 if front[:4].min() < front[4:].min() else 0.8)
        else:
            if k % 20 == 0:
                turn = float(rng.uniform(-0.4, 0.4))
            pp.SetSpeed(0.45, turn)
    return trail


def test_same_trajectory_over_zenoh_and_in_process(server):
    seed = 5
    endpoint, _ = server(S1, "--seed", str(seed))
    with connect(endpoint) as c:
        over_zenoh = wander(c)
    w = world_mod.load(S1, seed)
    with PlayerClient(transport=InProcessTransport(w)) as c:
        in_process = wander(c)
    assert [t[0] for t in over_zenoh] == list(range(WANDER_STEPS))
    assert over_zenoh == in_process
    # the run is not trivial: the robot travelled, turned away from walls
    xs, ys = np.array([t[1] for t in over_zenoh]), np.array([t[2] for t in over_zenoh])
    assert np.hypot(np.diff(xs), np.diff(ys)).sum() > 5.0


def ir_wander(c: PlayerClient, n: int) -> list[tuple]:
    """An e-puck avoiding walls by its noisy IR (seeded noise): pose, encoders, IR, image."""
    pp, dw, ir, cam = Position2dProxy(c), DiffWheelsProxy(c), RangerProxy(c), CameraProxy(c)
    trail = []
    for _ in range(n):
        c.Read()
        r = ir.GetRanges()
        image = hashlib.sha256(cam.GetImage().tobytes()).hexdigest()
        trail.append((c.step, pp.GetXPos(), pp.GetYPos(), pp.GetYaw(), dw.GetLeftEncoder(), image))
        trail.append(tuple(r))
        if max(r[0], r[7], r[1], r[6]) > 150:  # raw IR: larger is nearer
            dw.SetSpeed(-300, 300) if r[0] + r[1] > r[6] + r[7] else dw.SetSpeed(300, -300)
        else:
            dw.SetSpeed(600, 600)
    return trail


def test_same_epuck_run_over_zenoh_and_in_process(server):
    seed, n = 9, 150
    endpoint, _ = server(TRAINING, "--seed", str(seed))
    with connect(endpoint) as c:
        over_zenoh = ir_wander(c, n)
    with PlayerClient(transport=InProcessTransport(world_mod.load(TRAINING, seed))) as c:
        in_process = ir_wander(c, n)
    assert over_zenoh == in_process
    with PlayerClient(transport=InProcessTransport(world_mod.load(TRAINING, seed + 1))) as c:
        other_seed = ir_wander(c, n)
    assert over_zenoh[1::2] != other_seed[1::2], "the IR noise does not depend on the seed"
    # the run is not trivial: the e-puck drove about a metre and turned away from walls
    poses = np.array([t[1:4] for t in over_zenoh[0::2]])
    assert np.hypot(*np.diff(poses[:, :2], axis=0).T).sum() > 0.5
    assert np.ptp(poses[:, 2]) > 1.0
