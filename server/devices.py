"""Player's role without the transport: which devices each robot offers, their data messages,
commands and requests, all as ``proxies.wire`` messages.

``server/service.py`` puts this on Zenoh; ``server/inprocess.py`` hands the same messages to a
client in the same process. Keeping both on one implementation is what makes a seed give the
same trajectory over either transport.

Device order follows Stage's plugin (``GetUnusedModelOfType``): ``position2d:0`` is the robot,
then ``ranger:0, ranger:1 ...``, ``blobfinder:i``, ``camera:i`` in model-tree order, and
``diffwheels:0`` when the robot has zenstage's wheel properties.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..proxies import wire
from . import geometry
from .models.blobfinder import BlobfinderModel
from .models.camera import CameraModel
from .models.model import Model
from .models.position import PositionModel
from .models.ranger import RangerModel
from .world import World
from .worldfile import MAX_LENGTH_M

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

    def __post_init__(self) -> None:
        for name in [self.prefix, *self.world.robots]:
            if not name or set(name) & _KEY_FORBIDDEN:
                raise ValueError(f'name "{name}" cannot be used in a Zenoh key (no / * $ # ?)')
        for name, robot in self.world.robots.items():
            devs = [Device(name, "position2d", 0, robot)]
            if robot.wheels is not None:
                devs.append(Device(name, "diffwheels", 0, robot))
            counts: dict[str, int] = {}
            for m in robot.descendants():
                iface = _interface_of(m)
                if iface is None or self.world.root_mover(m) is not robot:
                    continue
                devs.append(Device(name, iface, counts.get(iface, 0), m))
                counts[iface] = counts.get(iface, 0) + 1
            self.by_robot[name] = devs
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
        w = self.world
        head = {"tick": self.tick, "step": w.step_count, "time": w.time}
        m = d.model
        if d.interface == "position2d":
            i = m.slot
            pos = w.drive.est[i].tolist()
            origin = self.state[d.robot].odom_origin
            if origin is not None:
                pos = list(_in_frame(origin, pos))
            return wire.pack(
                {
                    **head,
                    "pos": pos,
                    "vel": w.drive.vel[i].tolist(),
                    "stall": bool(w.drive.stall[i]),
                }
            )
        if d.interface == "diffwheels":
            i = m.slot
            return wire.pack(
                {
                    **head,
                    "encoders": w.drive.encoders[i].tolist(),
                    "speeds": w.drive.wheel_cmd[i].tolist(),
                }
            )
        if d.interface == "ranger":
            r = w.ranger_reading(m)
            return wire.pack(
                {**head, "ranges": wire.f32(r.ranges), "intensities": wire.f32(r.intensities)}
            )
        if d.interface == "blobfinder":
            blobs = w.blobs(m)
            return wire.pack(
                {
                    **head,
                    "width": m.width,
                    "height": m.height,
                    "blobs": [[getattr(b, f) for f in wire.BLOB_FIELDS] for b in blobs],
                }
            )
        if d.interface == "camera":
            img = w.image(m)
            return wire.pack(
                {
                    **head,
                    "width": m.width,
                    "height": m.height,
                    "format": "rgb8",
                    "image": np.ascontiguousarray(img, dtype=np.uint8).tobytes(),
                }
            )
        raise AssertionError(d.interface)

    def clock_dict(self) -> dict:
        w = self.world
        return {
            "tick": self.tick,
            "step": w.step_count,
            "time": w.time,
            "done": w.done,
            "episode": episode_dict(w),
        }

    def robot_data(self, robot: str) -> tuple[list[tuple[str, bytes]], bytes]:
        """A robot's per-device (key, payload) messages and the bundle of them with the clock."""
        msgs, entries = [], []
        for d in self.by_robot[robot]:
            payload = self.data(d)
            msgs.append((self.key(d), payload))
            entries.append([d.interface, d.index, payload])
        bundle = wire.pack({"tick": self.tick, "clock": self.clock_dict(), "devices": entries})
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

    def command(self, key: str, payload: bytes | None) -> None:
        """Apply a command (it takes effect at the next step). Raises WireError."""
        d, k = self._device(key)
        if k.leaf != "cmd":
            raise wire.WireError(f"key {key!r}: not a command key")
        msg = wire.unpack(payload, f"command on {key}")
        w = self.world
        slot = d.model.slot
        enabled = self.state[d.robot].motors_enabled
        if d.interface == "position2d":
            if "vel" in msg:
                vx, vy, va = wire.numbers(msg, "vel", 3, f"command on {key}")
                if enabled:
                    w.drive.set_speed(slot, vx, vy, va)
            elif "pos" in msg:
                x, y, a = wire.numbers(msg, "pos", 3, f"command on {key}")
                origin = self.state[d.robot].odom_origin
                if origin is not None:  # the goal is in odometry coordinates, as in Stage
                    x, y, a = geometry.compose(origin, (x, y, a))
                if enabled:
                    w.drive.goto(slot, x, y, a)
            else:
                raise wire.WireError(f"command on {key}: expected 'vel' or 'pos'")
        elif d.interface == "diffwheels":
            left, right = wire.numbers(msg, "wheels", 2, f"command on {key}")
            if enabled:
                w.drive.set_wheels(slot, left, right)
        else:
            raise wire.WireError(f"key {key!r}: {d.interface} takes no commands")

    # -- requests ---------------------------------------------------------------------------
    def request(self, key: str, payload: bytes | None) -> bytes:
        """Answer a device request; a bad one raises WireError."""
        d, k = self._device(key)
        what = f"request {k.req} on {key}"
        msg = wire.unpack(payload, what)
        w = self.world
        m = d.model
        if k.req == wire.REQ_GEOM:
            if d.interface in ("position2d", "diffwheels"):
                o, s = m.origin, m.size
                return wire.pack(
                    {"pose": [o[0], o[1], o[2], 0.0, 0.0, o[3]], "size": [s[1], s[0], s[2]]}
                )
            if d.interface == "ranger":
                p = m.pose
                return wire.pack(
                    {
                        "pose": [p[0], p[1], p[2], 0.0, 0.0, p[3]],
                        "size": [m.size[1], m.size[0], m.size[2]],
                        "element_poses": [
                            [s.pose[0], s.pose[1], s.pose[2], 0.0, 0.0, s.pose[3]]
                            for s in m.sensors
                        ],
                        "element_sizes": [[s.size[0], s.size[1], s.size[2]] for s in m.sensors],
                    }
                )
            p = m.pose
            return wire.pack(
                {
                    "pose": [p[0], p[1], p[2], 0.0, 0.0, p[3]],
                    "size": [m.size[1], m.size[0], m.size[2]],
                }
            )
        if d.interface == "ranger" and k.req == wire.REQ_CONFIG:
            if not m.sensors:
                raise wire.WireError(f"{what}: this ranger has no sensors")
            s0 = m.sensors[0]  # Stage's plugin describes only the first sensor
            return wire.pack(
                {
                    "min_angle": -s0.fov / 2.0,
                    "max_angle": s0.fov / 2.0,
                    "angular_res": s0.fov / s0.samples,
                    "min_range": s0.range_min,
                    "max_range": s0.range_max,
                    "range_res": w.resolution,
                    "frequency": 1.0 / w.interval_sim,
                }
            )
        if d.interface == "ranger" and k.req in (wire.REQ_SET_CONFIG, wire.REQ_POWER):
            raise wire.WireError(f"{what}: not supported (Stage's ranger ignores it too)")
        if d.interface == "position2d" and k.req == wire.REQ_SET_ODOM:
            x, y, a = wire.numbers(msg, "pose", 3, what)
            if w.drive.odom[m.slot]:
                w.drive.set_odometry(m.slot, x, y, a)
            else:  # gps: the estimate follows the true pose, in a moved frame (Stage's SetOdom)
                self.state[d.robot].odom_origin = _odom_origin(tuple(w.poses[m.slot]), (x, y, a))
            return wire.pack({"ok": True})
        if d.interface == "position2d" and k.req == wire.REQ_MOTOR_POWER:
            on = msg.get("enable")
            if not isinstance(on, bool):
                raise wire.WireError(f"{what}: 'enable' must be true or false")
            self.state[d.robot].motors_enabled = on
            if not on:
                w.drive.set_speed(m.slot, 0.0, 0.0, 0.0)
            return wire.pack({"ok": True})
        if d.interface == "diffwheels" and k.req == wire.REQ_SET_ENCODERS:
            left, right = wire.numbers(msg, "encoders", 2, what)
            w.drive.encoders[m.slot] = (left, right)
            return wire.pack({"ok": True})
        if d.interface == "diffwheels" and k.req == wire.REQ_CONFIG:
            g = m.wheels
            return wire.pack(
                {
                    "wheel_radius": g.radius,
                    "axle_length": g.axle,
                    "wheel_step": g.step,
                    "wheel_speed_max": g.speed_max,
                }
            )
        raise wire.WireError(f"{what}: unknown request for {d.interface}")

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
            w.reset(seed)
            for r in self.state:
                self.state[r] = RobotState()
            self.tick += 1
            return self.clock()
        if req == wire.SIM_EPISODE:
            return self.clock()
        if req == wire.SIM_SNAPSHOT:
            robot = msg.get("robot")
            if robot is not None and robot not in self.by_robot:
                raise wire.WireError(f"{what}: unknown robot {robot!r}")
            return wire.pack({"messages": self.all_data(robot)})
        raise wire.WireError(f"{what}: unknown request")


