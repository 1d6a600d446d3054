"""The compiled caster's kernels (``fastcast.py``): numba functions over plain arrays.

``binning.py`` bins segments into uniform grids (CSR) and places the robot bodies each step;
``cast_first`` / ``cast_first_parallel`` / ``cast_all`` walk each ray through the
static grid and the robots' grid (Amanatides and Woo), testing each segment with the
reference's intersection formula: they allocate the answers, and the loops over the rays
(``_first_hits``, ``_every_hit``) run without reference counting (:data:`NO_REFCOUNTS`). They
take two plain tuples (numba reads a plain tuple's type in C; a NamedTuple costs about 5 us
more a call):

- ``rays``: ``(ox, oy, angle, length, z, slot, kind)``, arrays of one length;
- ``scene``: ``(static grid, moving grid, filter, stamp, bodies)``, where a grid is ``(edges
  (S, 4), base, box (x0, y0, cell, nx, ny), start (nx*ny+1,), items, islot, skip)`` (segments
  binned in cells, CSR; ``base`` the global index of ``edges[0]``; ``slot_runs``: a ray
  starts inside its own robot, whose edges (76 for Stage's fancy Pioneer) fill the cells it
  starts in, and skips them in one step), the filter is ``(visible (kinds, S),
  slot, zmin, zmax, any_height (kinds,))`` by global index, ``stamp`` (S,) marks the segments a
  ray has tested, and ``bodies`` (``_bodies``) holds a few robots' bounding circles: with any,
  rays test the robots behind their circles and the moving grid is not binned.

The per-ray helpers are inlined (``inline="always"``): a call that passes two dozen arrays
took about 40% of a 128-ray cast.
"""

from __future__ import annotations

import math

import numpy as np

# the grids' binning and the bodies' placement (``binning.py``), the fast caster's through here
from .binning import bin_segments, place_and_bin, place_bodies, place_edges, slot_runs  # noqa: F401
from .jit import njit, prange

_EPS = 1e-12
#: numba's option (private, ``_nrt``) for a kernel that allocates nothing: no reference
#: counting. Unpacking a scene's arrays counts references on each, and a count in every ray's
#: walk took half of a cast (20,000 rays in Stage's simple.world: 15 -> 7 ms on one thread).
#: ``tests/test_casters.py`` fails loudly if numba stops honouring it.
NO_REFCOUNTS = {"_nrt": False}
#: numba's IEEE division (``error_model="numpy"``): a division by zero gives inf or NaN instead
#: of raising, so no zero test before each one. Every division here has a divisor tested or
#: known non-zero first (a ray's direction, a cell), so the values are the same bits; the
#: cast 3-5% faster (Stage's simple.world, 2026-12-22).
IEEE = {"error_model": "numpy"}


@njit(cache=True, inline="always")
def _slab(o, d, lo, hi, t0, t1):
    """[t0, t1] narrowed to where o + t d lies in [lo, hi] (one axis); t0 > t1 when nowhere."""
    if abs(d) < 1e-300:
        if o < lo or o > hi:
            return 1.0, 0.0
        return t0, t1
    a, b = (lo - o) / d, (hi - o) / d
    if a > b:
        a, b = b, a
    return max(t0, a), min(t1, b)


@njit(cache=True, inline="always")
def _clip(ox, oy, dx, dy, length, x0, y0, x1, y1):
    """The part [t0, t1] of a ray inside a box; t0 > t1 when it misses."""
    t0, t1 = _slab(ox, dx, x0, x1, 0.0, length)
    return _slab(oy, dy, y0, y1, t0, t1)


@njit(cache=True, inline="always")
def _axis(o, d, lo, i, cell):
    """Amanatides and Woo along one axis, the ray in cell ``i``: (step, t of the next cell
    boundary, t across one cell)."""
    if d > 0:
        return 1, (lo + (i + 1) * cell - o) / d, cell / abs(d)
    if d < 0:
        return -1, (lo + i * cell - o) / d, cell / abs(d)
    return -1, np.inf, np.inf


