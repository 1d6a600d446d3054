"""Stage's ``camera`` model: a small RGB image rendered by casting one ray per column.

Configuration as ``libstage/model_camera.cc`` reads it: ``resolution [w h]`` (pixels),
``fov [horizontal vertical]`` (angles), ``range [min max]`` (m), ``pantilt [pan tilt]``.
zenstage adds ``floor_color`` and ``sky_color`` (X11 names) for the background.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...casters import Caster, trig
from ...casters.rays import CAMERA, CameraView, Rays, one_robot, place_rays
from .. import colors
from ..worldfile import Entity, WorldFileError
from .array import AllHitsArray, Mount
from .model import Model

#: Stage's camera defaults (model_camera.cc): 32x32 pixels, fov 70 x 40 deg, range 0.2..8 m.
DEFAULT_RESOLUTION = (32, 32)
DEFAULT_FOV = (math.radians(70.0), math.radians(40.0))
DEFAULT_RANGE = (0.2, 8.0)
#: Largest image side accepted (pixels); beyond it a world file is a typo.
MAX_IMAGE_SIDE = 4096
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
    if not (1 <= w <= MAX_IMAGE_SIDE and 1 <= h <= MAX_IMAGE_SIDE) or w != int(w) or h != int(h):
        raise WorldFileError(
            e.where("resolution"),
            f"resolution must be [width height] in whole pixels from 1 to {MAX_IMAGE_SIDE}",
        )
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


class CameraArray(AllHitsArray):
    """All cameras of a world: one pinhole ray per column, every hit painted by depth.

    Its rays are cast on their own (a camera wants every hit of a ray, not the first), and the
    caster paints each camera's hits (``Caster.paint``, given the camera's ``CameraView``).
    """

    ray_kind = CAMERA
    #: the rays of the last cast (origins, headings, distances), kept for drawing
    last_rays: tuple | None = None

    def __init__(self, models: list[CameraModel], mounts: list[Mount]) -> None:
        self.models = models
        local, slot, length, cam, offs, zs = [], [], [], [], [], []
        self.pixel_base: list[int] = []
        base = 0
        for ci, (m, (s, pose, base_z)) in enumerate(zip(models, mounts, strict=True)):
            f = (m.width / 2.0) / math.tan(m.hfov / 2.0)
            u = np.arange(m.width) + 0.5
            off = trig.arctan((m.width / 2.0 - u) / f)
            for o in off:
                local.append((pose[0], pose[1], pose[2] + m.pan + o))
                slot.append(s)
                length.append(m.range_max)
                cam.append(ci)
                offs.append(o)
                zs.append(base_z + m.size[2] / 2.0)
            self.pixel_base.append(base)
            base += m.width * m.height
        self.n_pixels = base
        self.local = np.array(local, dtype=float).reshape(-1, 3)
        self.slot = np.array(slot, dtype=np.int64)
        self._kind = np.full(len(self.slot), CAMERA, dtype=np.int64)  # the batch's ray kinds
        self._robot = one_robot(self.slot)  # the one robot carrying every camera, if one
        self.length = np.array(length)
        self.cam = np.array(cam, dtype=np.int64)
        self.offset = np.array(offs)
        self.z = np.array(zs)
        self.column = (
            np.concatenate([np.arange(m.width) for m in models]) if models else np.zeros(0)
        )
        cos, column = trig.cos_sin(self.offset)[0], self.column.astype(np.int64)
        self._views = [
            CameraView((m.height / 2.0) / math.tan(m.vfov / 2.0), math.tan(m.tilt),
                       float(m.range_min), cos, self.z, column)
            for m in models
        ]  # fmt: skip
        self.images: list[np.ndarray] = [
            np.zeros((m.height, m.width, 3), dtype=np.uint8) for m in models
        ]
        self._background = [self._sky_floor(m) for m in models]

    @staticmethod
    def _sky_floor(m: CameraModel) -> np.ndarray:
        img = np.empty((m.height, m.width, 3), dtype=np.uint8)
        horizon = m.height // 2 + int(
            round(math.tan(m.tilt) * (m.height / 2) / math.tan(m.vfov / 2))
        )
        horizon = min(max(horizon, 0), m.height)
        img[:horizon] = np.round(np.array(m.sky_color[:3]) * 255)
        img[horizon:] = np.round(np.array(m.floor_color[:3]) * 255)
        return img

    @property
    def needs_moving_bodies(self) -> bool:
        """Whether a step must move the robot bodies before this array is cast: a camera sees
        every body (unless the world has no camera rays)."""
        return len(self.local) > 0

    def reading(self, k: int) -> np.ndarray:
        """Camera ``k``'s current image (H x W x 3, uint8)."""
        return self.images[k]

    def update(self, caster: Caster, poses: np.ndarray, rng=None) -> None:
        if len(self.local) == 0:
            return
        ox, oy, ang = place_rays(self.local, self.slot, poses, self._robot)
        ri, si, t = caster.all_hits(Rays(ox, oy, ang, self.length, self.z, self.slot, self._kind))
        self.last_rays = (ox, oy, ang)  # kept for drawing
        first_ray = 0
        self.images = []
        for m, bg, view in zip(self.models, self._background, self._views, strict=True):
            lo, hi = np.searchsorted(ri, [first_ray, first_ray + m.width])
            img = bg.copy()
            if hi > lo:
                caster.paint(img, ri[lo:hi], si[lo:hi], t[lo:hi], view)
            self.images.append(img)
            first_ray += m.width
