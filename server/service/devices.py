"""Player's role without the transport: which devices each robot offers, their data messages,
commands and requests, all as ``proxies.wire`` messages.

``zenoh_service.py`` puts this on Zenoh; ``inprocess.py`` hands the same messages to a
client in the same process. Keeping both on one implementation is what makes a seed give the
same trajectory over either transport.

Which interfaces a model serves is its kind's line of the registry (``server/sim/kinds.py``), and
what an interface sends, takes and answers is its handler's (``interfaces/``). Device
order follows Stage's plugin (``GetUnusedModelOfType``): ``position2d:0`` is the robot (and
``diffwheels:0`` when it has zenstage's wheel properties), then each interface's devices
numbered in model-tree order (``ranger:0, ranger:1 ...``, ``blobfinder:i``, ``camera:i``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from ...proxies import wire
from ..sim.kinds import KINDS, kind_of
from ..sim.models.model import Model
from ..sim.models.position import PositionModel
from ..sim.world import World
from ..sim.worldfile import MAX_LENGTH_M
from .interfaces import INTERFACES

#: Interfaces of the robot's own base: only the robot's top position model serves them.
ROBOT_INTERFACES = ("position2d", "diffwheels")

_KEY_FORBIDDEN = set("/*$#?")


@dataclass
class Device:
    robot: str
    interface: str
    index: int
    model: Model

    @property
    def address(self) -> str:
        return f"{self.interface}:{self.index}"


@dataclass
class RobotState:
    motors_enabled: bool = True
    #: Stage's ``est_origin`` of a gps-localised robot once SetOdometry has moved it: the world
    #: pose of the odometry frame's origin (None: odometry is the world frame).
    odom_origin: tuple[float, float, float] | None = None


@dataclass
class DeviceServer:
    """Devices of every robot of ``world``, served under key prefix ``prefix``."""

    world: World
    prefix: str
    devices: dict[tuple[str, str, int], Device] = field(default_factory=dict)
    by_robot: dict[str, list[Device]] = field(default_factory=dict)
    state: dict[str, RobotState] = field(default_factory=dict)
    tick: int = 0  # increases on every step and every reset; never goes back
    #: command key -> its device, for keys spelt as the server spells them (one per device)
    _cmd_keys: dict[str, Device] = field(default_factory=dict, repr=False)
    #: robot -> (device, its handler's ``data``, its data key) per device, looked up once: a
    #: step's publish then resolves no handler and builds no key
    _data_plan: dict[str, list[tuple[Device, Callable[..., dict], str]]] = field(
        default_factory=dict, repr=False
    )

    def __post_init__(self) -> None:
        for name in [self.prefix, *self.world.robots]:
            if not name or set(name) & _KEY_FORBIDDEN:
                raise ValueError(f'name "{name}" cannot be used in a Zenoh key (no / * $ # ?)')
        for name in self.world.robots:
            if name in wire.RESERVED:
                raise ValueError(f'no robot may be called "{name}" (a word of zenstage\'s keys)')
        for name, robot in self.world.robots.items():
            counts: dict[str, int] = {}
            devs = []
            for m in [robot, *robot.descendants()]:
                if m is not robot and self.world.root_mover(m) is not robot:
                    continue
                for iface in KINDS[kind_of(m)].interfaces:
                    if m is not robot and iface in ROBOT_INTERFACES:
                        continue  # a carried base's drive is ignored (the World warns)
                    if not INTERFACES[iface].applies(m):
                        continue
                    devs.append(Device(name, iface, counts.get(iface, 0), m))
                    counts[iface] = counts.get(iface, 0) + 1
            self.by_robot[name] = devs
            self._data_plan[name] = [(d, INTERFACES[d.interface].data, self.key(d)) for d in devs]
            self.state[name] = RobotState()
            for d in devs:
                self.devices[(name, d.interface, d.index)] = d

    # -- data -------------------------------------------------------------------------------
    def key(self, d: Device, leaf: str = "data") -> str:
        return wire.device_key(self.prefix, d.robot, d.interface, d.index, leaf)

    def clock(self) -> bytes:
        return wire.pack(self.clock_dict())

    def data(self, d: Device) -> bytes:
        """The current data message of one device."""
        return wire.pack(self._body(d))

    def _body(self, d: Device) -> dict:
        w = self.world
        return {
            "tick": self.tick,
            "step": w.step_count,
            "time": w.time,
            **INTERFACES[d.interface].data(self, d),
        }

    def clock_dict(self) -> dict:
        w = self.world
        return {
            "tick": self.tick,
            "step": w.step_count,
            "time": w.time,
            "done": w.done,
            "episode": episode_dict(w),
        }

    def robot_data(
        self, robot: str, per_device: bool = True
    ) -> tuple[list[tuple[str, bytes]], bytes]:
        """A robot's step: its per-device (key, payload) messages (only if ``per_device``: a
        step packs what someone listens to) and the bundle of every device's data with the
        clock, packed once (what a PlayerClient reads: one message per robot per step)."""
        w = self.world
        tick, step, now = self.tick, w.step_count, w.time
        msgs, entries = [], []
        for d, data, key in self._data_plan[robot]:
            body = {"tick": tick, "step": step, "time": now, **data(self, d)}  # as _body
            entries.append([d.interface, d.index, body])
            if per_device:
                msgs.append((key, wire.pack(body)))
        bundle = wire.pack({"tick": tick, "clock": self.clock_dict(), "devices": entries})
        return msgs, bundle

    def all_data(self, robot: str | None = None) -> list[tuple[str, bytes]]:
        """(key, payload) of every device (of one robot if given), then the clock."""
        out = []
        robots = [robot] if robot else list(self.by_robot)
        for r in robots:
            for d in self.by_robot[r]:
                out.append((self.key(d), self.data(d)))
        out.append((wire.clock_key(self.prefix), self.clock()))
        return out

    # -- commands ---------------------------------------------------------------------------
    def _device(self, key: str) -> tuple[Device, wire.DeviceKey]:
        k = wire.parse_device_key(key)
        if k.prefix != self.prefix:
            raise wire.WireError(f"key {key!r}: not this server ({self.prefix})")
        d = self.devices.get((k.robot, k.interface, k.index))
        if d is None:
            raise wire.WireError(f"key {key!r}: no such device")
        return d, k

    def command_device(self, key: str) -> Device:
        """The device a command key names (raises WireError). Lockstep resolves the same key
        every step: a good one is kept (at most one entry per device, so input cannot grow it)."""
        d = self._cmd_keys.get(key)
        if d is None:
            d, k = self._device(key)
            if k.leaf != "cmd":
                raise wire.WireError(f"key {key!r}: not a command key")
            if key == self.key(d, "cmd"):  # "r0/position2d/00/cmd" works, but is not kept
                self._cmd_keys[key] = d
        return d

    def command(self, key: str, payload: bytes | None, d: Device | None = None) -> None:
        """Apply a command (it takes effect at the next step). Raises WireError."""
        d = d or self.command_device(key)
        msg = wire.unpack(payload, f"command on {key}")
        INTERFACES[d.interface].command(self, d, msg, key)

    # -- requests ---------------------------------------------------------------------------
    def request(self, key: str, payload: bytes | None) -> bytes:
        """Answer a device request; a bad one raises WireError."""
        d, k = self._device(key)
        what = f"request {k.req} on {key}"
        msg = wire.unpack(payload, what)
        return wire.pack(INTERFACES[d.interface].request(self, d, k.req, msg, what))

    def reset(self, seed: int) -> None:
        """A fresh episode from ``seed``: the world, each robot's device state, a new tick."""
        self.world.reset(seed)
        for r in self.state:
            self.state[r] = RobotState()
        self.tick += 1

    def sim_request(self, req: str, payload: bytes | None) -> bytes:
        """Answer a simulation request (``<p>/sim/req/<req>``); raises WireError."""
        what = f"simulation request {req}"
        msg = wire.unpack(payload, what)
        w = self.world
        if req == wire.SIM_DEVICES:
            return wire.pack(
                {
                    "world": w.name,
                    "path": w.path,
                    "interval": w.interval_sim,
                    "robots": {
                        r: [[d.interface, d.index, d.model.name] for d in devs]
                        for r, devs in self.by_robot.items()
                    },
                }
            )
        if req == wire.SIM_GET_POSE:
            name = _name(msg, what)
            m = w.by_name.get(name)
            if m is None:
                raise wire.WireError(f"{what}: unknown model {name!r}")
            if isinstance(m, PositionModel) and m.name in w.robots:
                pose = w.poses[m.slot].tolist()
            else:
                pose = list(w.global_pose(m))
            return wire.pack({"pose": pose})
        if req == wire.SIM_SET_POSE:
            name = _name(msg, what)
            x, y, a = wire.numbers(msg, "pose", 3, what)
            if name not in w.robots:
                known = ", ".join(sorted(w.robots))
                raise wire.WireError(f"{what}: {name!r} is not a robot (robots: {known})")
            if max(abs(x), abs(y)) > MAX_LENGTH_M:  # as world files: no world is that wide
                raise wire.WireError(
                    f"{what}: ({x:g}, {y:g}) is out of range (at most {MAX_LENGTH_M:g} m)"
                )
            w.set_pose(name, x, y, a)
            return wire.pack({"ok": True})
        if req == wire.SIM_RESET:
            seed = msg.get("seed", 0)
            if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
                raise wire.WireError(f"{what}: 'seed' must be a non-negative integer")
            self.reset(seed)
            return self.clock()
        if req == wire.SIM_EPISODE:
            return self.clock()
        if req == wire.SIM_SNAPSHOT:
            robot = msg.get("robot")
            if robot is not None and not isinstance(robot, str):
                raise wire.WireError(f"{what}: 'robot' must be a robot name")
            if robot is not None and robot not in self.by_robot:
                raise wire.WireError(f"{what}: unknown robot {robot!r}")
            return wire.pack({"messages": self.all_data(robot)})
        if req == wire.SIM_SCENE:
            from .sceneinfo import scene_dict

            return wire.pack({"prefix": self.prefix, **scene_dict(w, self.by_robot)})
        raise wire.WireError(f"{what}: unknown request")


def _name(msg: dict, what: str) -> str:
    name = msg.get("name")
    if not isinstance(name, str) or not name:
        raise wire.WireError(f"{what}: 'name' must be a model name")
    return name


def episode_dict(w: World) -> dict:
    e = w.episode
    return {
        "status": e.status,
        "robot": e.robot,
        "time": e.time,
        "collisions": dict(e.collisions),
    }
