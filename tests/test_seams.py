"""The typed seams: every registered kind's sensor array, every interface handler and every
transport satisfies its protocol, and a kind added through the tables alone does too.

The protocols are ``server/sim/models/array.py`` (``SensorArray``: a ``FirstHitArray`` or an
``AllHitsArray``), ``server/service/interfaces`` (``InterfaceHandler``) and
``proxies/transport.py`` (``Transport``). Each member is checked to be there and, for a
method, to take the protocol's arguments.
"""

from __future__ import annotations

import inspect
import types

import numpy as np
import pytest
from conftest import BOT_DEFINE
from zenstage.proxies import PLAYER_DATAMODE_PUSH, PlayerClient, PlayerError, wire
from zenstage.proxies.transport import Transport
from zenstage.proxies.zenoh_transport import ZenohTransport
from zenstage.server.casters.raycast import BODY, Rays, place_rays
from zenstage.server.service import devices, interfaces
from zenstage.server.service.inprocess import InProcessTransport
from zenstage.server.service.interfaces import InterfaceHandler
from zenstage.server.service.interfaces.common import no_commands, pose_size, unknown_request
from zenstage.server.sim import kinds
from zenstage.server.sim import world as world_mod
from zenstage.server.sim.models.array import AllHitsArray, FirstHitArray, SensorArray
from zenstage.server.sim.models.model import Model

#: A robot carrying one model of every sensing kind, 0.8 m from a wall.
EVERY_KIND = (
    BOT_DEFINE
    + """
wall( name "wall" pose [1 0 0 0] size [0.1 1 0.5] )
bot( name "r0" pose [0 0 0 0]
  ranger( sensor( range [0 5] fov 30 samples 3 ) )
  blobfinder( )
  camera( )
  bumper( bcount 1 )
)
"""
)


def members(proto: type) -> dict[str, object]:
    """A protocol's members, its own and those of the protocols it extends: name -> the
    protocol's function (a method) or None (data)."""
    out: dict[str, object] = {}
    for cls in reversed(proto.__mro__):
        if not cls.__module__.startswith("zenstage"):
            continue
        out.update(dict.fromkeys(k for k in cls.__dict__.get("__annotations__", {})))
        out.update({k: v for k, v in cls.__dict__.items() if inspect.isfunction(v) and k[0] != "_"})
    return out


def assert_satisfies(obj: object, proto: type) -> None:
    assert isinstance(obj, proto), f"{obj!r} is no {proto.__name__}"
    for name, fn in members(proto).items():
        assert hasattr(obj, name), f"{obj!r} lacks {proto.__name__}.{name}"
        if fn is not None:
            n = len(inspect.signature(fn).parameters) - 1  # self aside
            inspect.signature(getattr(obj, name)).bind(*range(n))  # takes the protocol's args


def assert_one_sort(a: SensorArray) -> None:
    """An array is a FirstHitArray or an AllHitsArray, by subclassing, and says which."""
    first, alone = FirstHitArray in type(a).__mro__, AllHitsArray in type(a).__mro__
    assert first != alone, type(a)
    assert_satisfies(a, FirstHitArray if first else AllHitsArray)
    assert a.first_hit is first


def test_every_registered_sensing_kind_has_a_sensor_array(write_world):
    sensing = {name: k for name, k in kinds.KINDS.items() if k.array is not None}
    assert set(sensing) == {"ranger", "blobfinder", "camera", "bumper"}
    for kind in sensing.values():
        assert_one_sort(kind.array([], []))  # no models: still every member
    w = world_mod.load(write_world(EVERY_KIND), 0)
    w.step()
    assert list(w.sensors.arrays) == list(sensing)  # every kind, in registry order
    for name, a in w.sensors.arrays.items():
        assert isinstance(a, sensing[name].array)
        assert_one_sort(a)
        assert a.last_rays is not None  # every array cast this step
        assert a.reading(0) is not None


def test_every_interface_has_a_handler_that_satisfies_the_protocol():
    named = {i for k in kinds.KINDS.values() for i in k.interfaces}
    assert named <= set(interfaces.INTERFACES)
    for name, handler in interfaces.INTERFACES.items():
        assert_satisfies(handler, InterfaceHandler)
        assert name == handler.NAME


