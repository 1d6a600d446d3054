"""Compiled ray casting: every ray of a step in one numba call, over a uniform grid.

The same answers as the numpy caster (``raycast.py``, kept as the reference and the
baseline of ``zenstage bench``): the same segments, visibility, heights, owners and the same
intersection formula, so a ray's distance agrees with the reference to the last bits and its
segment exactly (ties go to the lower segment index, as numpy's argmin does).

Why numba: a step casts a few dozen to a few hundred thousand rays against a few dozen to a
few thousand segments, each ray a handful of float operations. In numpy every step pays tens
of array calls of overhead, or a (rays x segments) matrix; compiled, a ray walks the grid
cells it crosses (Amanatides and Woo) and tests only what is registered there. Numba is in the
chosen stack's spirit (a well-kept library; pure Python source; ``cache=True`` keeps the
machine code on disk, so only a machine's first run compiles).

Layout:

- static segments are binned once into a grid (CSR: cell -> segment ids) whose cell is sized to
  hold a couple of segments on average;
- robot bodies move: each step their edges are placed and binned into a second grid of the same
  cell size, spanning wherever the robots are;
- a ray clipped to a grid's box walks its cells, testing each segment once (a per-ray stamp),
  and stops once its nearest hit lies before the next cell boundary.
- the per-ray helpers are inlined (``inline="always"``): a call that passes two dozen arrays
  took about 40% of a 128-ray cast (one S1 Pioneer, 2026-12-18: 64 -> 38 us a cast in an
  alternating A/B, the same answers).
"""

from __future__ import annotations

import math

import numpy as np

from .kernels import bin_segments, cast_all, cast_first, cast_first_parallel, place_edges
from .rays import ANY_HEIGHT, Hits, Rays, Segments

#: Chosen: about this many segments per grid cell on average (sizes the static grid's cell).
SEGMENTS_PER_CELL = 2.0
#: Chosen: grid cell bounds (m).
CELL_MIN, CELL_MAX = 0.05, 4.0
#: Chosen: at most this many cells in a grid (a huge empty world gets bigger cells).
MAX_CELLS = 4_000_000
#: Chosen: a batch of at least this many rays is cast on all of numba's threads (a thread
#: start costs more than a small batch: one Pioneer's 128 rays take about 20 us).
PARALLEL_MIN_RAYS = 4096


def _grid(edges: np.ndarray, cell: float, pad: float = 0.0) -> tuple:
    """(x0, y0, cell, nx, ny) of a grid over the segments' box grown by ``pad``."""
    if len(edges) == 0:
        return (0.0, 0.0, 1.0, 0, 0)
    pts = edges.reshape(-1, 2)
    lo = pts.min(axis=0) - pad - cell * 0.5
    hi = pts.max(axis=0) + pad + cell * 0.5
    nx = max(1, int(math.ceil((hi[0] - lo[0]) / cell)))
    ny = max(1, int(math.ceil((hi[1] - lo[1]) / cell)))
    while nx * ny > MAX_CELLS:
        cell *= 2.0
        nx = max(1, int(math.ceil((hi[0] - lo[0]) / cell)))
        ny = max(1, int(math.ceil((hi[1] - lo[1]) / cell)))
    return (float(lo[0]), float(lo[1]), float(cell), nx, ny)


