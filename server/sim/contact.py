"""The physics' narrow phase compiled: does a robot's body, at a pose, overlap anything?

Stage refuses a move whose blocks would overlap an obstacle. Every piece of geometry here is
convex: a robot's body is convex polygons (``geometry.convex_parts``) and segments, an obstacle
is segments. Two convex shapes overlap unless an axis separates them (the separating axis
theorem): the edge normals of both, and a segment's own direction (a segment is a polygon
without area, and two segments on one line are apart only along it). Shapes that touch
overlap, as pymunk's ``shape_query`` says of them, which was the narrow phase before and is
the oracle in ``tests/test_contact.py``.

One compiled call (``resolve``) takes a step's candidate robots (the broad phase's) in index
order, as the pymunk loop did: each robot is tested at its intermediate poses against the
static segments near it (a grid of their boxes) and against the other candidates where they
stand now (those before it already moved or stopped, those after it where they were), then
stands at its new pose or, blocked, at its old one and stalls.

The kernels are ``casters/jit.py``'s (compiled ahead of time, or by numba on the first call):
this module is imported by the first step that has a candidate (``physics.py``).
"""

from __future__ import annotations

import math

import numpy as np

from ..casters.jit import njit

#: a full turn (rad)
TAU = math.tau


@njit(cache=True, inline="always")
def _apart_on(ax, ay, a, na, b, nb):  # pragma: no cover - compiled
    """Whether the projections of vertex sets ``a[:na]`` and ``b[:nb]`` on axis (ax, ay) are
    apart (strictly: touching is overlap)."""
    lo_a = hi_a = a[0, 0] * ax + a[0, 1] * ay
    for k in range(1, na):
        p = a[k, 0] * ax + a[k, 1] * ay
        lo_a, hi_a = min(lo_a, p), max(hi_a, p)
    lo_b = hi_b = b[0, 0] * ax + b[0, 1] * ay
    for k in range(1, nb):
        p = b[k, 0] * ax + b[k, 1] * ay
        lo_b, hi_b = min(lo_b, p), max(hi_b, p)
    return hi_a < lo_b or hi_b < lo_a


@njit(cache=True, inline="always")
def _separated_by_edges(a, na, b, nb):  # pragma: no cover - compiled
    """Whether an edge normal of polygon ``a[:na]`` (a segment: also its direction) separates
    it from ``b[:nb]``."""
    m = na if na > 2 else 1
    for k in range(m):
        k2 = (k + 1) % na
        ex, ey = a[k2, 0] - a[k, 0], a[k2, 1] - a[k, 1]
        if _apart_on(-ey, ex, a, na, b, nb):
            return True
        if na == 2 and _apart_on(ex, ey, a, na, b, nb):
            return True
    return False


@njit(cache=True, inline="always")
def overlap(a, na, b, nb):  # pragma: no cover - compiled
    """Whether convex vertex sets ``a[:na]`` and ``b[:nb]`` (polygons, or segments of 2)
    overlap or touch."""
    return not (_separated_by_edges(a, na, b, nb) or _separated_by_edges(b, nb, a, na))


@njit(cache=True, inline="always")
def _place(pv, lo, hi, x, y, c, s, out):  # pragma: no cover - compiled
    """Vertices ``pv[lo:hi]`` (a robot's frame) at pose (x, y) with heading cos c, sin s."""
    for k in range(hi - lo):
        vx, vy = pv[lo + k, 0], pv[lo + k, 1]
        out[k, 0] = x + vx * c - vy * s
        out[k, 1] = y + vx * s + vy * c
    return hi - lo


