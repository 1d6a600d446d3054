"""``position2d``: the robot base (Player's p_position2d.cc): odometry, velocity, stall.

Data: ``pos`` (the odometry or gps estimate, in the odometry frame a SetOdometry moved),
``vel``, ``stall``. Commands: ``vel`` [vx vy va] (velocity control) or ``pos`` [x y a] (Stage's
position control, in odometry coordinates). Requests: geometry, set odometry, motor power.
"""

from __future__ import annotations

import math

from ....proxies import wire
from ...sim import geometry
from .common import unknown_request

NAME = "position2d"


def applies(model) -> bool:
    return True


def data(server, d) -> dict:
    w = server.world
    i = d.model.slot
    pos = w.drive.est[i].tolist()
    origin = server.state[d.robot].odom_origin
    if origin is not None:
        pos = list(in_frame(origin, pos))
    return {"pos": pos, "vel": w.drive.vel[i].tolist(), "stall": bool(w.drive.stall[i])}


def command(server, d, msg: dict, key: str) -> None:
    w = server.world
    slot = d.model.slot
    enabled = server.state[d.robot].motors_enabled
    what = f"command on {key}"
    if "vel" in msg:
        vx, vy, va = wire.numbers(msg, "vel", 3, what)
        if enabled:
            w.drive.set_speed(slot, vx, vy, va)
    elif "pos" in msg:
        x, y, a = wire.numbers(msg, "pos", 3, what)
        origin = server.state[d.robot].odom_origin
        if origin is not None:  # the goal is in odometry coordinates, as in Stage
            x, y, a = geometry.compose(origin, (x, y, a))
        if enabled:
            w.drive.goto(slot, x, y, a)
    else:
        raise wire.WireError(f"{what}: expected 'vel' or 'pos'")


def request(server, d, req: str, msg: dict, what: str) -> dict:
    w = server.world
    m = d.model
    if req == wire.REQ_GEOM:
        return body_geometry(m)
    if req == wire.REQ_SET_ODOM:
        x, y, a = wire.numbers(msg, "pose", 3, what)
        if w.drive.odom[m.slot]:
            w.drive.set_odometry(m.slot, x, y, a)
        else:  # gps: the estimate follows the true pose, in a moved frame (Stage's SetOdom)
            server.state[d.robot].odom_origin = odom_origin(tuple(w.poses[m.slot]), (x, y, a))
        return {"ok": True}
    if req == wire.REQ_MOTOR_POWER:
        on = msg.get("enable")
        if not isinstance(on, bool):
            raise wire.WireError(f"{what}: 'enable' must be true or false")
        server.state[d.robot].motors_enabled = on
        if not on:
            w.drive.set_speed(m.slot, 0.0, 0.0, 0.0)
        return {"ok": True}
    raise unknown_request(NAME, what)


def body_geometry(m) -> dict:
    """A base's geometry: the body's offset from the pose (origin) and its size."""
    o, s = m.origin, m.size
    return {"pose": [o[0], o[1], o[2], 0.0, 0.0, o[3]], "size": [s[1], s[0], s[2]]}


def odom_origin(true: tuple, odom: tuple) -> tuple[float, float, float]:
    """The world pose of the odometry origin that makes ``true`` read as ``odom``."""
    da = true[2] - odom[2]
    c, s = math.cos(da), math.sin(da)
    return (true[0] - (odom[0] * c - odom[1] * s), true[1] - (odom[1] * c + odom[0] * s), da)


def in_frame(origin: tuple, pose: tuple) -> tuple[float, float, float]:
    """A world pose in the frame whose origin lies at world pose ``origin``."""
    dx, dy = pose[0] - origin[0], pose[1] - origin[1]
    c, s = math.cos(origin[2]), math.sin(origin[2])
    return (dx * c + dy * s, dy * c - dx * s, math.remainder(pose[2] - origin[2], math.tau))
