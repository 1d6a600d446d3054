"""Compiled ray casting: every ray of a step in one numba call, over a uniform grid.

The same answers as the numpy caster (``server/raycast.py``, kept as the reference and the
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
from numba import njit, prange

from .rays import ANY_HEIGHT, Hits, Rays, Segments

_EPS = 1e-12
#: Chosen: about this many segments per grid cell on average (sizes the static grid's cell).
SEGMENTS_PER_CELL = 2.0
#: Chosen: grid cell bounds (m).
CELL_MIN, CELL_MAX = 0.05, 4.0
#: Chosen: at most this many cells in a grid (a huge empty world gets bigger cells).
MAX_CELLS = 4_000_000
#: Chosen: a batch of at least this many rays is cast on all of numba's threads (a thread
#: start costs more than a small batch: one Pioneer's 128 rays take about 20 us).
PARALLEL_MIN_RAYS = 4096


@njit(cache=True)
def _bin(edges, x0, y0, cell, nx, ny):
    """CSR of the cells each segment's bounding box covers: (start (nx*ny+1,), items)."""
    n = edges.shape[0]
    counts = np.zeros(nx * ny + 1, dtype=np.int64)
    lo_i = np.empty(n, dtype=np.int64)
    hi_i = np.empty(n, dtype=np.int64)
    lo_j = np.empty(n, dtype=np.int64)
    hi_j = np.empty(n, dtype=np.int64)
    for s in range(n):
        a = min(edges[s, 0], edges[s, 2])
        b = max(edges[s, 0], edges[s, 2])
        c = min(edges[s, 1], edges[s, 3])
        d = max(edges[s, 1], edges[s, 3])
        i0 = max(0, min(nx - 1, int(math.floor((a - x0) / cell))))
        i1 = max(0, min(nx - 1, int(math.floor((b - x0) / cell))))
        j0 = max(0, min(ny - 1, int(math.floor((c - y0) / cell))))
        j1 = max(0, min(ny - 1, int(math.floor((d - y0) / cell))))
        lo_i[s], hi_i[s], lo_j[s], hi_j[s] = i0, i1, j0, j1
        for j in range(j0, j1 + 1):
            for i in range(i0, i1 + 1):
                counts[j * nx + i + 1] += 1
    start = np.cumsum(counts)
    fill = start[:-1].copy()
    items = np.empty(start[-1], dtype=np.int64)
    for s in range(n):
        for j in range(lo_j[s], hi_j[s] + 1):
            for i in range(lo_i[s], hi_i[s] + 1):
                k = j * nx + i
                items[fill[k]] = s
                fill[k] += 1
    return start, items


@njit(cache=True)
def _place(templates, tslot, poses, out):
    """Robot edge templates (their robots' frames) -> world coordinates, into ``out``."""
    for e in range(templates.shape[0]):
        p = tslot[e]
        px, py, pa = poses[p, 0], poses[p, 1], poses[p, 2]
        c, s = math.cos(pa), math.sin(pa)
        x0, y0, x1, y1 = templates[e, 0], templates[e, 1], templates[e, 2], templates[e, 3]
        out[e, 0] = px + x0 * c - y0 * s
        out[e, 1] = py + x0 * s + y0 * c
        out[e, 2] = px + x1 * c - y1 * s
        out[e, 3] = py + x1 * s + y1 * c


@njit(cache=True, inline="always")
def _clip(ox, oy, dx, dy, length, x0, y0, x1, y1):
    """The part [t0, t1] of a ray inside a box; t0 > t1 when it misses."""
    t0, t1 = 0.0, length
    if abs(dx) < 1e-300:
        if ox < x0 or ox > x1:
            return 1.0, 0.0
    else:
        a, b = (x0 - ox) / dx, (x1 - ox) / dx
        if a > b:
            a, b = b, a
        t0, t1 = max(t0, a), min(t1, b)
    if abs(dy) < 1e-300:
        if oy < y0 or oy > y1:
            return 1.0, 0.0
    else:
        a, b = (y0 - oy) / dy, (y1 - oy) / dy
        if a > b:
            a, b = b, a
        t0, t1 = max(t0, a), min(t1, b)
    return t0, t1


@njit(cache=True, inline="always")
def _hit(ox, oy, dx, dy, length, e):
    """The reference's intersection (raycast.RayCaster._intersect): distance, or inf."""
    ex, ey = e[2] - e[0], e[3] - e[1]
    den = dx * ey - dy * ex
    if not abs(den) > _EPS:
        return np.inf
    wx, wy = e[0] - ox, e[1] - oy
    t = (wx * ey - wy * ex) / den
    u = (wx * dy - wy * dx) / den
    if t >= 0.0 and u >= 0.0 and u <= 1.0 and t <= length:
        return t
    return np.inf


