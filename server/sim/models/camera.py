"""Stage's ``camera`` model: a small RGB image rendered by casting one ray per column.

Configuration as ``libstage/model_camera.cc`` reads it: ``resolution [w h]`` (pixels),
``fov [horizontal vertical]`` (angles), ``range [min max]`` (m), ``pantilt [pan tilt]``.
zenstage adds ``floor_color`` and ``sky_color`` (X11 names) for the background.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...casters.raycast import BRUTE_FORCE_MAX_PAIRS, CAMERA, RayCaster, Rays, one_robot, place_rays
from .. import colors
from ..worldfile import Entity, WorldFileError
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


class CameraArray:
    """All cameras of a world: one pinhole ray per column, every hit painted by depth.

    Its rays never share a matrix with other sensors' (a camera wants every hit of a ray, not
    the first): :meth:`prepare` plans its own precomputed mask when the world is small.
    """

    ray_kind = CAMERA
    #: the rays of the last cast (origins, headings, distances), kept for drawing
    last_rays: tuple | None = None
    plan: tuple | None = None

    def __init__(self, models: list[CameraModel], mounts: list[tuple[int, tuple, float]]) -> None:
        self.models = models
        local, slot, length, cam, offs, zs = [], [], [], [], [], []
        self.pixel_base: list[int] = []
        base = 0
        for ci, (m, (s, pose, base_z)) in enumerate(zip(models, mounts, strict=True)):
            f = (m.width / 2.0) / math.tan(m.hfov / 2.0)
            u = np.arange(m.width) + 0.5
            off = np.arctan((m.width / 2.0 - u) / f)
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
        self._cos: np.ndarray | None = None  # cos(offset), for the compiled painter
        self._rgb_of: object | None = None  # the Segments whose colours self._rgb holds
        self._rgb = np.zeros((0, 3), np.uint8)
        self.z = np.array(zs)
        self.column = (
            np.concatenate([np.arange(m.width) for m in models]) if models else np.zeros(0)
        )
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

    def rays(self) -> Rays:
        """This array's rays at the origin (for planning a precomputed mask)."""
        n = len(self.local)
        return Rays(np.zeros(n), np.zeros(n), np.zeros(n), self.length, self.z, self.slot, CAMERA)

    def prepare(self, caster: RayCaster, start_poses: np.ndarray) -> None:
        """A precomputed mask over static segments, when rays x segments is small enough."""
        self.plan = None
        if len(self.local) == 0 or getattr(caster, "compiled", False):
            return  # the compiled caster needs no plan
        caster.update(start_poses)
        if len(self.local) * len(caster.current.edges) <= BRUTE_FORCE_MAX_PAIRS:
            plan = caster.fused_plan(caster.static_mask(self.rays()))
            self.plan = plan if plan[2] is not None else None

    @property
    def needs_moving_bodies(self) -> bool:
        """Whether a step must move the robot bodies before this array is cast."""
        return len(self.local) > 0 and self.plan is None

    def reading(self, k: int) -> np.ndarray:
        """Camera ``k``'s current image (H x W x 3, uint8)."""
        return self.images[k]

    def update(self, caster: RayCaster, poses: np.ndarray, rng=None) -> None:
        if len(self.local) == 0:
            return
        plan = self.plan
        ox, oy, ang = place_rays(self.local, self.slot, poses, self._robot)
        if plan is not None:
            ri, si, t = caster.all_hits_masked(ox, oy, ang, self.length, plan)
        else:
            # the compiled caster takes a kind per ray as it is (the reference wants one kind)
            kind = self._kind if getattr(caster, "compiled", False) else CAMERA
            rays = Rays(ox, oy, ang, self.length, self.z, self.slot, kind)
            ri, si, t = caster.all_hits(rays)
        self.last_rays = (ox, oy, ang)  # kept for drawing
        seg = caster.current
        paint = self._paint_compiled if getattr(caster, "compiled", False) else self._paint
        first_ray = 0
        self.images = []
        for m, bg in zip(self.models, self._background, strict=True):
            lo, hi = np.searchsorted(ri, [first_ray, first_ray + m.width])
            self.images.append(paint(m, bg, ri[lo:hi], si[lo:hi], t[lo:hi], seg))
            first_ray += m.width

    def _paint_compiled(self, m: CameraModel, background: np.ndarray, ri, si, t, seg):
        """:meth:`_paint`'s image, painted by a compiled loop (``server/casters/fastpaint.py``)."""
        from ...casters.fastpaint import paint

        img = background.copy()
        if len(ri) == 0:
            return img
        if self._cos is None:
            self._cos = np.cos(self.offset)
        if self._rgb_of is not seg:  # the segments' colours as bytes, once per layout
            self._rgb = np.round(seg.color[:, :3] * 255).astype(np.uint8)
            self._rgb_of = seg
        rgb = self._rgb
        fv = (m.height / 2.0) / math.tan(m.vfov / 2.0)
        paint(img, ri, si, t, self._cos, self.z, seg.zmin, seg.zmax, rgb, self.column,
              m.height, fv, math.tan(m.tilt), float(m.range_min))  # fmt: skip
        return img

    def _visible(self, ri, si, t, seg):
        """Drop hits that the nearest hit of their column hides whole (exact, and cheap).

        A farther hit whose height range lies inside the nearest one's projects inside its
        rows, provided the nearest spans the camera's own height: then it paints nothing.
        """
        first = np.ones(len(ri), dtype=bool)
        first[1:] = ri[1:] != ri[:-1]
        if first.all():
            return ri, si, t
        start = np.maximum.accumulate(np.where(first, np.arange(len(ri)), 0))
        near = si[start]
        zc = self.z[ri]
        lo, hi = seg.zmin[near], seg.zmax[near]
        hidden = ~first & (lo <= seg.zmin[si]) & (hi >= seg.zmax[si]) & (lo <= zc) & (zc <= hi)
        keep = ~hidden
        return ri[keep], si[keep], t[keep]

    def _paint(self, m: CameraModel, background: np.ndarray, ri, si, t, seg) -> np.ndarray:
        """One camera's image from its hits (sorted by column, then distance).

        A z-buffer without a loop: a hit paints the rows of its span that no nearer hit of the
        same column covers (a running count of covering hits, per column, via one cumsum).
        """
        img = background.copy()
        keep = t >= m.range_min
        ri, si, t = ri[keep], si[keep], t[keep]
        if len(ri) == 0:
            return img
        ri, si, t = self._visible(ri, si, t, seg)
        h = m.height
        depth = np.maximum(t * np.cos(self.offset[ri]), 1e-6)
        fv = (h / 2.0) / math.tan(m.vfov / 2.0)
        tilt = math.tan(m.tilt)
        zc = self.z[ri]
        top = h / 2.0 - fv * ((seg.zmax[si] - zc) / depth - tilt)
        bot = h / 2.0 - fv * ((seg.zmin[si] - zc) / depth - tilt)
        rows = np.arange(h)[None, :]
        span = (rows >= np.ceil(top - 0.5)[:, None]) & (rows <= np.floor(bot - 0.5)[:, None])
        covered = np.cumsum(span, axis=0, dtype=np.int32)
        new_col = np.ones(len(ri), dtype=bool)
        new_col[1:] = ri[1:] != ri[:-1]
        start = np.maximum.accumulate(np.where(new_col, np.arange(len(ri)), 0))
        before = covered - span - np.where((start > 0)[:, None], covered[start - 1], 0)
        hit, row = np.nonzero(span & (before == 0))
        rgb = np.round(seg.color[si[hit], :3] * 255).astype(np.uint8)
        img[row, self.column[ri[hit]].astype(np.int64)] = rgb
        return img
