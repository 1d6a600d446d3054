"""Stage's ``camera`` model: a small RGB image rendered by casting one ray per column.

Configuration as ``libstage/model_camera.cc`` reads it: ``resolution [w h]`` (pixels),
``fov [horizontal vertical]`` (angles), ``range [min max]`` (m), ``pantilt [pan tilt]``.
zenstage adds ``floor_color`` and ``sky_color`` (X11 names) for the background.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .. import colors
from ..worldfile import Entity, WorldFileError
from .model import Model

#: Stage's camera defaults (model_camera.cc): 32x32 pixels, fov 70 x 40 deg, range 0.2..8 m.
DEFAULT_RESOLUTION = (32, 32)
DEFAULT_FOV = (math.radians(70.0), math.radians(40.0))
DEFAULT_RANGE = (0.2, 8.0)
#: Chosen background colours: a light grey floor and a pale sky, as Stage's GL view shows.
DEFAULT_FLOOR = "gray80"
DEFAULT_SKY = "white"


@dataclass
class CameraModel(Model):
    width: int = DEFAULT_RESOLUTION[0]
    height: int = DEFAULT_RESOLUTION[1]
    hfov: float = DEFAULT_FOV[0]
    vfov: float = DEFAULT_FOV[1]
    range_min: float = DEFAULT_RANGE[0]
    range_max: float = DEFAULT_RANGE[1]
    pan: float = 0.0
    tilt: float = 0.0
    floor_color: colors.RGBA = (0.8, 0.8, 0.8, 1.0)
    sky_color: colors.RGBA = (1.0, 1.0, 1.0, 1.0)


def _named_color(e: Entity, key: str, default: str) -> colors.RGBA:
    name = e.read_string(key, default)
    c = colors.lookup(name)
    if c is None:
        raise WorldFileError(e.where(key), f'unknown colour "{name}" (expected an X11 name)')
    return c


def load_camera(e: Entity, m: CameraModel) -> None:
    w, h = e.read_tuple("resolution", "ff", DEFAULT_RESOLUTION)
    if w < 1 or h < 1 or w != int(w) or h != int(h):
        raise WorldFileError(e.where("resolution"), "resolution must be [width height] >= 1 pixel")
    m.width, m.height = int(w), int(h)
    m.hfov, m.vfov = e.read_tuple("fov", "aa", DEFAULT_FOV)
    if not (0 < m.hfov < math.pi and 0 < m.vfov < math.pi):
        raise WorldFileError(
            e.where("fov"), "fov must be [horizontal vertical] in (0, 180) degrees"
        )
    m.range_min, m.range_max = e.read_tuple("range", "ll", DEFAULT_RANGE)
    if not 0 <= m.range_min < m.range_max:
        raise WorldFileError(e.where("range"), "range must be [min max] with 0 <= min < max")
    m.pan, m.tilt = e.read_tuple("pantilt", "aa", (0.0, 0.0))
    m.floor_color = _named_color(e, "floor_color", DEFAULT_FLOOR)
    m.sky_color = _named_color(e, "sky_color", DEFAULT_SKY)
