"""Stage's ``blobfinder`` model: colour blobs seen along one ray per image column.

Configuration as ``libstage/model_blobfinder.cc`` reads it: ``colors_count`` and ``colors``
(X11 names; only these colours are reported when given), ``image [w h]`` in pixels, ``range``
(m), ``fov`` and ``pan`` (angles).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from .. import colors
from ..worldfile import Entity, WorldFileError
from .model import Model

#: Stage's defaults: DEFAULT_BLOBFINDERSCANWIDTH/HEIGHT, range 12 m, fov 60 deg, pan 0.
DEFAULT_IMAGE = (80, 60)
DEFAULT_RANGE = 12.0
DEFAULT_FOV = math.pi / 3.0


@dataclass
class BlobfinderModel(Model):
    channels: list[colors.RGBA] = field(default_factory=list)
    channel_names: list[str] = field(default_factory=list)
    width: int = DEFAULT_IMAGE[0]
    height: int = DEFAULT_IMAGE[1]
    range: float = DEFAULT_RANGE
    fov: float = DEFAULT_FOV
    pan: float = 0.0


def load_blobfinder(e: Entity, m: BlobfinderModel) -> None:
    count = e.read_int("colors_count", 0)
    names = e.read_strings("colors")
    if e.has("colors") and count != len(names):
        raise WorldFileError(
            e.where("colors"), f"colors_count is {count} but {len(names)} colors are given"
        )
    for n in names:
        c = colors.lookup(n)
        if c is None:
            raise WorldFileError(e.where("colors"), f'unknown colour "{n}" (expected an X11 name)')
        m.channels.append(c)
        m.channel_names.append(n)
    w, h = e.read_tuple("image", "ff", DEFAULT_IMAGE)
    if w < 1 or h < 1 or w != int(w) or h != int(h):
        raise WorldFileError(e.where("image"), "image must be [width height] in whole pixels >= 1")
    m.width, m.height = int(w), int(h)
    m.range = e.read_length("range", DEFAULT_RANGE)
    if m.range <= 0:
        raise WorldFileError(e.where("range"), "range must be positive (m)")
    m.fov = e.read_angle("fov", DEFAULT_FOV)
    if not 0 < m.fov <= 2 * math.pi:
        raise WorldFileError(e.where("fov"), "fov must be in (0, 360] degrees")
    m.pan = e.read_angle("pan", 0.0)