@njit(cache=True, inline="always")
def _walk(r, ox, oy, dx, dy, length, z, slot, kind, edges, base, vis, sslot, zmin, zmax,
          anyz, grid, start, items, stamp, mode, best, best_s, hits_t, hits_s, nh):  # fmt: skip
    """One ray through one grid.

    mode 0: the nearest hit (updates and returns best, best_s; stops once it lies before the
    next cell); 1: count the hits (nh += 1 each); 2: write them to hits_t/hits_s from nh on.
    Each segment is tested once per ray (``stamp``). Returns (best, best_s, nh).
    """
    x0, y0, cell, nx, ny = grid[0], grid[1], grid[2], int(grid[3]), int(grid[4])
    if nx == 0:
        return best, best_s, nh
    t0, t1 = _clip(ox, oy, dx, dy, length, x0, y0, x0 + nx * cell, y0 + ny * cell)
    if t0 > t1:
        return best, best_s, nh
    px, py = ox + dx * t0, oy + dy * t0
    i = max(0, min(nx - 1, int(math.floor((px - x0) / cell))))
    j = max(0, min(ny - 1, int(math.floor((py - y0) / cell))))
    step_i = 1 if dx > 0 else -1
    step_j = 1 if dy > 0 else -1
    if dx > 0:
        tmax_x = (x0 + (i + 1) * cell - ox) / dx
    elif dx < 0:
        tmax_x = (x0 + i * cell - ox) / dx
    else:
        tmax_x = np.inf
    if dy > 0:
        tmax_y = (y0 + (j + 1) * cell - oy) / dy
    elif dy < 0:
        tmax_y = (y0 + j * cell - oy) / dy
    else:
        tmax_y = np.inf
    tdx = cell / abs(dx) if dx != 0 else np.inf
    tdy = cell / abs(dy) if dy != 0 else np.inf
    az = anyz[kind]
    while True:
        k = j * nx + i
        for q in range(start[k], start[k + 1]):
            g = base + items[q]
            if mode != 0:  # counting or listing: each segment once (the nearest needs no stamp)
                if stamp[g] == r:
                    continue
                stamp[g] = r
            if not vis[kind, g]:
                continue
            if sslot[g] >= 0 and sslot[g] == slot:
                continue
            if not az and not (zmin[g] <= z and zmax[g] >= z):
                continue
            t = _hit(ox, oy, dx, dy, length, edges[items[q]])
            if t == np.inf:
                continue
            if mode == 0:
                if t < best or (t == best and g < best_s):
                    best, best_s = t, g
            else:
                if mode == 2:
                    hits_t[nh] = t
                    hits_s[nh] = g
                nh += 1
        t_exit = min(tmax_x, tmax_y)
        if (mode == 0 and best <= t_exit) or t_exit > t1:
            break
        if tmax_x < tmax_y:
            i += step_i
            tmax_x += tdx
            if i < 0 or i >= nx:
                break
        else:
            j += step_j
            tmax_y += tdy
            if j < 0 or j >= ny:
                break
    return best, best_s, nh


@njit(cache=True, inline="always")
def _first_one(r, ox, oy, ang, length, z, slot, kind, s_edges, vis, sslot, zmin, zmax, anyz,
               sg, s_start, s_items, m_edges, m_base, mg, m_start, m_items, stamp, dummy_t,
               dummy_s):  # fmt: skip
    """The nearest hit of ray ``r``: (distance, global segment index or -1)."""
    dx, dy = math.cos(ang[r]), math.sin(ang[r])
    best, best_s, _ = _walk(
        r, ox[r], oy[r], dx, dy, length[r], z[r], slot[r], kind[r], s_edges, 0, vis,
        sslot, zmin, zmax, anyz, sg, s_start, s_items, stamp, 0, np.inf, -1, dummy_t,
        dummy_s, 0,
    )  # fmt: skip
    # the moving outlines only matter up to the static hit: a farther one cannot win, and
    # one at the same distance loses the tie (its global index is larger)
    reach = min(length[r], best)
    best, best_s, _ = _walk(
        r, ox[r], oy[r], dx, dy, reach, z[r], slot[r], kind[r], m_edges, m_base, vis,
        sslot, zmin, zmax, anyz, mg, m_start, m_items, stamp, 0, best, best_s, dummy_t,
        dummy_s, 0,
    )  # fmt: skip
    if best_s >= 0:
        return best, best_s
    return length[r], -1


@njit(cache=True)
def _cast_first(ox, oy, ang, length, z, slot, kind, s_edges, vis, sslot, zmin, zmax, anyz,
                sg, s_start, s_items, m_edges, m_base, mg, m_start, m_items, stamp):  # fmt: skip
    """The nearest hit of every ray: (distance, global segment index or -1)."""
    n = ox.shape[0]
    dist = np.empty(n)
    seg = np.empty(n, dtype=np.int64)
    dummy_t = np.empty(0)
    dummy_s = np.empty(0, dtype=np.int64)
    for r in range(n):
        dist[r], seg[r] = _first_one(
            r, ox, oy, ang, length, z, slot, kind, s_edges, vis, sslot, zmin, zmax, anyz,
            sg, s_start, s_items, m_edges, m_base, mg, m_start, m_items, stamp, dummy_t,
            dummy_s,
        )  # fmt: skip
    return dist, seg


