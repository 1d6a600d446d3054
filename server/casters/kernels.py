"""The compiled caster's kernels (``fastcast.py``): numba functions over plain arrays.

``bin_segments`` bins segments into a uniform grid (CSR), ``place_edges`` moves the robot
outlines, and ``cast_first`` / ``cast_first_parallel`` / ``cast_all`` walk each ray through the
static grid and the robots' grid (Amanatides and Woo), testing each segment with the
reference's intersection formula. The per-ray helpers are inlined (``inline="always"``): a call
that passes two dozen arrays took about 40% of a 128-ray cast.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

_EPS = 1e-12


@njit(cache=True)
def bin_segments(edges, x0, y0, cell, nx, ny):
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
def place_edges(templates, tslot, poses, out):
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
def cast_first(ox, oy, ang, length, z, slot, kind, s_edges, vis, sslot, zmin, zmax, anyz,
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
def cast_first_parallel(ox, oy, ang, length, z, slot, kind, s_edges, vis, sslot, zmin, zmax,
                         anyz, sg, s_start, s_items, m_edges, m_base, mg, m_start, m_items,
                         stamp):  # fmt: skip
    """``cast_first`` over numba's threads, for big batches (rays are independent)."""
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
def cast_all(ox, oy, ang, length, z, slot, kind, s_edges, vis, sslot, zmin, zmax, anyz,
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
