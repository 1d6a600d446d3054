"""``bumper``: Stage's bumper array (Player's p_bumper.cc): which transducers are pressed.

Data: ``bumpers`` (one 0/1 byte per transducer, Player's player_bumper_data_t). Requests:
geometry (``bumper_def``: each transducer's pose [x y z roll pitch yaw], its length and radius
of curvature, 0 for Stage's straight bumpers); no commands.
"""

from __future__ import annotations

from ....proxies import wire
from .common import no_commands, pose_size, unknown_request

NAME = "bumper"


def applies(model) -> bool:
    return True


def data(server, d) -> dict:
    return {"bumpers": server.world.reading(d.model).tobytes()}


def command(server, d, msg: dict, key: str) -> None:
    raise no_commands(NAME, key)


def request(server, d, req: str, msg: dict, what: str) -> dict:
    m = d.model
    if req == wire.REQ_GEOM:
        return {
            **pose_size(m),
            "bumper_def": [
                [[b.pose[0], b.pose[1], b.pose[2], 0.0, 0.0, b.pose[3]], b.length, 0.0]
                for b in m.bumpers
            ],
        }
    raise unknown_request(NAME, what)