@njit(cache=True)
def _blocked(
    i, x, y, a, bodies, static, cur, near, buf_a, buf_b, seg, stamp, tag
):  # pragma: no cover
    """Whether robot ``i`` at (x, y, a) overlaps a static segment or another candidate.
    ``near`` is ``_cand_grid``'s grid of the candidates; returns (blocked, last tag)."""
    pv, p_start, p_z, r_start, radius = bodies
    se, sz, box, g_start, g_items = static
    # robot i's vertices placed once for this pose: piece p is buf_a[p_start[p] - v0:]
    v0 = p_start[r_start[i]]
    _place(pv, v0, p_start[r_start[i + 1]], x, y, math.cos(a), math.sin(a), buf_a)
    ri = radius[i]
    # the static segments whose boxes share a grid cell with the robot's box
    nx, ny = int(box[3]), int(box[4])
    if nx > 0:
        cell = box[2]
        i0 = max(0, int(math.floor((x - ri - box[0]) / cell)))
        i1 = min(nx - 1, int(math.floor((x + ri - box[0]) / cell)))
        j0 = max(0, int(math.floor((y - ri - box[1]) / cell)))
        j1 = min(ny - 1, int(math.floor((y + ri - box[1]) / cell)))
        for p in range(r_start[i], r_start[i + 1]):
            piece, na = buf_a[p_start[p] - v0 :], p_start[p + 1] - p_start[p]
            z0, z1 = p_z[p, 0], p_z[p, 1]
            tag += 1
            for gj in range(j0, j1 + 1):
                for gi in range(i0, i1 + 1):
                    k = gj * nx + gi
                    for q in range(g_start[k], g_start[k + 1]):
                        e = g_items[q]
                        if stamp[e] == tag:
                            continue
                        stamp[e] = tag
                        if not (sz[e, 0] <= z1 and sz[e, 1] >= z0):
                            continue
                        seg[0, 0], seg[0, 1] = se[e, 0], se[e, 1]
                        seg[1, 0], seg[1, 1] = se[e, 2], se[e, 3]
                        if overlap(piece, na, seg, 2):
                            return True, tag
    # the other candidates, where they stand now (their old poses binned: a cell apart at most)
    gx, gy, gcell, gnx, gny, c_start, c_items = near
    ci = min(max(int((x - gx) / gcell), 0), gnx - 1)
    cj_ = min(max(int((y - gy) / gcell), 0), gny - 1)
    for bj in range(max(cj_ - 1, 0), min(cj_ + 2, gny)):
        for bi in range(max(ci - 1, 0), min(ci + 2, gnx)):
            k = bj * gnx + bi
            for q in range(c_start[k], c_start[k + 1]):
                j = c_items[q]
                if j == i:
                    continue
                dx, dy = cur[j, 0] - x, cur[j, 1] - y
                if math.hypot(dx, dy) > ri + radius[j]:
                    continue
                w0 = p_start[r_start[j]]  # robot j's vertices, placed once
                _place(pv, w0, p_start[r_start[j + 1]], cur[j, 0], cur[j, 1],
                       math.cos(cur[j, 2]), math.sin(cur[j, 2]), buf_b)  # fmt: skip
                for p in range(r_start[i], r_start[i + 1]):
                    piece, na = buf_a[p_start[p] - v0 :], p_start[p + 1] - p_start[p]
                    z0, z1 = p_z[p, 0], p_z[p, 1]
                    for pj in range(r_start[j], r_start[j + 1]):
                        if not (p_z[pj, 0] <= z1 and p_z[pj, 1] >= z0):
                            continue
                        other, nb = buf_b[p_start[pj] - w0 :], p_start[pj + 1] - p_start[pj]
                        if overlap(piece, na, other, nb):
                            return True, tag
    return False, tag


