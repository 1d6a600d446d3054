"""``camera``: a colour camera (Player's p_camera.cc): one RGB image a step.

Data: ``width``, ``height``, ``format`` ("rgb8") and ``image`` (row-major bytes). Requests:
geometry; no commands.
"""

from __future__ import annotations

import numpy as np

from ....proxies import wire
from .common import no_commands, pose_size, unknown_request

NAME = "camera"


def applies(model) -> bool:
    return True


def data(server, d) -> dict:
    m = d.model
    img = server.world.reading(m)
    return {
        "width": m.width,
        "height": m.height,
        "format": "rgb8",
        "image": np.ascontiguousarray(img, dtype=np.uint8).tobytes(),
    }


def command(server, d, msg: dict, key: str) -> None:
    raise no_commands(NAME, key)


def request(server, d, req: str, msg: dict, what: str) -> dict:
    if req == wire.REQ_GEOM:
        return pose_size(d.model)
    raise unknown_request(NAME, what)
