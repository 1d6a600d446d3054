"""The reference ray caster: every ray against every segment, in numpy.

Obstacle outlines are segments: static ones (walls, blocks, traced bitmaps) in world
coordinates, and robot bodies as edge templates in their robot's frame, placed by ``update``.
A ray meets a segment when the segment is one it may see (:func:`may_see`: its kind, its
height, not its own robot) and the two cross within the ray's length (:func:`distances`).
No grid, no pruning: this is the oracle the compiled caster (``fastcast.py``) is checked
against ray for ray (``tests/test_fastcast.py``), so it is written to be checked by reading.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from .rays import (  # noqa: F401  (re-exported: the sensors' one import)
    ANY_HEIGHT,
    BLOB,
    BODY,
    CAMERA,
    RANGER,
    RAY_KINDS,
    CameraView,
    Hits,
    Rays,
    Segments,
    color_bytes,
    one_robot,
    place_rays,
    ray_fan,
)
from .trig import cos_sin

#: Chosen: at most this many (ray, segment) pairs in one matrix (memory, not answers): more
#: rays are cast in blocks of rows.
BRUTE_FORCE_MAX_PAIRS = 250_000
_EPS = 1e-12


def distances(ox, oy, angle, length, edges: np.ndarray) -> np.ndarray:
    """(R, S) distance along each ray to each segment it crosses within its length, inf if none.

    Ray o + t (cos a, sin a), segment p0 + u (p1 - p0): Cramer's rule on o + t d = p0 + u e
    gives t = (w x e) / (d x e) and u = (w x d) / (d x e) with w = p0 - o; a hit has
    0 <= u <= 1 and 0 <= t <= length (parallel lines, |d x e| <= 1e-12, never meet).
    """
    dx, dy = (v[:, None] for v in cos_sin(angle))  # the C library's (trig.py), not numpy's
    ex, ey = edges[:, 2] - edges[:, 0], edges[:, 3] - edges[:, 1]
    wx, wy = edges[:, 0] - ox[:, None], edges[:, 1] - oy[:, None]
    den = dx * ey - dy * ex
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (wx * ey - wy * ex) / den
        u = (wx * dy - wy * dx) / den
    hit = (np.abs(den) > _EPS) & (t >= 0.0) & (u >= 0.0) & (u <= 1.0) & (t <= length[:, None])
    return np.where(hit, t, np.inf)


def may_see(kind: np.ndarray, slot: np.ndarray, z: np.ndarray, seg: Segments) -> np.ndarray:
    """(R, S): the segments each ray may hit: those its kind sees, not its own robot's body,
    and holding its height unless its kind sees every height."""
    own = (seg.slot >= 0) & (seg.slot == slot[:, None])
    level = (seg.zmin <= z[:, None]) & (seg.zmax >= z[:, None])
    return seg.visible[kind] & ~own & (level | np.asarray(ANY_HEIGHT)[kind][:, None])


class RayCaster:
    """The :class:`~.protocol.Caster` in plain numpy: every ray against every segment."""

    skips_unseen_bodies = False  # the oracle takes no shortcut

    def __init__(self, static: Segments, robot_templates: Segments, n_robots: int) -> None:
        self.static = static
        self.templates = robot_templates  # edges in each robot's frame, ``slot`` set
        self.n_robots = n_robots
        self.current = Segments.concat([static, robot_templates])
        self._rgb = color_bytes(self.current)

    def update(self, poses: np.ndarray) -> None:
        """Place the robot bodies at ``poses`` (N, 3): x' = px + x c - y s, y' = py + x s + y c."""
        e = self.templates.edges
        p = np.asarray(poses, dtype=float)[self.templates.slot]
        c, s = cos_sin(p[:, 2])
        placed = self.current.edges[len(self.static.edges) :]
        for x, y in ((0, 1), (2, 3)):  # each end of every edge
            placed[:, x] = p[:, 0] + e[:, x] * c - e[:, y] * s
            placed[:, y] = p[:, 1] + e[:, x] * s + e[:, y] * c

    def _blocks(self, rays: Rays) -> Iterator[tuple[int, np.ndarray]]:
        """(first ray, (k, S) distances of k rays to every segment, inf where none)."""
        seg = self.current
        n, ns = len(rays.ox), len(seg.edges)
        if ns == 0:
            return
        kind = rays.kind_array()
        step = max(1, BRUTE_FORCE_MAX_PAIRS // ns)
        for lo in range(0, n, step):
            r = slice(lo, lo + step)
            t = distances(rays.ox[r], rays.oy[r], rays.angle[r], rays.length[r], seg.edges)
            yield lo, np.where(may_see(kind[r], rays.slot[r], rays.z[r], seg), t, np.inf)

    def first_hits(self, rays: Rays) -> Hits:
        """The nearest hit of every ray (its length and -1 on a miss; a tie: the lower index)."""
        dist = np.array(rays.length, dtype=float)
        seg = np.full(len(dist), -1, dtype=np.int64)
        for lo, t in self._blocks(rays):
            j = np.argmin(t, axis=1)
            d = t[np.arange(len(j)), j]
            hit = np.flatnonzero(d < np.inf)
            dist[lo + hit], seg[lo + hit] = d[hit], j[hit]
        return Hits(dist, seg)

    def first_hits_local(self, local, slot, poses, length, z, kind, robot):
        """The rays placed (``place_rays``), then :meth:`first_hits`."""
        ox, oy, ang = place_rays(local, slot, poses, robot)
        return ox, oy, ang, self.first_hits(Rays(ox, oy, ang, length, z, slot, kind))

    def all_hits(self, rays: Rays) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every hit (ray, segment, distance), sorted by ray, then distance, then segment."""
        ri, si, dist = [np.zeros(0, np.int64)], [np.zeros(0, np.int64)], [np.zeros(0)]
        for lo, t in self._blocks(rays):
            r, s = np.nonzero(t < np.inf)
            ri.append(lo + r)
            si.append(s)
            dist.append(t[r, s])
        ri, si, dist = np.concatenate(ri), np.concatenate(si), np.concatenate(dist)
        order = np.lexsort((si, dist, ri))
        return ri[order], si[order], dist[order]

    def paint(self, img, ri, si, t, view: CameraView) -> None:
        """One camera's hits into ``img`` (H x W x 3, uint8): each pixel shows the first hit, in
        (ray, distance) order, whose projected span (``CameraView``) covers it."""
        seen = t >= view.range_min
        ri, si, t = ri[seen], si[seen], t[seen]
        if len(ri) == 0:
            return
        h, seg = img.shape[0], self.current
        depth = np.maximum(t * view.cos[ri], 1e-6)
        zc = view.z[ri]
        top = h / 2.0 - view.fv * ((seg.zmax[si] - zc) / depth - view.tilt)
        bot = h / 2.0 - view.fv * ((seg.zmin[si] - zc) / depth - view.tilt)
        rows = np.arange(h)
        covers = (rows >= np.ceil(top - 0.5)[:, None]) & (rows <= np.floor(bot - 0.5)[:, None])
        # per ray (its hits are consecutive) and row: the first of its hits that covers it
        starts = np.flatnonzero(np.r_[True, ri[1:] != ri[:-1]])
        k = np.minimum.reduceat(np.where(covers, np.arange(len(ri))[:, None], len(ri)), starts)
        ray, row = np.nonzero(k < len(ri))
        first = k[ray, row]
        img[row, view.column[ri[first]]] = self._rgb[si[first]]