@njit(cache=True, inline="always")
def _hit(ox, oy, dx, dy, length, e):
    """The reference's intersection (``raycast.distances``) for one pair: distance, or inf.
    ``t`` first: most segments a ray is tested against lie behind it or beyond its reach, and
    then ``u`` (a second division) is never needed; the same quotients, so the same bits."""
    ex, ey = e[2] - e[0], e[3] - e[1]
    den = dx * ey - dy * ex
    if not abs(den) > _EPS:
        return np.inf
    wx, wy = e[0] - ox, e[1] - oy
    t = (wx * ey - wy * ex) / den
    if not (t >= 0.0 and t <= length):
        return np.inf
    u = (wx * dy - wy * dx) / den
    if u >= 0.0 and u <= 1.0:
        return t
    return np.inf


@njit(cache=True, inline="always")
def _ray(r, rays):
    """Ray ``r`` of a ray tuple as scalars: (ox, oy, dx, dy, z, slot, kind)."""
    ox, oy, ang, _, z, slot, kind = rays
    return (ox[r], oy[r], math.cos(ang[r]), math.sin(ang[r]), z[r], slot[r], kind[r])


@njit(cache=True, inline="always")
def _walk(r, ray, length, grid, filt, stamp, mode, best, best_s, hits_t, hits_s, nh):
    """One ray (``_ray``) through one grid, up to ``length``.

    mode 0: the nearest hit (updates and returns best, best_s; stops once it lies before the
    next cell); 1: count the hits (nh += 1 each); 2: write them to hits_t/hits_s from nh on.
    Each segment is tested once per ray (``stamp``). Returns (best, best_s, nh).
    """
    ox, oy, dx, dy, z, slot, kind = ray
    edges, base, box, start, items, islot, skip = grid
    vis, sslot, zmin, zmax, anyz = filt
    x0, y0, cell, nx, ny = box[0], box[1], box[2], int(box[3]), int(box[4])
    if nx == 0:
        return best, best_s, nh
    t0, t1 = _clip(ox, oy, dx, dy, length, x0, y0, x0 + nx * cell, y0 + ny * cell)
    if t0 > t1:
        return best, best_s, nh
    px, py = ox + dx * t0, oy + dy * t0
    i = max(0, min(nx - 1, int(math.floor((px - x0) / cell))))
    j = max(0, min(ny - 1, int(math.floor((py - y0) / cell))))
    step_i, tmax_x, tdx = _axis(ox, dx, x0, i, cell)
    step_j, tmax_y, tdy = _axis(oy, dy, y0, j, cell)
    az = anyz[kind]
    while True:
        k = j * nx + i
        q, end = start[k], start[k + 1]
        while q < end:
            if slot >= 0 and islot[q] == slot:  # the ray's own robot: past its edges here
                q = skip[q]
                continue
            g = base + items[q]
            q += 1
            if mode != 0:  # counting or listing: each segment once (the nearest needs no stamp)
                if stamp[g] == r:
                    continue
                stamp[g] = r
            # what the ray may see: its kind's segments (not its own robot's: skipped above),
            # at its height
            if not vis[kind, g]:
                continue
            if not az and not (zmin[g] <= z and zmax[g] >= z):
                continue
            t = _hit(ox, oy, dx, dy, length, edges[g - base])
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
def _bodies(r, ray, length, moving, bodies, filt, mode, best, best_s, hits_t, hits_s, nh):
    """One ray against a few robot bodies, each behind its bounding circle (instead of the
    robots' grid, ``_walk``): the same segment tests, filters and tie rule, so the same answers.
    ``bodies`` is ``(circles (B, 3) x y radius, start (B+1,), items)``: body b's edges are
    ``items[start[b]:start[b+1]]`` (indices into the moving edges). Modes as ``_walk``'s; each
    edge belongs to one body, so no stamps are needed."""
    ox, oy, dx, dy, z, slot, kind = ray
    edges, base = moving[0], moving[1]
    vis, sslot, zmin, zmax, anyz = filt
    circles, start, items = bodies
    az = anyz[kind]
    for b in range(circles.shape[0]):
        q0 = start[b]
        if q0 == start[b + 1] or sslot[base + items[q0]] == slot:
            continue  # no edges, or the ray's own robot
        cx, cy, rad = circles[b, 0] - ox, circles[b, 1] - oy, circles[b, 2]
        if not rad >= 0.0:
            continue  # not placed yet
        along = cx * dx + cy * dy
        reach = length if mode != 0 else min(length, best)
        if along + rad < 0.0 or along - rad > reach:
            continue
        px, py = cx - along * dx, cy - along * dy
        if px * px + py * py > rad * rad:
            continue
        for q in range(q0, start[b + 1]):
            e = items[q]
            g = base + e
            if not vis[kind, g]:
                continue
            if not az and not (zmin[g] <= z and zmax[g] >= z):
                continue
            t = _hit(ox, oy, dx, dy, length, edges[e])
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
    return best, best_s, nh


