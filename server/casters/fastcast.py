"""Compiled ray casting: every ray of a step in one numba call, over a uniform grid.

The :class:`~.protocol.Caster` the simulation uses by default. The same answers as the numpy
reference (``raycast.py``): the same segments, visibility, heights, owners and the same
intersection formula, so a ray's distance agrees with the reference's to float precision
(``tests/test_fastcast.py`` allows 2^-23 relative) and a tie between segments at the same
distance goes to the lower segment index, as numpy's argmin does, where the grid meets both.

Why numba: a step casts a few dozen to a few hundred thousand rays against a few dozen to a
few thousand segments, each ray a handful of float operations. In numpy every step pays tens
of array calls of overhead, or a (rays x segments) matrix; compiled, a ray walks the grid
cells it crosses (Amanatides and Woo) and tests only what is registered there. Numba is in the
chosen stack's spirit (a well-kept library; pure Python source; ``cache=True`` keeps the
machine code on disk, so only a machine's first run compiles).

Layout:

- static segments are binned once into a grid (CSR: cell -> segment ids) whose cell is sized to
  hold a couple of segments on average;
- robot bodies move: each step their edges are placed and binned into a second grid, its cell
  sized to the outlines' own density, spanning wherever the robots are;
- a ray clipped to a grid's box walks its cells, testing each segment once (a per-ray stamp),
  and stops once its nearest hit lies before the next cell boundary.
- the per-ray helpers are inlined (``inline="always"``): a call that passes two dozen arrays
  took about 40% of a 128-ray cast (one S1 Pioneer, 2026-12-18: 64 -> 38 us a cast in an
  alternating A/B, the same answers).
"""

from __future__ import annotations

import math
from types import ModuleType

import numpy as np

from . import fastpaint
from .jit import numba
from .rays import ANY_HEIGHT, CameraView, Hits, Rays, Segments, color_bytes, place_rays

#: Chosen: about this many segments per grid cell on average (sizes each grid's cell).
SEGMENTS_PER_CELL = 2.0
#: Chosen: grid cell bounds (m).
CELL_MIN, CELL_MAX = 0.05, 4.0
#: Chosen: at most this many cells in a grid (a huge empty world gets bigger cells).
MAX_CELLS = 4_000_000
#: Chosen: with at most this many robot bodies, a ray tests each body behind its bounding
#: circle instead of walking a grid binned over the robots each step (Stage's simple.world,
#: 2 Pioneers: the bodies' share of a 392-ray cast 40 -> 5 us, 2026-12-22).
FEW_BODIES = 16
#: Chosen: a bounding circle's margin over its body's farthest vertex (relative and m), so
#: that rounding in placing the edges never puts one outside it.
CIRCLE_MARGIN = (1e-9, 1e-9)
#: Chosen: a batch of at least this many rays is cast on all of numba's threads (a thread
#: start costs more than a small batch: one Pioneer's 128 rays take about 20 us).
PARALLEL_MIN_RAYS = 4096


def _cell(edges: np.ndarray) -> float:
    """A grid cell sized to the segments' density: SEGMENTS_PER_CELL a cell on average over
    their bounding box (a walled arena of 1,000 robots: the robots' grid gets its own cell,
    not 4-m cells of ~50 edges each on the walls' size)."""
    pts = edges.reshape(-1, 2)
    area = float(np.prod(np.maximum(pts.max(axis=0) - pts.min(axis=0), 0.1)))
    return float(np.clip(math.sqrt(area * SEGMENTS_PER_CELL / len(edges)), CELL_MIN, CELL_MAX))


def grid_box(edges: np.ndarray, cell: float) -> np.ndarray:
    """(x0, y0, cell, nx, ny) of a grid over the segments' box, grown by half a cell."""
    if len(edges) == 0:
        return np.array([0.0, 0.0, 1.0, 0, 0])
    pts = edges.reshape(-1, 2)
    lo = pts.min(axis=0) - cell * 0.5
    hi = pts.max(axis=0) + cell * 0.5
    nx = max(1, int(math.ceil((hi[0] - lo[0]) / cell)))
    ny = max(1, int(math.ceil((hi[1] - lo[1]) / cell)))
    while nx * ny > MAX_CELLS:
        cell *= 2.0
        nx = max(1, int(math.ceil((hi[0] - lo[0]) / cell)))
        ny = max(1, int(math.ceil((hi[1] - lo[1]) / cell)))
    return np.array([float(lo[0]), float(lo[1]), float(cell), nx, ny])


