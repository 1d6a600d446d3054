"""How far a robot still is from a world's goal, along the free space (not as the crow flies).

The LTL phase's evaluations need to tell apart two robots that both ran out of time: one that
got through four doors of the training world is fitter than one that never left the first
room. :class:`Route` gives the shortest path length (m) from any point to the nearest goal zone
through the cells the static obstacles leave free, from the physics' clearance grid, by
Dijkstra over the 8-connected cells (scipy.sparse.csgraph).
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from ...server.sim import geometry
from ...server.sim.world import World

#: A cell is free when the static clearance grid says the nearest edge is more than this far
#: (m). Chosen: the grid is conservative by two cells, so any positive value is free room.
FREE_CLEARANCE_M = 0.0


class Route:
    """Geodesic distance to the goal over a world's free space."""

    def __init__(self, world: World, clearance: float = FREE_CLEARANCE_M) -> None:
        """``clearance``: a cell is free when the clearance grid gives more than this (m); above
        0 the route keeps that far from every static edge (a corridor for a robot's body)."""
        ph = world.physics
        if ph.grid is None or not world.goals:
            raise ValueError(f"{world.name}: a route needs static obstacles and a goal zone")
        self.cell = float(ph.grid_cell)
        self.origin = np.asarray(ph.grid_origin, dtype=float)
        free = ph.grid > clearance
        h, w = free.shape
        in_goal = np.zeros((h, w), dtype=bool)
        for _, polys in world.goals:
            for poly in polys:  # test only the cells whose centres lie in the zone's bounding box
                lo = np.floor((poly.min(axis=0) - self.origin) / self.cell - 0.5).astype(int)
                hi = np.ceil((poly.max(axis=0) - self.origin) / self.cell - 0.5).astype(int)
                j0, i0 = np.maximum(lo, 0)
                j1, i1 = np.minimum(hi + 1, (w, h))
                if j0 >= j1 or i0 >= i1:
                    continue
                ys, xs = np.mgrid[i0:i1, j0:j1]
                centres = np.column_stack(
                    [
                        self.origin[0] + (xs.ravel() + 0.5) * self.cell,
                        self.origin[1] + (ys.ravel() + 0.5) * self.cell,
                    ]
                )
                inside = geometry.points_in_polygon(centres, poly).reshape(i1 - i0, j1 - j0)
                in_goal[i0:i1, j0:j1] |= inside
        goal = in_goal.ravel() & free.ravel()
        if not goal.any():
            raise ValueError(f"{world.name}: no free cell inside the goal zone")
        idx = np.arange(h * w).reshape(h, w)
        rows, cols, wts = [], [], []
        for dy, dx in ((0, 1), (1, 0), (1, 1), (1, -1)):
            j0, j1 = max(0, -dx), w - max(0, dx)  # columns j whose neighbour j + dx exists
            a = idx[: h - dy, j0:j1]
            b = idx[dy:, j0 + dx : j1 + dx]
            both = free[: h - dy, j0:j1] & free[dy:, j0 + dx : j1 + dx]
            rows.append(a[both])
            cols.append(b[both])
            wts.append(np.full(int(both.sum()), self.cell * float(np.hypot(dx, dy))))
        r, c, v = np.concatenate(rows), np.concatenate(cols), np.concatenate(wts)
        graph = coo_matrix((v, (r, c)), shape=(h * w, h * w)).tocsr()
        dist = dijkstra(graph, directed=False, indices=np.nonzero(goal)[0], min_only=True)
        self.distance = dist.reshape(h, w)  # m to the goal; inf where unreachable

    def remaining(self, x: float, y: float) -> float:
        """Path length (m) from (x, y) to the goal; the nearest free cell's if (x, y) is not."""
        i = int((y - self.origin[1]) // self.cell)
        j = int((x - self.origin[0]) // self.cell)
        h, w = self.distance.shape
        i0, i1 = max(0, i - 2), min(h, i + 3)
        j0, j1 = max(0, j - 2), min(w, j + 3)
        patch = self.distance[i0:i1, j0:j1]
        return float(patch.min()) if patch.size else float("inf")