@njit(cache=True, parallel=True)
def _cast_first_parallel(ox, oy, ang, length, z, slot, kind, s_edges, vis, sslot, zmin, zmax,
                         anyz, sg, s_start, s_items, m_edges, m_base, mg, m_start, m_items,
                         stamp):  # fmt: skip
    """``_cast_first`` over numba's threads, for big batches (rays are independent)."""
    n = ox.shape[0]
    dist = np.empty(n)
    seg = np.empty(n, dtype=np.int64)
    dummy_t = np.empty(0)
    dummy_s = np.empty(0, dtype=np.int64)
    for r in prange(n):
        dist[r], seg[r] = _first_one(
            r, ox, oy, ang, length, z, slot, kind, s_edges, vis, sslot, zmin, zmax, anyz,
            sg, s_start, s_items, m_edges, m_base, mg, m_start, m_items, stamp, dummy_t,
            dummy_s,
        )  # fmt: skip
    return dist, seg


@njit(cache=True)
def _cast_all(ox, oy, ang, length, z, slot, kind, s_edges, vis, sslot, zmin, zmax, anyz,
              sg, s_start, s_items, m_edges, m_base, mg, m_start, m_items, stamp):  # fmt: skip
    """Every hit of every ray: (ray, segment, distance) sorted by ray, then distance, then
    segment (numpy's lexsort order). Two passes: count, then fill."""
    n = ox.shape[0]
    counts = np.zeros(n + 1, dtype=np.int64)
    none_t = np.empty(0)
    none_s = np.empty(0, dtype=np.int64)
    for r in range(n):
        dx, dy = math.cos(ang[r]), math.sin(ang[r])
        _, _, c = _walk(
            r, ox[r], oy[r], dx, dy, length[r], z[r], slot[r], kind[r], s_edges, 0, vis,
            sslot, zmin, zmax, anyz, sg, s_start, s_items, stamp, 1, np.inf, -1, none_t,
            none_s, 0,
        )  # fmt: skip
        _, _, c = _walk(
            r, ox[r], oy[r], dx, dy, length[r], z[r], slot[r], kind[r], m_edges, m_base, vis,
            sslot, zmin, zmax, anyz, mg, m_start, m_items, stamp, 1, np.inf, -1, none_t,
            none_s, c,
        )  # fmt: skip
        counts[r + 1] = c
    off = np.cumsum(counts)
    total = off[n]
    hits_t = np.empty(total)
    hits_s = np.empty(total, dtype=np.int64)
    ri = np.empty(total, dtype=np.int64)
    for r in range(n):
        dx, dy = math.cos(ang[r]), math.sin(ang[r])
        tag = n + r  # a stamp of its own for the second pass
        _, _, nh = _walk(
            tag, ox[r], oy[r], dx, dy, length[r], z[r], slot[r], kind[r], s_edges, 0, vis,
            sslot, zmin, zmax, anyz, sg, s_start, s_items, stamp, 2, np.inf, -1, hits_t,
            hits_s, off[r],
        )  # fmt: skip
        _walk(
            tag, ox[r], oy[r], dx, dy, length[r], z[r], slot[r], kind[r], m_edges, m_base, vis,
            sslot, zmin, zmax, anyz, mg, m_start, m_items, stamp, 2, np.inf, -1, hits_t,
            hits_s, nh,
        )  # fmt: skip
        lo, hi = off[r], off[r + 1]
        for a in range(lo, hi):
            ri[a] = r
        for a in range(lo + 1, hi):  # insertion sort by (t, seg): a few hits a ray
            tv, sv = hits_t[a], hits_s[a]
            b = a - 1
            while b >= lo and (hits_t[b] > tv or (hits_t[b] == tv and hits_s[b] > sv)):
                hits_t[b + 1], hits_s[b + 1] = hits_t[b], hits_s[b]
                b -= 1
            hits_t[b + 1], hits_s[b + 1] = tv, sv
    return ri, hits_s, hits_t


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
        self._s_start, self._s_items = _bin(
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
        _place(self._tmpl, self._tslot, np.ascontiguousarray(poses, dtype=float), self._m_edges)
        self.current.edges[self._m_base :] = self._m_edges
        self._mg = np.array(_grid(self._m_edges, self._moving_cell()), dtype=float)
        self._m_start, self._m_items = _bin(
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
        fn = _cast_first_parallel if len(rays.ox) >= PARALLEL_MIN_RAYS else _cast_first
        return Hits(*self._run(rays, fn))

    def all_hits(self, rays: Rays) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every hit (ray, segment, distance), sorted by ray then distance (for cameras)."""
        return self._run(rays, _cast_all)
