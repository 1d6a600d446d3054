"""The platform modules: eq. (2)/(3), Execute on each robot, sensors and blobs in the worlds."""

from __future__ import annotations

import dataclasses
import math

import pytest
from conftest import WORLDS
from zenstage.client.platforms.base import PlatformError
from zenstage.client.platforms.epuck import EpuckRobot
from zenstage.client.platforms.pioneer import PioneerRobot, wheel_speeds_to_velocity
from zenstage.client.stl import params
from zenstage.client.stl.sensing import BLOB_CENTRE, LEVEL_NONE
from zenstage.proxies import PlayerClient, SimulationProxy
from zenstage.server.service.inprocess import InProcessTransport
from zenstage.server.sim import world as world_mod

P = params.load()
#: eq. (2)/(3) as the paper gives them (the defaults choose the similar kinematics)
PAPER = dataclasses.replace(P, pioneer=dataclasses.replace(P.pioneer, kinematics="paper"))


def test_eq2_eq3_straight():
    # v = psi r_p (R + L) / 2 = 0.00683 * 0.095 * 1074 / 2 = 0.348432 m/s; omega = 0
    v, omega = wheel_speeds_to_velocity(537, 537, PAPER.pioneer)
    assert round(v, 4) == 0.3484
    assert omega == 0.0


@pytest.mark.parametrize(
    ("left", "right", "v", "omega"),
    [
        # omega = zeta psi r_e (R - L) / a_e = 1.575 * 0.00683 * 0.0205 * 100 / 0.052 = 0.424084
        (0, 100, 0.0324425, 0.424084),
        # on the spot: v = 0, omega = 1.575 * 0.00683 * 0.0205 * (-600) / 0.052 = -2.544503
        (300, -300, 0.0, -2.544503),
        (200, 400, 0.194655, 0.848168),
    ],
)
def test_eq2_eq3_turns(left: float, right: float, v: float, omega: float):
    got = wheel_speeds_to_velocity(left, right, PAPER.pioneer)
    assert got == pytest.approx((v, omega), abs=1e-6)


class _Recorder:
    def __init__(self) -> None:
        self.calls: list[tuple[float, ...]] = []

    def SetSpeed(self, *args: float) -> None:
        self.calls.append(args)


def _client(world: str, seed: int = 0) -> PlayerClient:
    return PlayerClient(transport=InProcessTransport(world_mod.load(world, seed)), robot="r0")


def test_pioneer_execute_converts_and_sets_position2d_speed():
    bot = PioneerRobot(_client(str(WORLDS / "s1.world")), PAPER)
    bot.position = _Recorder()
    bot.Execute(537, 537)
    bot.Execute(0, 100)
    assert bot.position.calls[0] == pytest.approx((0.34843245, 0.0))
    assert bot.position.calls[1] == pytest.approx((0.0324425, 0.4240839))


def test_epuck_execute_passes_psi_per_second_to_the_wheels():
    bot = EpuckRobot(_client(str(WORLDS / "training.world")), P)
    bot.wheels = _Recorder()
    bot.Execute(537.0, -120.0)
    assert bot.wheels.calls == [(537.0, -120.0)]


def test_pioneer_in_s1_reads_sonar_and_sees_m1():
    c = _client(str(WORLDS / "s1.world"))
    bot = PioneerRobot(c, PAPER)  # eq. (2)'s speed below
    bot.InitializeRobot()
    s = bot.ReadSensors()
    assert len(s.raw) == 16 and s.proximity.level == LEVEL_NONE
    assert s.pose == pytest.approx((1.5, 1.0, math.pi / 2))
    assert not bot.GetBlobInfo().seen  # facing north: m1 is outside the 60 degree view
    # face marker m1 (3.945, 2.05) from the middle of R1
    SimulationProxy(c).SetPose2d("r0", 2.0, 2.05, 0.0)
    bot.Execute(0, 0)
    bot.ReadSensors()
    blob = bot.GetBlobInfo()
    assert blob.seen and blob.side == BLOB_CENTRE and blob.area > 0
    # driven straight: after 10 steps of L = R = 537 psi/s the robot moved 10 * 0.1 * 0.3484 m
    SimulationProxy(c).SetPose2d("r0", 1.0, 2.0, 0.0)
    bot.ReadSensors()
    x0 = bot.ReadSensors().pose[0]
    for _ in range(10):
        bot.Execute(537, 537)
        s = bot.ReadSensors()
    assert s.pose[0] - x0 == pytest.approx(0.3484, abs=0.02)
    c.close()


def test_epuck_in_training_reads_ir_and_finds_m1_with_weblobs():
    c = _client(str(WORLDS / "training.world"))
    bot = EpuckRobot(c, P)
    bot.InitializeRobot()
    s = bot.ReadSensors()
    assert len(s.raw) == 8 and s.proximity.level == LEVEL_NONE
    SimulationProxy(c).SetPose2d("r0", 0.25, 0.42, 0.0)  # facing m1 (0.488, 0.42)
    bot.Execute(0, 0)
    bot.ReadSensors()
    blob = bot.GetBlobInfo()
    assert blob.seen and blob.side == BLOB_CENTRE and blob.area > 20
    # facing the west wall from 1 cm: the front IR sensors read above tau1
    SimulationProxy(c).SetPose2d("r0", 0.055, 0.25, math.pi)
    bot.Execute(0, 0)
    bot.ReadSensors()
    assert bot.ReadSensors().proximity.nearness > P.epuck.obstacle_ir
    c.close()


def test_wrong_platform_for_the_robot():
    c = _client(str(WORLDS / "s1.world"))
    with pytest.raises(PlatformError, match=r"robot r0 has no diffwheels:0, camera:0"):
        EpuckRobot(c, P).InitializeRobot()
    c.close()
