"""The device server and the client library against a real ``zenstage serve`` on loopback.

Every proxy method of libplayerc++'s API that zenstage offers, with real values
(``tests/test_service_time.py`` has lockstep and free-running time, several clients and the
same trajectory over Zenoh and in-process).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import STAGE_WORLDS, WORLDS
from serverfix import server_fixture  # noqa: F401  (the "server" fixture)
from zenstage.proxies import (
    BlobfinderProxy,
    CameraProxy,
    DiffWheelsProxy,
    PlayerClient,
    PlayerError,
    Position2dProxy,
    RangerProxy,
    SimulationProxy,
)

S1 = str(WORLDS / "s1.world")
TRAINING = str(WORLDS / "training.world")
SIMPLE = str(STAGE_WORLDS / "simple.world")
#: s1.world: r0 starts in room R1 at (1.5, 1.0) facing north; walls 0.1 m thick at x, y = 0, 4.
S1_START = (1.5, 1.0, math.pi / 2)
#: Seconds a client may take to find the server, and a Read to see a step.
CONNECT_S = 10.0
READ_S = 15.0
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


def raises(fn, *args) -> PlayerError:
    with pytest.raises(PlayerError) as e:
        fn(*args)
    return e.value


# ---------------------------------------------------------------------------------------------
# PlayerClient and Position2dProxy on the Pioneer of s1.world
# ---------------------------------------------------------------------------------------------
def test_client_and_position2d(server):
    srv = server(S1)
    with PlayerClient("127.0.0.1", srv.port, "r0", CONNECT_S) as c:
        assert (c.GetHostname(), c.GetPort(), str(c)) == (
            "127.0.0.1",
            srv.port,
            f"127.0.0.1: {srv.port}",
        )
        assert c.Connected() and c.robot == "r0" and c.prefix == "s1"
        devs = c.GetDeviceList()
        assert [d.addr for d in devs] == ["position2d:0", "ranger:0", "blobfinder:0"]
        assert {d.robot for d in devs} == {"r0"}
        c.SetRequestTimeout(3)
        c.SetReadTimeout(READ_S)
        pp = Position2dProxy(c, 0)
        sim = SimulationProxy(c)
        assert not pp.IsValid()
        # Peek: the first Read's data (the state found on connecting) is waiting
        assert c.Peek() is True
        c.ReadIfWaiting()
        assert c.step == 0 and pp.IsValid() and pp.IsFresh()
        assert (pp.GetXPos(), pp.GetYPos(), pp.GetYaw()) == pytest.approx(S1_START)
        assert (pp.GetXSpeed(), pp.GetYSpeed(), pp.GetYawSpeed(), pp.GetStall()) == (0, 0, 0, False)
        # lockstep: nothing new until this client says it is done with the step
        assert c.Peek(50) is False
        c.ReadIfWaiting()
        assert c.step == 0

        # SetSpeed(x, yaw): 0.3 m/s for 10 steps of 0.1 s is 0.3 m, straight north
        pp.SetSpeed(0.3, 0.0)
        assert steps(c, 10) == list(range(1, 11))
        assert pp.GetYPos() == pytest.approx(S1_START[1] + 0.3, abs=1e-9)
        assert pp.GetXPos() == pytest.approx(S1_START[0], abs=1e-9)
        assert (pp.GetXSpeed(), pp.GetYSpeed(), pp.GetYawSpeed()) == pytest.approx((0.3, 0, 0))
        assert c.time == pytest.approx(1.0) and pp.GetDataTime() == pytest.approx(1.0)
        assert pp.GetElapsedTime() == pytest.approx(DT)
        # SetSpeed(x, y, yaw): a diff drive drops the sideways speed (Stage does too)
        pp.SetSpeed(0.2, 0.5, 0.0)
        c.Read()
        assert pp.GetYSpeed() == 0.0 and pp.GetXSpeed() == pytest.approx(0.2)
        assert pp.GetYPos() == pytest.approx(S1_START[1] + 0.32, abs=1e-9)
        # turning on the spot: 0.5 rad/s for 4 steps is 0.2 rad
        pp.SetSpeed(0.0, 0.5)
        steps(c, 4)
        assert pp.GetYaw() == pytest.approx(math.pi / 2 + 0.2, abs=1e-9)
        assert pp.GetYawSpeed() == pytest.approx(0.5)
        assert sim.GetPose2d("r0") == pytest.approx((pp.GetXPos(), pp.GetYPos(), pp.GetYaw()))

        # motors off: commands are ignored and the robot stops
        pp.SetMotorEnable(False)
        pp.SetSpeed(0.3, 0.0)
        before = sim.GetPose2d("r0")
        steps(c, 3)
        assert sim.GetPose2d("r0") == before and pp.GetXSpeed() == 0.0
        pp.SetMotorEnable(True)
        pp.SetSpeed(0.0, -0.5)
        steps(c, 4)
        assert pp.GetYaw() == pytest.approx(math.pi / 2, abs=1e-9)
        pp.SetSpeed(0.0, 0.0)
        c.Read()

        # geometry: Table 1's 0.44 x 0.38 m body, centre of rotation 4 cm ahead
        pp.RequestGeom()
        size, off = pp.GetSize(), pp.GetOffset()
        assert (size.sl, size.sw, size.sh) == pytest.approx((0.44, 0.38, 0.22))
        assert (off.px, off.py, off.pyaw) == pytest.approx((-0.04, 0.0, 0.0))

        # odometry: SetOdometry moves the estimate only, the true pose stays
        true0 = sim.GetPose2d("r0")
        pp.SetOdometry(5.0, 6.0, 0.5)
        c.Read()
        assert (pp.GetXPos(), pp.GetYPos(), pp.GetYaw()) == pytest.approx((5.0, 6.0, 0.5))
        assert sim.GetPose2d("r0") == pytest.approx(true0)
        pp.SetSpeed(0.3, 0.0)
        steps(c, 10)  # 0.3 m along the odometry heading; the true heading is pi/2
        assert (pp.GetXPos(), pp.GetYPos()) == pytest.approx(
            (5.0 + 0.3 * math.cos(0.5), 6.0 + 0.3 * math.sin(0.5)), abs=1e-9
        )
        x, y, a = sim.GetPose2d("r0")
        assert (x, y, a) == pytest.approx((true0[0], true0[1] + 0.3, true0[2]), abs=1e-9)
        # ResetOdometry is SetOdometry(0, 0, 0); GoTo works in the odometry frame
        pp.ResetOdometry()
        pp.SetSpeed(0.0, 0.0)
        c.Read()
        assert (pp.GetXPos(), pp.GetYPos(), pp.GetYaw()) == pytest.approx((0, 0, 0), abs=1e-9)
        start = sim.GetPose2d("r0")
        pp.GoTo(1.0, 0.0, 0.0)  # 1 m straight ahead of where the robot is
        for _ in range(100):
            c.Read()
            if abs(pp.GetXPos() - 1.0) < 0.03 and pp.GetXSpeed() == 0.0:
                break
        assert (pp.GetXPos(), pp.GetYPos(), pp.GetYaw()) == pytest.approx((1, 0, 0), abs=0.03)
        x, y, a = sim.GetPose2d("r0")
        assert (x, y, a) == pytest.approx((start[0], start[1] + 1.0, start[2]), abs=0.03)
        # GoTo with a turn: a quarter turn left and 0.5 m along the new heading
        pp.GoTo(1.0, 0.5, math.pi / 2)
        for _ in range(150):
            c.Read()
        assert (pp.GetXPos(), pp.GetYPos(), pp.GetYaw()) == pytest.approx(
            (1.0, 0.5, math.pi / 2), abs=0.03
        )

        # a stall against a wall: 0.5 m south of the north wall of R1, driving north
        sim.SetPose2d("r0", 1.5, 3.5, math.pi / 2)
        pp.SetSpeed(0.4, 0.0)
        hit = None
        for k in range(30):
            c.Read()
            if pp.GetStall():
                hit = k
                break
        assert hit is not None, "no stall driving into a wall"
        x, y, _ = sim.GetPose2d("r0")
        # the nose (0.22 - 0.04 m ahead of the centre of rotation) stops short of the wall
        # face y 3.95: the last move of 0.04 m that would have gone into it was refused
        assert 3.95 - 0.18 - 0.04 < y <= 3.95 - 0.18 + 1e-9
        assert c.episode["collisions"]["r0"] >= 1
        steps(c, 3)
        assert pp.GetStall() and sim.GetPose2d("r0")[1] == pytest.approx(y)
        pp.SetSpeed(-0.2, 0.0)
        steps(c, 3)
        assert not pp.GetStall() and sim.GetPose2d("r0")[1] < y


def test_ranger_and_blobfinder(server):
    endpoint, _ = server(S1)
    with connect(endpoint) as c:
        sp = RangerProxy(c, 0)  # asks for configuration and geometry, as libplayerc++
        bf = BlobfinderProxy(c, 0)
        sim = SimulationProxy(c)
        # the middle of R1, facing east: sonar 0 looks north, sonar 7 south, 1.95 m to each wall
        sim.SetPose2d("r0", 2.0, 2.0, 0.0)
        c.Read()
        c.Read()
        assert sp.GetRangeCount() == 16 and len(sp) == 16
        assert sp.GetElementCount() == 16
        ranges = [sp.GetRange(i) for i in range(16)]
        assert ranges == [sp[i] for i in range(16)] == sp.GetRanges().tolist()
        assert all(0.0 < r <= 5.0 for r in ranges)
        assert sp[0] == pytest.approx(1.95 - 0.136, abs=0.02)
        assert sp[7] == pytest.approx(1.95 - 0.136, abs=0.02)
        for fn in (sp.GetRange, sp.__getitem__, sp.GetElementPose, sp.GetElementSize):
            e = raises(fn, 16)
            assert e.GetErrorStr() == "index out of bounds"
            assert e.GetErrorFun().startswith("RangerProxy::")
        assert raises(sp.GetRange, -1).GetErrorFun() == "RangerProxy::GetRange"
        # intensities: one per sonar (Stage reports the hit surface's ranger_return)
        assert sp.GetIntensityCount() == 16
        assert all(sp.GetIntensity(i) >= 0 for i in range(16))
        raises(sp.GetIntensity, 16)
        # geometry: Stage's p3dx ring, sonar 0 at [0.069 0.136] facing left
        sp.RequestGeom()
        p0, s0 = sp.GetElementPose(0), sp.GetElementSize(0)
        assert (p0.px, p0.py, p0.pyaw) == pytest.approx((0.069, 0.136, math.pi / 2))
        assert (s0.sw, s0.sl, s0.sh) == pytest.approx((0.01, 0.04, 0.01))
        p15 = sp.GetElementPose(15)
        assert (p15.px, p15.py, p15.pyaw) == pytest.approx((-0.157, 0.136, math.pi / 2))
        dp = sp.GetDevicePose()
        assert (dp.px, dp.py, dp.pyaw) == (0.0, 0.0, 0.0)
        # configuration: the first sensor's cone (Stage's plugin), 10 Hz
        sp.RequestConfigure()
        fov = math.radians(15)
        assert sp.GetMinAngle() == pytest.approx(-fov / 2)
        assert sp.GetMaxAngle() == pytest.approx(fov / 2)
        assert sp.GetAngularRes() == pytest.approx(fov / 3)
        assert (sp.GetMinRange(), sp.GetMaxRange()) == pytest.approx((0.0, 5.0))
        assert sp.GetRangeRes() == pytest.approx(0.02)
        assert sp.GetFrequency() == pytest.approx(10.0)
        # Stage's ranger takes no new configuration: a NACK is a PlayerError
        e = raises(sp.Configure, -1, 1, 0.1, 0, 5, 0.01, 10)
        assert e.GetErrorFun() == "RangerProxy::Configure" and "not supported" in e.GetErrorStr()

        # blobfinder: an 80 x 60 image; facing east from (2, 2) marker m1 (x 3.945) is in view
        assert (bf.GetWidth(), bf.GetHeight()) == (80, 60)
        assert bf.GetCount() >= 1
        b = bf.GetBlob(0)
        assert b == bf[0]
        assert b.color == 0x0000FF
        assert b.range == pytest.approx(3.945 - 2.0 - 0.12, abs=0.1)
        assert b.left <= b.x <= b.right and b.top <= b.y <= b.bottom and b.area > 0
        assert abs(b.x - 40) <= 10  # m1's centre (y 2.05) is almost dead ahead
        e = raises(bf.GetBlob, bf.GetCount())
        assert (e.GetErrorFun(), e.GetErrorStr()) == (
            "BlobfinderProxy::GetBlob",
            "index out of bounds",
        )
        raises(bf.__getitem__, 99)
        # the start pose faces north: no marker in the 60 degree view
        sim.SetPose2d("r0", *S1_START)
        c.Read()
        assert bf.GetCount() == 0 and len(bf) == 0
        raises(bf.GetBlob, 0)
        assert (bf.GetWidth(), bf.GetHeight()) == (80, 60)


def test_epuck_camera_diffwheels_ir(server):
    endpoint, _ = server(TRAINING)
    with connect(endpoint) as c:
        assert [d.addr for d in c.GetDeviceList()] == [
            "position2d:0",
            "diffwheels:0",
            "ranger:0",
            "camera:0",
        ]
        pp = Position2dProxy(c)
        dw = DiffWheelsProxy(c)
        ir = RangerProxy(c)
        cam = CameraProxy(c)
        sim = SimulationProxy(c)
        c.Read()
        img = cam.GetImage()
        assert img.shape == (39, 52, 3) and img.dtype == np.uint8
        assert (cam.GetWidth(), cam.GetHeight()) == (52, 39)
        assert len(np.unique(img.reshape(-1, 3), axis=0)) > 1  # walls, floor, sky
        assert (dw.GetLeftEncoder(), dw.GetRightEncoder()) == (0.0, 0.0)
        cfg = dw.RequestConfig()
        assert cfg["wheel_step"] == pytest.approx(0.00683)
        assert cfg["wheel_radius"] == pytest.approx(0.0205)
        assert cfg["axle_length"] == pytest.approx(0.052)
        # 200 psi/s on both wheels for 1 s: 200 encoder steps, 200 * psi * r metres forward
        x0, y0, a0 = sim.GetPose2d("r0")
        dw.SetSpeed(200, 200)
        steps(c, 10)
        assert (dw.GetLeftSpeed(), dw.GetRightSpeed()) == (200.0, 200.0)
        assert dw.GetLeftEncoder() == pytest.approx(200.0)
        assert dw.GetRightEncoder() == pytest.approx(200.0)
        x, y, a = sim.GetPose2d("r0")
        assert y - y0 == pytest.approx(200 * 0.00683 * 0.0205, abs=1e-9) and x == pytest.approx(x0)
        assert pp.GetXSpeed() == pytest.approx(200 * 0.00683 * 0.0205)
        # on the spot: -100 / +100 psi/s turns left at 2 * 100 * psi * r / axle rad/s
        dw.SetSpeed(-100, 100)
        steps(c, 5)
        assert dw.GetLeftEncoder() == pytest.approx(150.0)
        assert dw.GetRightEncoder() == pytest.approx(250.0)
        turn = 2 * 100 * 0.00683 * 0.0205 / 0.052 * 0.5
        assert sim.GetPose2d("r0")[2] == pytest.approx(a0 + turn, abs=1e-9)
        assert pp.GetYaw() == pytest.approx(a0 + turn, abs=1e-9)
        dw.SetSpeed(0, 0)
        dw.SetEncoders(0, 0)
        c.Read()
        assert (dw.GetLeftEncoder(), dw.GetRightEncoder()) == (0.0, 0.0)
        # IR: 8 raw values through the e-puck's lookup table (0..4095 plus noise)
        assert ir.GetRangeCount() == ir.GetElementCount() == 8
        assert all(-100 < ir[i] < 4200 for i in range(8))
        assert ir.GetMaxRange() == pytest.approx(0.07)
        raises(ir.GetRange, 8)


def test_simulation_proxy_and_errors(server):
    endpoint, _ = server(S1, "--seed", "4")
    with connect(endpoint) as c:
        sim = SimulationProxy(c)
        pp = Position2dProxy(c)
        assert sim.GetPose2d("r0") == pytest.approx(S1_START)
        assert sim.GetPose2d("m1") == pytest.approx((3.945, 2.05, 0.0))
        assert sim.GetTime() == 0.0
        ep = sim.GetEpisode()
        assert ep["status"] == "running" and ep["collisions"] == {"r0": 0}
        c.Read()
        pp.SetSpeed(0.3, 0.2)
        steps(c, 5)
        assert sim.GetTime() == pytest.approx(0.5) and c.time == pytest.approx(0.5)
        sim.SetPose2d("r0", 2.0, 3.0, 1.0)
        assert sim.GetPose2d("r0") == pytest.approx((2.0, 3.0, 1.0))
        # Reset(seed): back to the start pose at step 0; the next Read shows it
        out = sim.Reset(7)
        assert out["step"] == 0
        c.Read()
        assert c.step == 0 and c.time == 0.0
        assert (pp.GetXPos(), pp.GetYPos(), pp.GetYaw()) == pytest.approx(S1_START)
        assert sim.GetPose2d("r0") == pytest.approx(S1_START)
        assert steps(c, 3) == [1, 2, 3]
        assert pp.GetXSpeed() == 0.0  # the reset dropped the old command
        # errors name what was wrong
        e = raises(sim.GetPose2d, "nobody")
        assert e.GetErrorFun() == "SimulationProxy::GetPose2d" and "nobody" in e.GetErrorStr()
        e = raises(sim.SetPose2d, "m1", 0, 0, 0)
        assert "not a robot" in e.GetErrorStr() and "r0" in e.GetErrorStr()
        e = raises(sim.SetPose2d, "r0", 1e308, 0.0, 0.0)
        assert "out of range" in e.GetErrorStr()
        raises(sim.SetPose2d, "r0", math.nan, 0.0, 0.0)
        raises(sim.Reset, -1)
        raises(SimulationProxy, c, 1)
        e = raises(CameraProxy, c, 0)
        assert "camera:0" in e.GetErrorStr() and "position2d:0, ranger:0, blobfinder:0" in str(e)
        raises(DiffWheelsProxy, c, 0)
        raises(Position2dProxy, c, 1)
        raises(pp.SetVelHead, 0.1, 0.0)
        with pytest.raises(TypeError):
            pp.SetSpeed(1.0)
    c.close()  # twice is fine
    e = raises(c.Read)
    assert e.GetErrorFun() == "PlayerClient::Read()"


# ---------------------------------------------------------------------------------------------
# time: lockstep and free-running
# ---------------------------------------------------------------------------------------------
