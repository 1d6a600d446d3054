"""Rays and the segments they hit: the records every sensor and the ray casters share.

Ray kinds (what a ray can see), :class:`Segments` (obstacle outlines and who owns them),
:class:`Rays`, :class:`Hits`, :class:`CameraView` (what a camera painter needs), and the two
helpers sensors use to lay out their rays: :func:`ray_fan` (Stage's sample angles) and
:func:`place_rays` (robot frame -> world).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

#: Ray kinds: what a ray can see, one row of ``Segments.visible`` each (Stage's ranger_match,
#: blob_match; a camera sees any body, a bumper what a robot can collide with). The scene says
#: which bodies each kind sees (``server/sim/scene.py``, ``VISIBILITY``).
RANGER, BLOB, CAMERA, BODY = 0, 1, 2, 3
RAY_KINDS = 4
#: Kinds whose rays see bodies at any height (a camera projects them); the others only bodies
#: whose height range holds the ray's height.
ANY_HEIGHT = (False, False, True, False)


@dataclass
class Segments:
    """Segments and who they belong to. ``slot`` is the robot slot (-1 for static)."""

    edges: np.ndarray  # (S, 4) x0 y0 x1 y1
    model: np.ndarray  # (S,) model index
    slot: np.ndarray  # (S,) robot slot or -1
    visible: np.ndarray  # (RAY_KINDS, S) bool: seen by RANGER, BLOB, CAMERA, BODY rays
    ranger_return: np.ndarray  # (S,) intensity
    color: np.ndarray  # (S, 4) RGBA
    zmin: np.ndarray
    zmax: np.ndarray

    @property
    def rgb(self) -> np.ndarray:
        """Colours packed as 0x00RRGGBB ints (what blobs are matched on), computed once."""
        if getattr(self, "_rgb", None) is None or len(self._rgb) != len(self.color):
            c8 = np.round(self.color[:, :3] * 255).astype(np.int64)
            self._rgb = (c8[:, 0] << 16) | (c8[:, 1] << 8) | c8[:, 2]
        return self._rgb

    @staticmethod
    def empty() -> Segments:
        return Segments(
            np.zeros((0, 4)),
            np.zeros(0, dtype=np.int64),
            np.zeros(0, dtype=np.int64),
            np.zeros((RAY_KINDS, 0), dtype=bool),
            np.zeros(0),
            np.zeros((0, 4)),
            np.zeros(0),
            np.zeros(0),
        )

    @staticmethod
    def concat(parts: list[Segments]) -> Segments:
        parts = [p for p in parts if len(p.edges)] or [Segments.empty()]
        return Segments(
            np.vstack([p.edges for p in parts]),
            np.concatenate([p.model for p in parts]),
            np.concatenate([p.slot for p in parts]),
            np.hstack([p.visible for p in parts]),
            np.concatenate([p.ranger_return for p in parts]),
            np.vstack([p.color for p in parts]),
            np.concatenate([p.zmin for p in parts]),
            np.concatenate([p.zmax for p in parts]),
        )

    def take(self, idx: np.ndarray) -> Segments:
        return Segments(
            self.edges[idx],
            self.model[idx],
            self.slot[idx],
            self.visible[:, idx],
            self.ranger_return[idx],
            self.color[idx],
            self.zmin[idx],
            self.zmax[idx],
        )


@dataclass
class Rays:
    """A batch of rays: origins, headings (rad), lengths (m), heights (m), owner slot, kind."""

    ox: np.ndarray
    oy: np.ndarray
    angle: np.ndarray
    length: np.ndarray
    z: np.ndarray
    slot: np.ndarray  # the robot carrying the sensor (-1 static): its own body is invisible
    kind: int | np.ndarray  # one kind for all rays, or one per ray

    def kind_array(self) -> np.ndarray:
        return np.broadcast_to(np.asarray(self.kind, dtype=np.int64), self.ox.shape)


@dataclass
class Hits:
    """First hit per ray: distance (``length`` on a miss) and segment index (-1 on a miss)."""

    dist: np.ndarray
    seg: np.ndarray


class CameraView(NamedTuple):
    """What painting one camera's image needs besides its hits (``Caster.paint``).

    A hit at distance t of ray r, on a segment spanning heights zmin..zmax, lies at depth
    ``max(t * cos[r], 1e-6)`` and covers the image rows ``ceil(top - 0.5) .. floor(bot - 0.5)``
    of column ``column[r]``, where ``top = H/2 - fv * ((zmax - z[r]) / depth - tilt)`` and
    ``bot`` likewise with zmin; hits nearer than ``range_min`` are not seen.
    """

    fv: float  # focal length in rows: (H / 2) / tan(vfov / 2)
    tilt: float  # tan(tilt)
    range_min: float  # m
    cos: np.ndarray  # (R,) cosine of each ray's angle off the optical axis
    z: np.ndarray  # (R,) each ray's height (its camera's), m
    column: np.ndarray  # (R,) each ray's image column (int64)


def color_bytes(seg: Segments) -> np.ndarray:
    """The segments' colours as (S, 3) uint8 RGB, what a camera paints."""
    return np.round(seg.color[:, :3] * 255).astype(np.uint8)


def ray_fan(fov: float, samples: int) -> np.ndarray:
    """Stage's sample angles across a field of view: first at -fov/2, spaced fov/(n-1)."""
    if samples <= 1:
        return np.zeros(1)
    return -fov / 2.0 + np.arange(samples) * (fov / (samples - 1))


def one_robot(slot: np.ndarray) -> int | None:
    """The slot that carries every ray, if one robot carries them all (else None)."""
    if len(slot) and slot[0] >= 0 and slot[0] == slot[-1] and np.all(slot == slot[0]):
        return int(slot[0])
    return None


def place_rays(
    local: np.ndarray, slot: np.ndarray, poses: np.ndarray, robot: int | None = -1
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Ray origins and headings (R, 3) given in their robot's frame -> world coordinates.

    Rows with ``slot`` -1 belong to sensors on static models and are already in world frame.
    ``robot`` is :func:`one_robot` of ``slot`` when the caller has it (a plan made once), -1
    to work it out here.
    """
    if robot == -1:
        robot = one_robot(slot)
    if robot is not None:
        px, py, pa = poses[robot].tolist()  # one robot: scalar pose, four array operations
        c, s = math.cos(pa), math.sin(pa)
        lx, ly = local[:, 0], local[:, 1]
        return px + lx * c - ly * s, py + lx * s + ly * c, local[:, 2] + pa
    # the trig once per robot, then the same products and sums per ray, compiled (a
    # thousand sonar Pioneers: 4 ms of fancy indexing a step before): ``kernels.place_local``
    from .kernels import place_local

    return place_local(
        np.ascontiguousarray(local, dtype=float), np.ascontiguousarray(slot, dtype=np.int64),
        np.ascontiguousarray(poses, dtype=float),
    )  # fmt: skip