def _kernels() -> ModuleType:
    """The grid-walking kernels (``kernels.py``): numba's, imported by the first grid."""
    from . import kernels

    return kernels


def _grid(edges: np.ndarray, eslot: np.ndarray, base: int, cell: float) -> tuple:
    """The kernels' grid tuple (``kernels.py``) of ``edges`` (carried by robots ``eslot``, -1
    static), whose first is segment ``base``."""
    box = grid_box(edges, cell)
    k = _kernels()
    start, items = k.bin_segments(edges, box[0], box[1], box[2], int(box[3]), int(box[4]))
    islot, skip = k.slot_runs(start, items, np.ascontiguousarray(eslot, dtype=np.int64))
    return (edges, base, box, start, items, islot, skip)


class CompiledCaster:
    """The :class:`~.protocol.Caster` compiled: each ray walks a static and a moving grid.

    Segment indices are the reference's: the static segments, then the robot templates. The
    grids are binned, and numba loaded, when the first ray is cast or robot placed.
    """

    skips_unseen_bodies = True

    def __init__(self, static: Segments, robot_templates: Segments, n_robots: int) -> None:
        self.static = static
        self.templates = robot_templates
        self.n_robots = n_robots
        self.current = cur = Segments.concat([static, robot_templates])
        ns = len(static.edges)
        self.cell = _cell(static.edges) if ns else 1.0
        self._k: ModuleType | None = None  # the kernels, once the static grid is binned
        self._m_edges = np.ascontiguousarray(cur.edges[ns:])
        #: the placed robot edges are the current segments' own rows (no copy a step)
        self._m_view = np.shares_memory(self._m_edges, cur.edges)
        self._m_base = ns
        self._tmpl = np.ascontiguousarray(robot_templates.edges)
        self._tslot = np.ascontiguousarray(robot_templates.slot)
        self._filter = (
            np.ascontiguousarray(cur.visible),
            np.ascontiguousarray(cur.slot),
            np.ascontiguousarray(cur.zmin),
            np.ascontiguousarray(cur.zmax),
            np.array(ANY_HEIGHT, dtype=np.bool_),
        )
        self._stamp = np.full(len(cur.edges), -1, dtype=np.int64)
        # no robot placed yet: an empty moving grid (nx 0) until the first update
        self._moving = (
            self._m_edges,
            ns,
            np.zeros(5),
            np.zeros(1, np.int64),
            np.zeros(0, np.int64),
            np.zeros(0, np.int64),
            np.zeros(0, np.int64),
        )
        self._scene: tuple = ()
        self._rgb = color_bytes(cur)
        self._bodies = self._few_bodies()

    def _few_bodies(self) -> tuple:
        """The kernels' ``bodies`` (``kernels._bodies``): each body's bounding circle (placed
        each step) and edges, for up to FEW_BODIES bodies; none (zero circles) for more."""
        slots = np.unique(self._tslot)
        if not 0 < len(slots) <= FEW_BODIES:
            return (np.zeros((0, 3)), np.zeros(1, np.int64), np.zeros(0, np.int64))
        order = np.argsort(self._tslot, kind="stable")
        start = np.searchsorted(self._tslot[order], slots, side="left")
        start = np.append(start, len(order)).astype(np.int64)
        t = self._tmpl
        far = np.maximum(np.hypot(t[:, 0], t[:, 1]), np.hypot(t[:, 2], t[:, 3]))
        rel, ab = CIRCLE_MARGIN
        radius = np.array(
            [far[order[a:b]].max() for a, b in zip(start[:-1], start[1:], strict=True)]
        )
        self._body_slot = slots.astype(np.int64)
        self._body_radius = radius * (1.0 + rel) + ab
        circles = np.full((len(slots), 3), -1.0)  # radius -1: not placed yet
        return (circles, start, order.astype(np.int64))

    def _prepare(self) -> ModuleType:
        """The kernels, and the static grid binned (once: the first cast or placement)."""
        if self._k is None:
            self._k = _kernels()
            self._static = _grid(
                np.ascontiguousarray(self.static.edges), self.static.slot, 0, self.cell
            )
            self._scene = (self._static, self._moving, self._filter, self._stamp, self._bodies)
        return self._k

    def update(self, poses: np.ndarray) -> None:
        """Place the robot bodies at ``poses`` (N, 3) and bin them."""
        if len(self._tmpl) == 0:
            return
        k = self._k or self._prepare()
        if len(self._bodies[0]):  # a few bodies: placed, each behind its circle, no grid
            k.place_bodies(
                self._tmpl, self._tslot, np.ascontiguousarray(poses, dtype=float), self._m_edges,
                self._body_slot, self._body_radius, self._bodies[0],
            )  # fmt: skip
            if not self._m_view:
                self.current.edges[self._m_base :] = self._m_edges
            return
        box, start, items, islot, skip = k.place_and_bin(
            self._tmpl, self._tslot, np.ascontiguousarray(poses, dtype=float), self._m_edges,
            SEGMENTS_PER_CELL, CELL_MIN, CELL_MAX, MAX_CELLS,
        )  # fmt: skip
        if not self._m_view:
            self.current.edges[self._m_base :] = self._m_edges
        self._moving = (self._m_edges, self._m_base, box, start, items, islot, skip)
        self._scene = (self._static, self._moving, self._filter, self._stamp, self._bodies)

    @staticmethod
    def _rays(rays: Rays) -> tuple:
        """The kernels' ray tuple: contiguous arrays, a kind per ray."""
        n = len(rays.ox)
        kind = rays.kind
        if not (isinstance(kind, np.ndarray) and kind.dtype == np.int64 and kind.shape == (n,)):
            kind = np.ascontiguousarray(np.broadcast_to(np.asarray(kind, np.int64), (n,)))
        return (
            np.ascontiguousarray(rays.ox, dtype=float),
            np.ascontiguousarray(rays.oy, dtype=float),
            np.ascontiguousarray(rays.angle, dtype=float),
            np.ascontiguousarray(rays.length, dtype=float),
            np.ascontiguousarray(rays.z, dtype=float),
            np.ascontiguousarray(rays.slot, dtype=np.int64),
            kind,
        )

    def first_hits(self, rays: Rays) -> Hits:
        """The nearest hit of every ray (its length and -1 on a miss)."""
        k = self._k or self._prepare()
        if len(rays.ox) >= PARALLEL_MIN_RAYS:  # a block of rays a thread
            blocks = numba().get_num_threads()
            return Hits(*k.cast_first_parallel(self._rays(rays), self._scene, blocks))
        return Hits(*k.cast_first(self._rays(rays), self._scene))

    def first_hits_local(self, local, slot, poses, length, z, kind, robot):
        """The rays placed and cast in one kernel (``kernels.place_and_cast``); a batch big
        enough for numba's threads is placed, then cast on them."""
        if len(local) >= PARALLEL_MIN_RAYS:
            ox, oy, ang = place_rays(local, slot, poses, robot)
            return ox, oy, ang, self.first_hits(Rays(ox, oy, ang, length, z, slot, kind))
        k = self._k or self._prepare()
        n = len(local)
        out = (np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty(n, dtype=np.int64))
        poses = np.ascontiguousarray(poses, dtype=float)
        k.place_and_cast(local, slot, poses, length, z, kind, self._scene, out)
        return out[0], out[1], out[2], Hits(out[3], out[4])

    def all_hits(self, rays: Rays) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every hit (ray, segment, distance), sorted by ray, then distance, then segment."""
        k = self._k or self._prepare()
        self._stamp[:] = -1  # stamps name rays of this call
        return k.cast_all(self._rays(rays), self._scene)

    def paint(self, img, ri, si, t, view: CameraView) -> None:
        """One camera's hits into ``img``, hit by hit (``fastpaint.py``)."""
        seg = self.current
        fastpaint.paint(img, ri, si, t, view.cos, view.z, seg.zmin, seg.zmax, self._rgb,
                        view.column, img.shape[0], view.fv, view.tilt, view.range_min)  # fmt: skip