@njit(cache=True, **NO_REFCOUNTS, **IEEE)
def _first_hits(lo, hi, rays, scene, dist, seg, none_t, none_s):
    """The nearest hits of rays lo..hi-1 into ``dist`` (length on a miss), ``seg`` (-1)."""
    static, moving, filt, stamp, bodies = scene
    few = bodies[0].shape[0] > 0
    for r in range(lo, hi):
        ray, length = _ray(r, rays), rays[3][r]
        # the robots first: among many, a ray meets one soon, and the static walk then stops
        # there (a static segment at the same distance still wins the tie: lower index)
        if few:
            best, best_s, _ = _bodies(r, ray, length, moving, bodies, filt, 0, np.inf, -1,
                                      none_t, none_s, 0)  # fmt: skip
        else:
            best, best_s, _ = _walk(r, ray, length, moving, filt, stamp, 0, np.inf, -1, none_t,
                                    none_s, 0)  # fmt: skip
        best, best_s, _ = _walk(r, ray, min(length, best), static, filt, stamp, 0, best, best_s,
                                none_t, none_s, 0)  # fmt: skip
        dist[r], seg[r] = (best, best_s) if best_s >= 0 else (length, -1)


@njit(cache=True, **IEEE)
def cast_first(rays, scene):
    """The nearest hit of every ray: (distance, global segment index or -1)."""
    n = rays[0].shape[0]
    dist, seg = np.empty(n), np.empty(n, dtype=np.int64)
    _first_hits(0, n, rays, scene, dist, seg, np.empty(0), np.empty(0, dtype=np.int64))
    return dist, seg


@njit(cache=True, inline="always")
def _place_into(local, slot, poses, x, y, a):
    """``place_local`` into ``x``, ``y``, ``a``."""
    m = poses.shape[0]
    cos_a, sin_a = np.empty(m), np.empty(m)
    for k in range(m):
        cos_a[k] = math.cos(poses[k, 2])
        sin_a[k] = math.sin(poses[k, 2])
    for r in range(local.shape[0]):
        k = slot[r]
        lx, ly, la = local[r, 0], local[r, 1], local[r, 2]
        if k < 0:
            x[r], y[r], a[r] = lx, ly, la
            continue
        c, s = cos_a[k], sin_a[k]
        x[r] = poses[k, 0] + lx * c - ly * s
        y[r] = poses[k, 1] + lx * s + ly * c
        a[r] = poses[k, 2] + la


@njit(cache=True, **IEEE)
def place_local(local, slot, poses):
    """``rays.place_rays`` for rays of many robots: x = px + lx c - ly s, y = py + lx s + ly c,
    heading = pa + la (in numpy's order of operations: the same bits), with the C library's
    cos and sin of each robot's heading (``trig.py``: never numpy's CPU-dependent kernels)."""
    n = local.shape[0]
    x, y, a = np.empty(n), np.empty(n), np.empty(n)
    _place_into(local, slot, poses, x, y, a)
    return x, y, a


@njit(cache=True, **IEEE)
def place_and_cast(local, slot, poses, length, z, kind, scene, out):
    """``place_local`` then ``cast_first`` in one call, into ``out``: (ox, oy, heading,
    distance, segment), arrays of the rays' length (the caller's: a returned array costs a
    compiled call 1-2 us more to hand back than one made in Python)."""
    x, y, a, dist, seg = out
    _place_into(local, slot, poses, x, y, a)
    _first_hits(0, local.shape[0], (x, y, a, length, z, slot, kind), scene, dist, seg,
                np.empty(0), np.empty(0, dtype=np.int64))  # fmt: skip


