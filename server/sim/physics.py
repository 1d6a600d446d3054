"""Contacts: pymunk holds every obstacle's geometry and tells whether a proposed move overlaps.

Stage refuses a move that would make a model's blocks overlap an obstacle (``TestCollision``):
the pose stays and the model stalls. zenstage does the same with pymunk shapes: static obstacles
are segments (the same edges the ray caster uses), robot bodies are convex polygons on kinematic
bodies. A compiled broad phase (``broadphase.py``) keeps the cost flat for large swarms: a
distance grid around the static geometry and a grid over the robots; only robots near
something reach pymunk.
A long move is tested at intermediate poses, so no robot tunnels through a thin wall.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
import pymunk

from . import broadphase, geometry

#: Largest fraction of a robot's smallest extent it may move between two collision tests.
#: Chosen: half its width guarantees that a zero-thickness wall crosses the body at some test.
SUBSTEP_FRACTION = 0.5
#: Cells of the static distance grid are at least this big (m); chosen for memory (<= 16 MB).
MIN_GRID_CELL = 0.02
MAX_GRID_CELLS = 2000


@dataclass
class StaticPart:
    """An obstacle's edges in world coordinates and its height range."""

    model_index: int
    edges: np.ndarray  # (M, 4)
    zmin: float
    zmax: float


@dataclass
class MoverPart:
    """One rigid piece of a robot in the robot's frame (convex polygon or segments)."""

    model_index: int
    polygons: list[np.ndarray]
    edges: np.ndarray
    zmin: float
    zmax: float


