"""Stage's bumper through the kind registry: the world, the device server, BumperProxy.

The bumper is the worked example of adding a kind: ``server/sim/models/bumper.py``,
``server/service/interfaces/bumper.py``, ``proxies/bumper.py`` and one line in each table. These
tests drive a robot into a wall and read its bumpers in-process and over Zenoh, and show that a
kind registered in the tables alone is found by both the world and the device server.
"""

from __future__ import annotations

import types

import pytest
from conftest import BOT_DEFINE
from serverfix import server_fixture  # noqa: F401  (the "server" fixture)
from zenstage.proxies import BumperProxy, PlayerClient, PlayerError, Position2dProxy, wire
from zenstage.server.service import devices, interfaces
from zenstage.server.service.inprocess import InProcessTransport
from zenstage.server.service.interfaces import bumper as bumper_iface
from zenstage.server.sim import kinds
from zenstage.server.sim import world as world_mod
from zenstage.server.sim.models.bumper import BumperArray, BumperModel, load_bumper
from zenstage.server.sim.worldfile import WorldFileError

#: A bot (front face at x = +0.18 about its pose) with two front bumpers 2 cm ahead of it,
#: each a 0.2 m segment across the heading: left y 0..0.2, right y -0.2..0; and one at the back.
BUMPER_WORLD = (
    BOT_DEFINE
    + """
interval_sim 100
wall( name "wall" pose [1 0.12 0 0] size [0.1 0.2 0.5] )
bot( name "r0" pose [0 0 0 0]
  bumper( bcount 3 blength 0.2
          bpose[0] [ 0.2  0.1 0.1 0 ]
          bpose[1] [ 0.2 -0.1 0.1 0 ]
          bpose[2] [ -0.28 0 0.1 180 ] blength[2] 0.3 )
)
"""
)


def _drive_into_wall(client: PlayerClient, steps: int = 100) -> list[tuple[int, ...]]:
    pos, bump = Position2dProxy(client, 0), BumperProxy(client, 0)
    seen = []
    for _ in range(steps):
        client.Read()
        seen.append(tuple(bump.IsBumped(i) for i in range(bump.GetCount())))
        pos.SetSpeed(0.1, 0.0)  # 1 cm a step: stopped less than 1 cm short of the wall
    return seen


def test_a_bumper_is_found_through_the_table_by_world_and_device_server(write_world):
    w = world_mod.load(write_world(BUMPER_WORLD), 0)
    (m,) = w.of_kind["bumper"]
    assert isinstance(m, kinds.KINDS["bumper"].model) and len(m.bumpers) == 3
    assert isinstance(w.sensors.array_of("bumper"), kinds.KINDS["bumper"].array)
    assert [b.length for b in m.bumpers] == [0.2, 0.2, 0.3]  # blength, then blength[2]
    srv = devices.DeviceServer(w, "t")
    assert [(d.interface, d.index) for d in srv.by_robot["r0"]] == [
        ("position2d", 0),
        ("bumper", 0),
    ]
    assert interfaces.INTERFACES["bumper"] is bumper_iface


def test_driven_into_a_wall_the_front_bumper_it_meets_is_pressed(write_world):
    w = world_mod.load(write_world(BUMPER_WORLD), 0)
    client = PlayerClient(transport=InProcessTransport(w), robot="r0")
    try:
        seen = _drive_into_wall(client)
        bump = BumperProxy(client, 0)
        assert bump.GetPoseCount() == 3
        p = bump.GetPose(2)
        assert (p.pose.px, p.pose.py, p.length, p.radius) == pytest.approx((-0.28, 0, 0.3, 0))
        with pytest.raises(PlayerError):
            bump.IsBumped(3)
    finally:
        client.close()
    assert seen[0] == (0, 0, 0)  # 0.77 m from the wall: nothing touches
    # the wall spans y 0.02..0.22: only the left front bumper (y 0..0.2) meets it
    assert seen[-1] == (1, 0, 0)
    assert w.drive.stall[0]
    first = seen.index((1, 0, 0))
    assert all(s == (1, 0, 0) for s in seen[first:])


def test_bumpers_over_zenoh(server, write_world):
    endpoint, _ = server(write_world(BUMPER_WORLD))
    client = PlayerClient(connect=endpoint, robot="r0", timeout=10.0)
    try:
        seen = _drive_into_wall(client)
        assert BumperProxy(client, 0).IsAnyBumped()
    finally:
        client.close()
    assert seen[0] == (0, 0, 0) and seen[-1] == (1, 0, 0)


def test_a_kind_added_to_the_tables_alone_is_served(write_world, monkeypatch):
    """A kind is one line in KINDS plus one in INTERFACES: nothing else names it. Stage's
    ``gripper`` (a type zenstage does not simulate) is given the bumper's model and array."""
    handler = types.SimpleNamespace(**{k: getattr(bumper_iface, k) for k in dir(bumper_iface)})
    handler.NAME = "gripper"
    kind = kinds.Kind(BumperModel, load_bumper, BumperArray, ("gripper",))
    monkeypatch.setitem(kinds.KINDS, "gripper", kind)
    monkeypatch.setitem(interfaces.INTERFACES, "gripper", handler)
    text = BUMPER_WORLD.replace("  bumper(", "  gripper(")
    w = world_mod.load(write_world(text), 0)
    assert len(w.of_kind["gripper"]) == 1 and not w.of_kind["bumper"]
    srv = devices.DeviceServer(w, "t")
    assert ("r0", "gripper", 0) in srv.devices
    for _ in range(100):
        w.set_speed("r0", 0.1, 0, 0)
        w.step()
    msg = wire.unpack(srv.data(srv.devices[("r0", "gripper", 0)]))
    assert msg["bumpers"] == b"\x01\x00\x00"


@pytest.mark.parametrize(
    "body, message",
    [
        ("bumper( bcount 0 )", "bcount must be 1..1024, got 0"),
        ("bumper( bcount 2 blength -1 )", "blength must be >= 0 (m)"),
        ('bumper( bcount 1 bpose[0] [ 1 "x" 0 0 ] )', "bpose[0]"),
    ],
)
def test_bad_bumpers_are_one_line_naming_the_line(write_world, body, message):
    text = BOT_DEFINE + f'bot( name "r0"\n  {body}\n)\n'
    with pytest.raises(WorldFileError, match=r"test\.world:\d+") as e:
        world_mod.load(write_world(text), 0)
    assert message in str(e.value) and "\n" not in str(e.value)