def test_every_transport_is_a_complete_transport(write_world):
    zenoh_t = ZenohTransport("tcp/127.0.0.1:7447", 0.1)  # not opened: no session
    inproc = InProcessTransport(world_mod.load(write_world(EVERY_KIND), 0))
    for t in (zenoh_t, inproc):
        assert_satisfies(t, Transport)
    assert (zenoh_t.queues, zenoh_t.passive) == (True, True)
    assert (inproc.queues, inproc.passive) == (False, False)
    inproc.pump(1.0)  # nothing queues: returns at once
    inproc.set_sync("r0", True)  # lockstep already
    with pytest.raises(PlayerError, match="lockstep only"):
        inproc.set_sync("r0", False)
    client = PlayerClient(transport=inproc, robot="r0")
    try:
        with pytest.raises(PlayerError, match="in-process is lockstep only"):
            client.SetDataMode(PLAYER_DATAMODE_PUSH)
        client.Read()
        assert client.step == 0
    finally:
        client.close()


# -- a kind added through the tables alone -------------------------------------------------
class BeamArray(FirstHitArray):
    """A test kind on Stage's ``gripper`` type (which zenstage does not simulate; a gripper's
    break beams are rays): one 1 m beam straight ahead of each, read as the distance it meets
    (what a robot's body touches: ``BODY`` rays). Written against the protocol alone."""

    ray_kind = BODY
    last_rays: tuple | None = None

    def __init__(self, models: list[Model], mounts: list) -> None:
        self.models = models
        self.local = np.array([pose for _s, pose, _z in mounts], dtype=float).reshape(-1, 3)
        self.slot = np.array([s for s, _p, _z in mounts], dtype=np.int64)
        self.z = np.array([z for _s, _p, z in mounts], dtype=float)
        self.length = np.ones(len(models))
        self.dist = self.length.copy()

    def update(self, caster, poses, rng) -> None:
        ox, oy, ang = place_rays(self.local, self.slot, poses)
        hits = caster.first_hits(Rays(ox, oy, ang, self.length, self.z, self.slot, BODY))
        self.finish(ox, oy, ang, hits, caster, rng)

    def finish(self, ox, oy, ang, hits, caster, rng) -> None:
        self.last_rays = (ox, oy, ang, hits.dist)
        self.dist = np.asarray(hits.dist, dtype=float).copy()

    def reading(self, k: int) -> float:
        return float(self.dist[k])


def _beam_handler() -> types.ModuleType:
    h = types.ModuleType("gripper")
    h.NAME = "gripper"
    h.applies = lambda model: True
    h.data = lambda server, d: {"range": server.world.reading(d.model)}

    def command(server, d, msg, key):
        raise no_commands("gripper", key)

    def request(server, d, req, msg, what):
        if req == wire.REQ_GEOM:
            return pose_size(d.model)
        raise unknown_request("gripper", what)

    h.command, h.request = command, request
    return h


@pytest.mark.parametrize("caster", ["compiled", "numpy"])
def test_a_kind_added_through_the_tables_alone_satisfies_the_protocols(
    write_world, monkeypatch, caster
):
    handler = _beam_handler()
    monkeypatch.setitem(kinds.KINDS, "gripper", kinds.Kind(Model, None, BeamArray, ("gripper",)))
    monkeypatch.setitem(interfaces.INTERFACES, "gripper", handler)
    assert_satisfies(handler, InterfaceHandler)
    text = EVERY_KIND.replace(
        "  bumper( bcount 1 )",
        "  bumper( bcount 1 )\n  gripper( pose [0.2 0 0.1 0] size [0.01 0.01 0.01] )",
    )
    w = world_mod.load(write_world(text), 0, caster=caster)
    a = w.sensors.array_of("gripper")
    assert isinstance(a, BeamArray) and a.first_hit
    assert_one_sort(a)
    srv = devices.DeviceServer(w, "t")
    dev = srv.devices[("r0", "gripper", 0)]
    seen = []
    for _ in range(30):
        w.set_speed("r0", 0.1, 0, 0)
        w.step()
        seen.append(wire.unpack(srv.data(dev))["range"])
    # the wall's face is at x 0.95, the beam starts 0.2 m ahead of the robot, which comes 1 cm
    # nearer each step
    assert seen == pytest.approx([0.95 - 0.2 - 0.01 * (k + 1) for k in range(30)], abs=1e-9)
    with pytest.raises(wire.WireError, match="unknown request for gripper"):
        srv.request(wire.request_key("t", "r0", "gripper", 0, "nonsense"), wire.pack({}))