class Physics:
    """Static obstacles and robot bodies; refuses moves that overlap."""

    def __init__(
        self,
        static_parts: list[StaticPart],
        movers: list[list[MoverPart]],
        mover_active: list[bool],
        min_extent: np.ndarray,
        resolution: float,
    ) -> None:
        self.space = pymunk.Space()
        self._z: dict[pymunk.Shape, tuple[float, float]] = {}
        self._owner: dict[pymunk.Shape, int] = {}  # -1 static, else robot slot
        self.hit_model: dict[pymunk.Shape, int] = {}
        static_edges = []
        for part in static_parts:
            for x0, y0, x1, y1 in part.edges:
                if x0 == x1 and y0 == y1:
                    continue
                s = pymunk.Segment(self.space.static_body, (x0, y0), (x1, y1), 0.0)
                self._register(s, -1, part.zmin, part.zmax, part.model_index)
            static_edges.append(part.edges)
        self.static_edges = np.vstack(static_edges) if static_edges else np.zeros((0, 4))

        self.bodies: list[pymunk.Body] = []
        self.shapes: list[list[pymunk.Shape]] = []
        self.active = np.array(mover_active, dtype=bool)
        radius = np.zeros(len(movers))
        for slot, parts in enumerate(movers):
            body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
            self.space.add(body)
            shapes = []
            filt = pymunk.ShapeFilter(group=slot + 1)
            for part in parts:
                for poly in part.polygons:
                    for piece in geometry.convex_parts(poly):
                        shapes.append(pymunk.Poly(body, [tuple(p) for p in piece]))
                        self._register(shapes[-1], slot, part.zmin, part.zmax, part.model_index)
                        radius[slot] = max(radius[slot], float(np.hypot(*piece.T).max()))
                for x0, y0, x1, y1 in part.edges:
                    shapes.append(pymunk.Segment(body, (x0, y0), (x1, y1), 0.0))
                    self._register(shapes[-1], slot, part.zmin, part.zmax, part.model_index)
                    radius[slot] = max(radius[slot], math.hypot(x0, y0), math.hypot(x1, y1))
            for s in shapes:
                s.filter = filt
            self.bodies.append(body)
            self.shapes.append(shapes)
        self.radius = radius
        #: Chipmunk itself, when this pymunk lets us at it: :meth:`place` calls it directly
        self._cp, self._space_ptr, self._body_ptrs = chipmunk(self.space, self.bodies)
        self.min_extent = np.maximum(np.asarray(min_extent, dtype=float), 1e-3)
        #: With the broad phase off every robot is tested by pymunk each step (the baseline
        #: the step benchmark compares against).
        self.broadphase = True
        self._placed = np.full((len(movers), 3), np.nan)  # last pose given to each body
        self._build_grid(resolution)
        #: the static grid as the compiled broad phase takes it (``broadphase.near_robots``)
        self._grid_args = (
            (np.zeros((0, 0), dtype=np.float32), 0.0, 0.0, 1.0)
            if self.grid is None
            else (self.grid, *map(float, self.grid_origin), float(self.grid_cell))
        )

    def _register(self, s: pymunk.Shape, owner: int, z0: float, z1: float, model: int) -> None:
        if owner < 0:
            self.space.add(s)
        self._z[s] = (z0, z1)
        self._owner[s] = owner
        self.hit_model[s] = model

    def attach(self) -> None:
        """Add the robot shapes to the space (after construction, once)."""
        for shapes in self.shapes:
            if shapes:
                self.space.add(*shapes)

    # -- static broad phase -----------------------------------------------------------------
    def _build_grid(self, resolution: float) -> None:
        e = self.static_edges
        self.grid = None
        if len(e) == 0:
            return
        pad = float(self.radius.max(initial=0.0)) + 1.0
        x0 = min(e[:, 0].min(), e[:, 2].min()) - pad
        y0 = min(e[:, 1].min(), e[:, 3].min()) - pad
        x1 = max(e[:, 0].max(), e[:, 2].max()) + pad
        y1 = max(e[:, 1].max(), e[:, 3].max()) + pad
        cell = max(
            resolution, MIN_GRID_CELL, (x1 - x0) / MAX_GRID_CELLS, (y1 - y0) / MAX_GRID_CELLS
        )
        w, h = int(math.ceil((x1 - x0) / cell)) + 1, int(math.ceil((y1 - y0) / cell)) + 1
        occ = np.full((h, w), 255, dtype=np.uint8)
        pts = np.round((e - [x0, y0, x0, y0]) / cell).astype(np.int32)
        for a, b, c, d in pts:
            cv2.line(occ, (int(a), int(b)), (int(c), int(d)), 0, 1, cv2.LINE_8)
        dist = cv2.distanceTransform(occ, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
        # A point in a cell is at least (dist - 2 cells) from the nearest edge: one cell for
        # the rasterisation of the edge, one for the point's offset inside its cell.
        self.grid = np.maximum(dist - 2.0, 0.0) * cell
        self.grid_origin = (x0, y0)
        self.grid_cell = cell

    # -- narrow phase -----------------------------------------------------------------------
    def place(self, slot: int, x: float, y: float, a: float) -> None:
        _cp = self._cp
        if _cp is not None:  # the same three Chipmunk calls pymunk's setters make, minus overhead
            ptr = self._body_ptrs[slot]
            _cp.cpBodySetPosition(ptr, (x, y))
            _cp.cpBodySetAngle(ptr, a)
            _cp.cpSpaceReindexShapesForBody(self._space_ptr, ptr)
            return
        b = self.bodies[slot]
        b.position = (x, y)
        b.angle = a
        self.space.reindex_shapes_for_body(b)

    def _overlaps(self, slot: int, near: set[int]) -> int | None:
        """The model index of the first obstacle robot ``slot`` overlaps, or None."""
        for s in self.shapes[slot]:
            z0, z1 = self._z[s]
            for hit in self.space.shape_query(s):
                owner = self._owner.get(hit.shape)
                if owner is None or (owner >= 0 and owner not in near):
                    continue  # a robot the broad phase proved far away (its body is stale)
                hz0, hz1 = self._z[hit.shape]
                if hz0 <= z1 and hz1 >= z0:
                    return self.hit_model[hit.shape]
        return None

    def move(self, old: np.ndarray, new: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Accept or refuse each robot's move; returns (poses, stalled)."""
        n = len(old)
        if n == 0:
            return new.copy(), np.zeros(0, dtype=bool)
        old = np.ascontiguousarray(old, dtype=float)
        near, step, candidates = broadphase.near_robots(
            old, np.ascontiguousarray(new, dtype=float), self.radius, self.active,
            *self._grid_args,
        )  # fmt: skip
        if not self.broadphase:
            near[:] = True
        elif candidates == 0:  # nothing near anything: every move stands
            return new.copy(), np.zeros(n, dtype=bool)
        out = new.copy()
        stalled = np.zeros(n, dtype=bool)
        cand = np.flatnonzero(near & self.active)
        if cand.size == 0:
            return out, stalled
        cset = set(cand.tolist())
        # Bodies of robots that were candidates last step still sit where they were left.
        stale = cand[np.any(self._placed[cand] != old[cand], axis=1)]
        for i in stale.tolist():
            self.place(i, *old[i].tolist())
        olds, news = old[cand].tolist(), new[cand].tolist()
        nsubs = np.maximum(1, np.ceil(step[cand] / (SUBSTEP_FRACTION * self.min_extent[cand])))
        for i, o, nw, nsub in zip(
            cand.tolist(), olds, news, nsubs.astype(int).tolist(), strict=True
        ):
            if self._blocked(i, o, nw, nsub, cset):
                stalled[i] = True
                out[i] = old[i]
                self.place(i, *o)
        self._placed[cand] = out[cand]
        return out, stalled

    def _blocked(self, i: int, o: list, nw: list, nsub: int, near: set[int]) -> bool:
        """Robot ``i`` moved from pose ``o`` to ``nw`` in ``nsub`` tests: does it overlap?
        (Its body is left at the last pose tested.)"""
        (ox, oy, oa), (nx, ny, na) = o, nw
        da = math.remainder(na - oa, math.tau)
        for k in range(1, nsub + 1):
            f = k / nsub
            if k == nsub:
                self.place(i, nx, ny, na)
            else:
                self.place(i, ox + (nx - ox) * f, oy + (ny - oy) * f, oa + da * f)
            if self._overlaps(i, near) is not None:
                return True
        return False


def chipmunk(space: pymunk.Space, bodies: list[pymunk.Body]) -> tuple:
    """pymunk's cffi handle to Chipmunk, the space's pointer and each body's: (lib, space,
    bodies), or (None, None, []) when this pymunk does not have them. Private pymunk (7.x:
    ``pymunk._chipmunk.lib``, ``Space._space``, ``Body._body``), so kept here alone, and
    ``tests/test_private_apis.py`` fails if a pymunk changes them; without them the public
    setters run (the same poses, a little slower)."""
    try:
        from pymunk._chipmunk import lib

        return lib, space._space, [b._body for b in bodies]
    except (ImportError, AttributeError):  # pragma: no cover - another pymunk
        return None, None, []
