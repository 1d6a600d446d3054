"""The physics' broad phase compiled: which robots a step's moves may bring into contact.

A robot is *near* when the static distance grid says a wall may lie within its reach (body
radius plus this step's move), or another robot's reach overlaps its own. Only near robots
go to pymunk's narrow phase (``physics.py``); in open space, as most steps of most robots
are, a step costs one compiled call instead of a dozen numpy calls (Stage's simple.world,
2 Pioneers: 53 -> a few us a step, 2026-12-22).

Robot pairs are found by a uniform grid over the robots (cells as wide as the largest pair
reach, so a close pair shares a cell or neighbours): every pair a cell apart or closer is
tested, ``hypot(dx, dy) <= reach_i + reach_j``. For a few robots the grid is one cell and
every pair is tested. No scipy k-d tree: the same pairs, without its import (0.2 s).
"""

from __future__ import annotations

import math

import numpy as np

from ..casters.jit import njit

#: Chosen: at most this many cells in the robots' grid (a swarm spread over a huge world
#: with short reaches gets bigger cells, never a huge grid).
MAX_PAIR_CELLS = 1 << 20


@njit(cache=True)
def near_robots(old, new, radius, active, grid, gx0, gy0, gcell, near, step):  # pragma: no cover
    """Which robots may touch something when moving from ``old`` to ``new`` (N, 3), into
    ``near`` (N,) bool, how far each moves, into ``step`` (N,) m (the caller's arrays: cheaper
    made in Python than handed back), and returns how many of the near ones are ``active``
    (have bodies that collide). ``grid`` is the static clearance grid (a lower bound on the
    distance to any static edge per cell; an empty (0, 0) grid: no static geometry), its
    origin (gx0, gy0) and cell (m)."""
    n = old.shape[0]
    near[:] = False
    reach = np.empty(n)
    h, w = grid.shape
    far = 0.0
    for i in range(n):
        step[i] = math.hypot(new[i, 0] - old[i, 0], new[i, 1] - old[i, 1])
        reach[i] = radius[i] + step[i]
        far = max(far, reach[i])
        gi = math.floor((old[i, 0] - gx0) / gcell)
        gj = math.floor((old[i, 1] - gy0) / gcell)
        if 0 <= gi < w and 0 <= gj < h and grid[gj, gi] <= reach[i]:
            near[i] = True
    if n >= 2:  # robot pairs
        # the robots' grid: cells at least 2 * far wide, so a pair within reach is a cell apart
        lo_x, lo_y, hi_x, hi_y = np.inf, np.inf, -np.inf, -np.inf
        for i in range(n):
            lo_x, hi_x = min(lo_x, old[i, 0]), max(hi_x, old[i, 0])
            lo_y, hi_y = min(lo_y, old[i, 1]), max(hi_y, old[i, 1])
        cell = max(2.0 * far, 1e-6)
        while True:
            nx = int((hi_x - lo_x) / cell) + 1
            ny = int((hi_y - lo_y) / cell) + 1
            if nx * ny <= MAX_PAIR_CELLS:
                break
            cell *= 2.0
        ci = np.empty(n, dtype=np.int64)
        count = np.zeros(nx * ny + 1, dtype=np.int64)
        for i in range(n):
            a = min(int((old[i, 0] - lo_x) / cell), nx - 1)
            b = min(int((old[i, 1] - lo_y) / cell), ny - 1)
            ci[i] = b * nx + a
            count[ci[i] + 1] += 1
        start = np.cumsum(count)
        fill = start[:-1].copy()
        members = np.empty(n, dtype=np.int64)
        for i in range(n):  # robots in index order within each cell
            members[fill[ci[i]]] = i
            fill[ci[i]] += 1
        for i in range(n):
            a, b = ci[i] % nx, ci[i] // nx
            for bj in range(max(b - 1, 0), min(b + 2, ny)):
                for aj in range(max(a - 1, 0), min(a + 2, nx)):
                    k = bj * nx + aj
                    for q in range(start[k], start[k + 1]):
                        j = members[q]
                        if j <= i:
                            continue
                        d = math.hypot(old[i, 0] - old[j, 0], old[i, 1] - old[j, 1])
                        if d <= reach[i] + reach[j]:
                            near[i] = True
                            near[j] = True
    candidates = 0
    for i in range(n):
        if near[i] and active[i]:
            candidates += 1
    return candidates
