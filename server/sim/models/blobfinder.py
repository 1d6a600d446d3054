"""Stage's ``blobfinder`` model: colour blobs seen along one ray per image column.

Configuration as ``libstage/model_blobfinder.cc`` reads it: ``colors_count`` and ``colors``
(X11 names; only these colours are reported when given), ``image [w h]`` in pixels, ``range``
(m), ``fov`` and ``pan`` (angles).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ...casters.jit import njit
from ...casters.protocol import Caster
from ...casters.raycast import BLOB, Hits, Rays, place_rays, ray_fan
from .. import colors
from ..worldfile import Entity, WorldFileError
from .array import FirstHitArray, Mount
from .model import Model

#: Stage's defaults: DEFAULT_BLOBFINDERSCANWIDTH/HEIGHT, range 12 m, fov 60 deg, pan 0.
DEFAULT_IMAGE = (80, 60)
DEFAULT_RANGE = 12.0
DEFAULT_FOV = math.pi / 3.0
#: Largest image side accepted (pixels); beyond it a world file is a typo.
MAX_IMAGE_SIDE = 4096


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
    if not (1 <= w <= MAX_IMAGE_SIDE and 1 <= h <= MAX_IMAGE_SIDE) or w != int(w) or h != int(h):
        raise WorldFileError(
            e.where("image"),
            f"image must be [width height] in whole pixels from 1 to {MAX_IMAGE_SIDE}",
        )
    m.width, m.height = int(w), int(h)
    m.range = e.read_length("range", DEFAULT_RANGE)
    if m.range <= 0:
        raise WorldFileError(e.where("range"), "range must be positive (m)")
    m.fov = e.read_angle("fov", DEFAULT_FOV)
    if not 0 < m.fov <= 2 * math.pi:
        raise WorldFileError(e.where("fov"), "fov must be in (0, 360] degrees")
    m.pan = e.read_angle("pan", 0.0)


#: Stage's blobfinder assumes every blob is this tall (m) when it sizes blobs vertically.
STAGE_BLOB_HEIGHT = 0.6


@dataclass
class Blob:
    """Player's ``player_blobfinder_blob_t`` (pixels, except range in metres)."""

    id: int
    color: int  # packed 0x00RRGGBB
    area: int
    x: int
    y: int
    left: int
    right: int
    top: int
    bottom: int
    range: float


def _trunc_div2(v: int) -> int:
    """C's integer division by 2 (towards zero), as Player's packing does."""
    return int(v / 2)


class BlobfinderArray(FirstHitArray):
    """All blobfinders of a world: one ray per image column, cast together each step."""

    ray_kind = BLOB
    #: the rays of the last cast (origins, headings, distances), kept for drawing
    last_rays: tuple | None = None

    def __init__(self, models: list[BlobfinderModel], mounts: list[Mount]) -> None:
        self.models = models
        local, slot, z, length, self.rows = [], [], [], [], []
        for m, (s, pose, base_z) in zip(models, mounts, strict=True):
            self.rows.append((len(local), m.width))
            for off in ray_fan(m.fov, m.width):
                local.append((pose[0], pose[1], pose[2] + m.pan + off))
                slot.append(s)
                z.append(base_z + m.size[2] / 2.0)
                length.append(m.range)
        self.local = np.array(local, dtype=float).reshape(-1, 3)
        self.slot = np.array(slot, dtype=np.int64)
        self.z = np.array(z)
        self.length = np.array(length)
        self.blobs: list[list[Blob]] = [[] for _ in models]
        #: each blobfinder's channel colours (packed RGB) -> blob id, the first channel winning
        self._wanted = [
            {colors.pack_rgb(c): i for i, c in reversed(list(enumerate(m.channels)))}
            for m in models
        ]

    def update(self, caster: Caster, poses: np.ndarray, rng: np.random.Generator) -> None:
        if len(self.local) == 0:
            return
        ox, oy, ang = place_rays(self.local, self.slot, poses)
        hits = caster.first_hits(Rays(ox, oy, ang, self.length, self.z, self.slot, BLOB))
        self.finish(ox, oy, ang, hits, caster, rng)

    def reading(self, k: int) -> list[Blob]:
        """Blobfinder ``k``'s current blobs."""
        return self.blobs[k]

    def finish(self, ox, oy, ang, hits: Hits, caster: Caster, rng=None) -> None:
        """Hits of this array's rays -> each blobfinder's blobs."""
        self.last_rays = (ox, oy, ang, hits.dist)  # kept for drawing
        rgb = caster.current.rgb
        self.blobs = [
            self._blobs(m, _color_runs(hits.seg[a : a + n], rgb), hits.dist[a : a + n], wanted)
            for m, (a, n), wanted in zip(self.models, self.rows, self._wanted, strict=True)
        ]

    @staticmethod
    def _blobs(
        m: BlobfinderModel, runs: np.ndarray, dist: np.ndarray, wanted: dict[int, int]
    ) -> list[Blob]:
        """Stage's scan: runs of consecutive samples hitting one colour become blobs.

        Colours are compared as packed 8-bit RGB (Stage compares floats within 1e-5; world
        colours are 8-bit X11 names, so the two agree). ``runs``: :func:`_color_runs` of the
        scan line; ``wanted``: channel colour -> id.
        """
        w, h = m.width, m.height
        y_rads_per_pixel = m.fov / h
        out: list[Blob] = []
        for s, e, k in runs.tolist():
            if k < 0 or (wanted and k not in wanted):
                continue
            rng = float(dist[s : e + 1].sum()) / (e - s + 1)  # np.mean's sum and division
            start_y = math.atan2(STAGE_BLOB_HEIGHT / 2.0, rng)
            top = max(h // 2 - int(start_y / y_rads_per_pixel), 0)
            bottom = min(h // 2 + int(start_y / y_rads_per_pixel), h)
            left, right = w - e - 1, w - s - 1
            dx, dy = right - left, top - bottom
            out.append(
                Blob(
                    id=wanted.get(k, 0),
                    color=k,
                    area=abs(dx * dy),
                    x=left + dx // 2,
                    y=bottom + _trunc_div2(dy),
                    left=left,
                    right=right,
                    top=top,
                    bottom=bottom,
                    range=rng,
                )
            )
        return out


@njit(cache=True)
def _color_runs(seg, rgb):  # pragma: no cover - compiled
    """(first, last, colour) of each run of consecutive columns that see one colour (packed
    RGB of the segment hit, -1 for a miss): a scan line's candidate blobs, in one call."""
    n = seg.shape[0]
    out = np.empty((n, 3), dtype=np.int64)
    m = 0
    s = 0
    prev = -1
    for e in range(n):
        k = rgb[seg[e]] if seg[e] >= 0 else -1
        if e > 0 and k != prev:
            out[m, 0], out[m, 1], out[m, 2] = s, e - 1, prev
            m += 1
            s = e
        prev = k
    if n > 0:
        out[m, 0], out[m, 1], out[m, 2] = s, n - 1, prev
        m += 1
    return out[:m]
