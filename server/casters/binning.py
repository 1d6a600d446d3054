"""The compiled caster's grids (``fastcast.py``, ``kernels.py``): segments binned into uniform
grids (CSR: cell -> segment ids), and the robot bodies placed each step.

``bin_segments`` bins segments by their boxes; ``slot_runs`` marks, cell by cell, the runs of
one robot's edges (a ray skips its own in one step); ``place_edges`` moves the robot outlines
into world coordinates; ``place_and_bin`` (many robots: a grid of their edges each step) and
``place_bodies`` (a few: each behind its bounding circle) are one step's placement in one call.
"""

from __future__ import annotations

import math

import numpy as np

from .jit import njit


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
def slot_runs(start, items, eslot):
    """For a binned grid: each item's robot slot, and where its run ends (the first later
    item of its cell with another slot), so that a ray skips its own robot's edges in a cell
    in one step: (islot, skip)."""
    m = items.shape[0]
    islot = np.empty(m, dtype=np.int64)
    skip = np.empty(m, dtype=np.int64)
    for k in range(start.shape[0] - 1):
        end = start[k + 1]
        for q in range(end - 1, start[k] - 1, -1):
            islot[q] = eslot[items[q]]
            if q + 1 < end and islot[q + 1] == islot[q]:
                skip[q] = skip[q + 1]
            else:
                skip[q] = q + 1
    return islot, skip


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


@njit(cache=True)
def place_and_bin(templates, tslot, poses, out, per_cell, cell_min, cell_max, max_cells):
    """The robots' grid of one step in one call: ``place_edges`` into ``out``, then a grid
    over the placed edges' box with ``fastcast._cell``'s cell and ``fastcast.grid_box``'s extent
    (the same arithmetic), binned by ``bin_segments``. Returns the grid's (box, start, items).
    """
    place_edges(templates, tslot, poses, out)
    n = out.shape[0]
    lo_x, lo_y, hi_x, hi_y = np.inf, np.inf, -np.inf, -np.inf
    for e in range(n):
        for c in (0, 2):
            lo_x, hi_x = min(lo_x, out[e, c]), max(hi_x, out[e, c])
            lo_y, hi_y = min(lo_y, out[e, c + 1]), max(hi_y, out[e, c + 1])
    area = max(hi_x - lo_x, 0.1) * max(hi_y - lo_y, 0.1)
    cell = min(max(math.sqrt(area * per_cell / n), cell_min), cell_max)
    bx, by = lo_x - cell * 0.5, lo_y - cell * 0.5
    ex, ey = hi_x + cell * 0.5, hi_y + cell * 0.5
    nx = max(1, int(math.ceil((ex - bx) / cell)))
    ny = max(1, int(math.ceil((ey - by) / cell)))
    while nx * ny > max_cells:
        cell *= 2.0
        nx = max(1, int(math.ceil((ex - bx) / cell)))
        ny = max(1, int(math.ceil((ey - by) / cell)))
    box = np.array([bx, by, cell, float(nx), float(ny)])
    start, items = bin_segments(out, bx, by, cell, nx, ny)
    islot, skip = slot_runs(start, items, tslot)
    return box, start, items, islot, skip


@njit(cache=True)
def place_bodies(templates, tslot, poses, out, body_slot, radius, circles):
    """``place_edges`` into ``out``, and each body's bounding circle at its robot's pose."""
    place_edges(templates, tslot, poses, out)
    for b in range(body_slot.shape[0]):
        circles[b, 0] = poses[body_slot[b], 0]
        circles[b, 1] = poses[body_slot[b], 1]
        circles[b, 2] = radius[b]