def _odom_origin(true: tuple, odom: tuple) -> tuple[float, float, float]:
    """The world pose of the odometry origin that makes ``true`` read as ``odom``."""
    da = true[2] - odom[2]
    c, s = math.cos(da), math.sin(da)
    return (true[0] - (odom[0] * c - odom[1] * s), true[1] - (odom[1] * c + odom[0] * s), da)


def _in_frame(origin: tuple, pose: tuple) -> tuple[float, float, float]:
    """A world pose in the frame whose origin lies at world pose ``origin``."""
    dx, dy = pose[0] - origin[0], pose[1] - origin[1]
    c, s = math.cos(origin[2]), math.sin(origin[2])
    return (dx * c + dy * s, dy * c - dx * s, math.remainder(pose[2] - origin[2], math.tau))


def _name(msg: dict, what: str) -> str:
    name = msg.get("name")
    if not isinstance(name, str) or not name:
        raise wire.WireError(f"{what}: 'name' must be a model name")
    return name


def _interface_of(m: Model) -> str | None:
    if isinstance(m, RangerModel):
        return "ranger"
    if isinstance(m, BlobfinderModel):
        return "blobfinder"
    if isinstance(m, CameraModel):
        return "camera"
    return None


def episode_dict(w: World) -> dict:
    e = w.episode
    return {
        "status": e.status,
        "robot": e.robot,
        "time": e.time,
        "collisions": dict(e.collisions),
    }
