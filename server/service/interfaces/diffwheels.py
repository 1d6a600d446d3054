"""``diffwheels``: zenstage's Webots-style wheels (the e-puck's DifferentialWheels).

Served by position models with the wheel properties. Data: ``encoders`` (steps), ``speeds``
(the commanded steps/s). Command: ``wheels`` [left right] in steps/s. Requests: geometry (the
base's), set encoders, configuration (wheel radius, axle, step, top speed).
"""

from __future__ import annotations

from ....proxies import wire
from .common import unknown_request
from .position2d import body_geometry

NAME = "diffwheels"


def applies(model) -> bool:
    return model.wheels is not None


def data(server, d) -> dict:
    w, i = server.world, d.model.slot
    return {"encoders": w.drive.encoders[i].tolist(), "speeds": w.drive.wheel_cmd[i].tolist()}


def command(server, d, msg: dict, key: str) -> None:
    left, right = wire.numbers(msg, "wheels", 2, f"command on {key}")
    if server.state[d.robot].motors_enabled:
        server.world.drive.set_wheels(d.model.slot, left, right)


def request(server, d, req: str, msg: dict, what: str) -> dict:
    m = d.model
    if req == wire.REQ_GEOM:
        return body_geometry(m)
    if req == wire.REQ_SET_ENCODERS:
        left, right = wire.numbers(msg, "encoders", 2, what)
        server.world.drive.encoders[m.slot] = (left, right)
        return {"ok": True}
    if req == wire.REQ_CONFIG:
        g = m.wheels
        return {
            "wheel_radius": g.radius,
            "axle_length": g.axle,
            "wheel_step": g.step,
            "wheel_speed_max": g.speed_max,
        }
    raise unknown_request(NAME, what)
