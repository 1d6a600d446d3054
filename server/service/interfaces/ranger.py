"""``ranger``: sonar, IR and laser rangers (Player's p_ranger.cc as Stage's plugin serves it).

Data: ``ranges`` and ``intensities`` (float32). Requests: geometry (with every element's pose
and size), configuration (of the first sensor, as Stage's plugin); no commands.
"""

from __future__ import annotations

from ....proxies import wire
from .common import no_commands, pose_size, unknown_request

NAME = "ranger"


def applies(model) -> bool:
    return True


def data(server, d) -> dict:
    r = server.world.reading(d.model)
    return {"ranges": wire.f32(r.ranges), "intensities": wire.f32(r.intensities)}


def command(server, d, msg: dict, key: str) -> None:
    raise no_commands(NAME, key)


def request(server, d, req: str, msg: dict, what: str) -> dict:
    m, w = d.model, server.world
    if req == wire.REQ_GEOM:
        return {
            **pose_size(m),
            "element_poses": [
                [s.pose[0], s.pose[1], s.pose[2], 0.0, 0.0, s.pose[3]] for s in m.sensors
            ],
            "element_sizes": [[s.size[0], s.size[1], s.size[2]] for s in m.sensors],
        }
    if req == wire.REQ_CONFIG:
        if not m.sensors:
            raise wire.WireError(f"{what}: this ranger has no sensors")
        s0 = m.sensors[0]  # Stage's plugin describes only the first sensor
        return {
            "min_angle": -s0.fov / 2.0,
            "max_angle": s0.fov / 2.0,
            "angular_res": s0.fov / s0.samples,
            "min_range": s0.range_min,
            "max_range": s0.range_max,
            "range_res": w.resolution,
            "frequency": 1.0 / w.interval_sim,
        }
    if req in (wire.REQ_SET_CONFIG, wire.REQ_POWER):
        raise wire.WireError(f"{what}: not supported (Stage's ranger ignores it too)")
    raise unknown_request(NAME, what)