@njit(cache=True)
def _cand_grid(old, new, cand, radius):  # pragma: no cover - compiled
    """The candidates binned by their old positions in cells of 2 r_max + s_max (the largest
    radius and move among them): a robot within reach of a test pose (r_i + r_j of where it
    stands now, at most s_max from its old pose) lies in the pose's cell or a neighbour.
    Returns (x0, y0, cell, nx, ny, start, items)."""
    lo_x, lo_y, hi_x, hi_y, r_max, s_max = np.inf, np.inf, -np.inf, -np.inf, 0.0, 0.0
    for i in cand:
        lo_x, hi_x = min(lo_x, old[i, 0]), max(hi_x, old[i, 0])
        lo_y, hi_y = min(lo_y, old[i, 1]), max(hi_y, old[i, 1])
        r_max = max(r_max, radius[i])
        s_max = max(s_max, math.hypot(new[i, 0] - old[i, 0], new[i, 1] - old[i, 1]))
    cell = max(2.0 * r_max + s_max, 1e-6)
    while True:
        nx = int((hi_x - lo_x) / cell) + 1
        ny = int((hi_y - lo_y) / cell) + 1
        if nx * ny <= 4 * cand.shape[0] + 16:
            break
        cell *= 2.0
    count = np.zeros(nx * ny + 1, dtype=np.int64)
    cell_of = np.empty(cand.shape[0], dtype=np.int64)
    for q in range(cand.shape[0]):
        i = cand[q]
        a = min(int((old[i, 0] - lo_x) / cell), nx - 1)
        b = min(int((old[i, 1] - lo_y) / cell), ny - 1)
        cell_of[q] = b * nx + a
        count[cell_of[q] + 1] += 1
    start = np.cumsum(count)
    fill = start[:-1].copy()
    items = np.empty(cand.shape[0], dtype=np.int64)
    for q in range(cand.shape[0]):
        items[fill[cell_of[q]]] = cand[q]
        fill[cell_of[q]] += 1
    return lo_x, lo_y, cell, nx, ny, start, items


@njit(cache=True)
def turn(x):  # pragma: no cover - compiled
    """``math.remainder(x, tau)`` (which numba lacks) for a step's change of heading, |x| <
    5 pi: x - n tau with n the nearest integer to x / tau (ties to even), which is exact there
    (Sterbenz: x and n tau within a factor of two), as the remainder itself is."""
    return x - np.rint(x / TAU) * TAU


@njit(cache=True)
def resolve(old, new, nsub, cand, bodies, static, stamp, out, stalled):  # pragma: no cover
    """Moves of the candidate robots ``cand`` (ascending) from ``old`` to ``new`` (N, 3),
    each tested at ``nsub`` poses along the way (headings turning the short way, the last pose
    ``new`` itself). ``bodies``: (vertices (V, 2), piece starts (P+1,), piece heights (P, 2),
    each robot's first piece (N+1,), radii (N,)); ``static``: (segments (S, 4), heights
    (S, 2), box, start, items), their boxes binned as ``kernels.bin_segments`` bins; ``stamp``
    (S+1,) marks the segments a query has met, its last element the last query's tag.
    Fills ``out`` (N, 3), the poses, and ``stalled`` (N,) (the caller's: arrays made in
    Python are cheaper than arrays handed back): a blocked robot keeps its old pose and
    stalls; the others stand at ``new``."""
    out[:] = new
    stalled[:] = False
    cur = old.copy()
    near = _cand_grid(old, new, cand, bodies[4])
    p_start, r_start = bodies[1], bodies[3]
    width = 2  # the most vertices of one robot
    for i in range(r_start.shape[0] - 1):
        width = max(width, p_start[r_start[i + 1]] - p_start[r_start[i]])
    buf_a, buf_b = np.empty((width, 2)), np.empty((width, 2))
    seg = np.empty((2, 2))
    tag = stamp[-1]  # the last query's tag (stamps name queries, not steps)
    for i in cand:
        ox, oy, oa = old[i, 0], old[i, 1], old[i, 2]
        nx, ny, na = new[i, 0], new[i, 1], new[i, 2]
        m = nsub[i]
        da = turn(na - oa)
        hit = False
        for k in range(1, m + 1):
            if k == m:
                x, y, a = nx, ny, na
            else:
                f = k / m
                x, y, a = ox + (nx - ox) * f, oy + (ny - oy) * f, oa + da * f
            hit, tag = _blocked(i, x, y, a, bodies, static, cur, near, buf_a, buf_b, seg,
                                stamp, tag)  # fmt: skip
            if hit:
                break
        if hit:
            stalled[i] = True
            out[i, 0], out[i, 1], out[i, 2] = ox, oy, oa
        cur[i, 0], cur[i, 1], cur[i, 2] = out[i, 0], out[i, 1], out[i, 2]
    stamp[-1] = tag