class CompiledCaster:
    """``RayCaster``'s interface (``update``, ``first_hits``, ``all_hits``, ``current``), compiled.

    Segment indices are the reference's: the static segments, then the robot templates.
    """

    compiled = True

    def __init__(self, static: Segments, robot_templates: Segments, n_robots: int) -> None:
        self.static = static
        self.templates = robot_templates
        self.n_robots = n_robots
        self.current = Segments.concat([static, robot_templates])
        ns = len(static.edges)
        e = static.edges
        if ns:
            pts = e.reshape(-1, 2)
            area = float(np.prod(np.maximum(pts.max(axis=0) - pts.min(axis=0), 0.1)))
            cell = float(np.clip(math.sqrt(area * SEGMENTS_PER_CELL / ns), CELL_MIN, CELL_MAX))
        else:
            cell = 1.0
        self.cell = cell
        self._sg = np.array(_grid(e, cell), dtype=float)
        self._s_start, self._s_items = bin_segments(
            e, self._sg[0], self._sg[1], self._sg[2], int(self._sg[3]), int(self._sg[4])
        )
        self._m_edges = np.ascontiguousarray(self.current.edges[ns:])
        self._m_base = ns
        self._tmpl = np.ascontiguousarray(robot_templates.edges)
        self._tslot = np.ascontiguousarray(robot_templates.slot)
        self._mg = np.zeros(5)
        self._m_start = np.zeros(1, dtype=np.int64)
        self._m_items = np.zeros(0, dtype=np.int64)
        cur = self.current
        self._vis = np.ascontiguousarray(cur.visible)
        self._slot = np.ascontiguousarray(cur.slot)
        self._zmin = np.ascontiguousarray(cur.zmin)
        self._zmax = np.ascontiguousarray(cur.zmax)
        self._anyz = np.array(ANY_HEIGHT, dtype=np.bool_)
        self._stamp = np.full(len(cur.edges), -1, dtype=np.int64)
        self._moved = False

    def update(self, poses: np.ndarray) -> None:
        """Place the robot bodies at ``poses`` (N, 3) and bin them."""
        if len(self._tmpl) == 0:
            return
        place_edges(
            self._tmpl, self._tslot, np.ascontiguousarray(poses, dtype=float), self._m_edges
        )
        self.current.edges[self._m_base :] = self._m_edges
        self._mg = np.array(_grid(self._m_edges, self._moving_cell()), dtype=float)
        self._m_start, self._m_items = bin_segments(
            self._m_edges, self._mg[0], self._mg[1], self._mg[2], int(self._mg[3]),
            int(self._mg[4]),
        )  # fmt: skip

    def _moving_cell(self) -> float:
        """The robot grid's cell: sized to the robot outlines' own density, as the static
        grid's is to the walls' (a walled arena of 1,000 robots: 4-m cells of ~50 edges
        each on the walls' size)."""
        e = self._m_edges
        pts = e.reshape(-1, 2)
        area = float(np.prod(np.maximum(pts.max(axis=0) - pts.min(axis=0), 0.1)))
        return float(np.clip(math.sqrt(area * SEGMENTS_PER_CELL / len(e)), CELL_MIN, CELL_MAX))

    def _run(self, rays: Rays, fn):
        n = len(rays.ox)
        kind = rays.kind
        if not (isinstance(kind, np.ndarray) and kind.dtype == np.int64 and kind.shape == (n,)):
            kind = np.ascontiguousarray(np.broadcast_to(np.asarray(kind, np.int64), (n,)))
        self._stamp[:] = -1
        return fn(
            np.ascontiguousarray(rays.ox, dtype=float),
            np.ascontiguousarray(rays.oy, dtype=float),
            np.ascontiguousarray(rays.angle, dtype=float),
            np.ascontiguousarray(rays.length, dtype=float),
            np.ascontiguousarray(rays.z, dtype=float),
            np.ascontiguousarray(rays.slot, dtype=np.int64),
            kind,
            self.static.edges,
            self._vis,
            self._slot,
            self._zmin,
            self._zmax,
            self._anyz,
            self._sg,
            self._s_start,
            self._s_items,
            self._m_edges,
            self._m_base,
            self._mg,
            self._m_start,
            self._m_items,
            self._stamp,
        )

    def first_hits(self, rays: Rays) -> Hits:
        """The nearest hit of every ray (its length and -1 on a miss)."""
        fn = cast_first_parallel if len(rays.ox) >= PARALLEL_MIN_RAYS else cast_first
        return Hits(*self._run(rays, fn))

    def all_hits(self, rays: Rays) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every hit (ray, segment, distance), sorted by ray then distance (for cameras)."""
        return self._run(rays, cast_all)