@njit(cache=True, parallel=True, **IEEE)
def cast_first_parallel(rays, scene, blocks):
    """``cast_first`` over numba's threads in ``blocks`` blocks of rays, for big batches.

    A parallel loop takes no tuple of arrays in (numba 0.68: "scalar type Tuple(...) given for
    non scalar argument"): the tuples come apart before it and go together again in each block.
    """
    n = rays[0].shape[0]
    dist, seg = np.empty(n), np.empty(n, dtype=np.int64)
    none_t, none_s = np.empty(0), np.empty(0, dtype=np.int64)
    ox, oy, ang, length, z, slot, kind = rays
    static_g, moving_g, filt, stamp, bod = scene
    s_e, s_b, s_box, s_start, s_items, s_slot, s_skip = static_g
    m_e, m_b, m_box, m_start, m_items, m_slot, m_skip = moving_g
    vis, sslot, zmin, zmax, anyz = filt
    circles, b_start, b_items = bod
    for b in prange(blocks):
        static = (s_e, s_b, s_box, s_start, s_items, s_slot, s_skip)
        moving = (m_e, m_b, m_box, m_start, m_items, m_slot, m_skip)
        scene_b = (static, moving, (vis, sslot, zmin, zmax, anyz), stamp,
                   (circles, b_start, b_items))  # fmt: skip
        rays_b = (ox, oy, ang, length, z, slot, kind)
        lo, hi = b * n // blocks, (b + 1) * n // blocks
        _first_hits(lo, hi, rays_b, scene_b, dist, seg, none_t, none_s)
    return dist, seg


@njit(cache=True, **NO_REFCOUNTS, **IEEE)
def _every_hit(rays, scene, mode, off, hits_t, hits_s):
    """Every hit of every ray, each segment once: mode 1 counts ray r's into ``off[r + 1]``,
    mode 2 lists them in ``hits_t``/``hits_s`` from ``off[r]`` on (each pass its own stamps)."""
    static, moving, filt, stamp, bodies = scene
    few = bodies[0].shape[0] > 0
    n = off.shape[0] - 1
    for r in range(n):
        ray, length = _ray(r, rays), rays[3][r]
        tag, nh = (r, 0) if mode == 1 else (n + r, off[r])
        _, _, nh = _walk(tag, ray, length, static, filt, stamp, mode, np.inf, -1, hits_t, hits_s,
                         nh)  # fmt: skip
        if few:
            _, _, nh = _bodies(tag, ray, length, moving, bodies, filt, mode, np.inf, -1, hits_t,
                               hits_s, nh)  # fmt: skip
        else:
            _, _, nh = _walk(tag, ray, length, moving, filt, stamp, mode, np.inf, -1, hits_t,
                             hits_s, nh)  # fmt: skip
        if mode == 1:
            off[r + 1] = nh


@njit(cache=True, **IEEE)
def cast_all(rays, scene):
    """Every hit of every ray: (ray, segment, distance) sorted by ray, then distance, then
    segment (numpy's lexsort order). Two passes: count, then fill."""
    n = rays[0].shape[0]
    off = np.zeros(n + 1, dtype=np.int64)
    _every_hit(rays, scene, 1, off, np.empty(0), np.empty(0, dtype=np.int64))
    off = np.cumsum(off)
    hits_t, hits_s = np.empty(off[n]), np.empty(off[n], dtype=np.int64)
    _every_hit(rays, scene, 2, off, hits_t, hits_s)
    ri = np.empty(off[n], dtype=np.int64)
    for r in range(n):
        lo, hi = off[r], off[r + 1]
        ri[lo:hi] = r
        for a in range(lo + 1, hi):  # insertion sort by (t, seg): a few hits a ray
            tv, sv = hits_t[a], hits_s[a]
            b = a - 1
            while b >= lo and (hits_t[b] > tv or (hits_t[b] == tv and hits_s[b] > sv)):
                hits_t[b + 1], hits_s[b + 1] = hits_t[b], hits_s[b]
                b -= 1
            hits_t[b + 1], hits_s[b + 1] = tv, sv
    return ri, hits_s, hits_t
