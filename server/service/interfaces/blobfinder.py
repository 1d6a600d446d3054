"""``blobfinder``: Stage's blobfinder (Player's p_blobfinder.cc): the blobs of one image.

Data: ``width``, ``height`` and ``blobs`` (Player's blob fields, ``wire.BLOB_FIELDS``).
Requests: geometry; no commands.
"""

from __future__ import annotations

from ....proxies import wire
from .common import no_commands, pose_size, unknown_request

NAME = "blobfinder"


def applies(model) -> bool:
    return True


def data(server, d) -> dict:
    m = d.model
    blobs = server.world.reading(m)
    return {
        "width": m.width,
        "height": m.height,
        "blobs": [[getattr(b, f) for f in wire.BLOB_FIELDS] for b in blobs],
    }


def command(server, d, msg: dict, key: str) -> None:
    raise no_commands(NAME, key)


def request(server, d, req: str, msg: dict, what: str) -> dict:
    if req == wire.REQ_GEOM:
        return pose_size(d.model)
    raise unknown_request(NAME, what)
