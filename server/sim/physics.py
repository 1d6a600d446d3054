"""Contacts: whether a proposed move makes a robot's body overlap an obstacle or a robot.

Stage refuses a move that would make a model's blocks overlap an obstacle (``TestCollision``):
the pose stays and the model stalls. zenstage does the same: static obstacles are segments (the
same edges the ray caster uses), robot bodies convex polygons and segments. A compiled broad
phase (``broadphase.py``) finds the robots near something (a distance grid around the static
geometry, a grid over the robots); a compiled narrow phase (``contact.py``, separating axes)
tests only those, at intermediate poses along a long move, so no robot tunnels through a thin
wall. pymunk's ``shape_query`` was the narrow phase before and stays as its oracle
(``narrow="pymunk"``, ``ZENSTAGE_PHYSICS=pymunk``; ``tests/test_contact.py`` compares them).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import cv2
import numpy as np

from . import broadphase, geometry

#: Largest fraction of a robot's smallest extent it may move between two collision tests.
#: Chosen: half its width guarantees that a zero-thickness wall crosses the body at some test.
SUBSTEP_FRACTION = 0.5
#: Cells of the static distance grid are at least this big (m); chosen for memory (<= 16 MB).
MIN_GRID_CELL = 0.02
MAX_GRID_CELLS = 2000
#: The narrow phases: compiled separating axes (default) and pymunk (the oracle).
NARROW_PHASES = ("compiled", "pymunk")
#: Chosen: the static segments' grid for the narrow phase has cells this many times the
#: largest robot radius wide (at least MIN_GRID_CELL), so a robot's box spans a few cells.
CONTACT_CELL_RADII = 2.0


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
        narrow: str | None = None,
    ) -> None:
        self.narrow = narrow or os.environ.get("ZENSTAGE_PHYSICS", "compiled")
        if self.narrow not in NARROW_PHASES:
            raise ValueError(
                f"narrow phase must be one of {', '.join(NARROW_PHASES)}, got {narrow!r}"
            )
        self.static_parts = static_parts
        self.movers = movers
        edges = [p.edges for p in static_parts]
        self.static_edges = np.vstack(edges) if edges else np.zeros((0, 4))
        self.active = np.array(mover_active, dtype=bool)
        # every robot piece as a convex vertex list in its robot's frame (a segment: 2)
        verts, starts, zs, robot_starts = [], [0], [], [0]
        radius = np.zeros(len(movers))
        for slot, parts in enumerate(movers):
            for part in parts:
                pieces = [p for poly in part.polygons for p in geometry.convex_parts(poly)]
                pieces += [np.array([[x0, y0], [x1, y1]]) for x0, y0, x1, y1 in part.edges]
                for piece in pieces:
                    verts.append(np.asarray(piece, dtype=float).reshape(-1, 2))
                    starts.append(starts[-1] + len(verts[-1]))
                    zs.append((part.zmin, part.zmax))
                    radius[slot] = max(radius[slot], float(np.hypot(*verts[-1].T).max()))
            robot_starts.append(len(zs))
        self.radius = radius
        #: the narrow phase's robots (``contact.resolve``): vertices, CSR of pieces, heights,
        #: CSR of each robot's pieces, bounding radii
        self._bodies = (
            np.vstack(verts) if verts else np.zeros((0, 2)),
            np.array(starts, dtype=np.int64),
            np.array(zs, dtype=float).reshape(-1, 2),
            np.array(robot_starts, dtype=np.int64),
            radius,
        )
        self.min_extent = np.maximum(np.asarray(min_extent, dtype=float), 1e-3)
        #: With the broad phase off every robot is tested by the narrow phase each step (the
        #: baseline the step benchmark compares against).
        self.broadphase = True
        self._build_grid(resolution)
        #: the static grid as the compiled broad phase takes it (``broadphase.near_robots``)
        self._grid_args = (
            (np.zeros((0, 0)), 0.0, 0.0, 1.0)
            if self.grid is None
            else (self.grid, *map(float, self.grid_origin), float(self.grid_cell))
        )
        self._static: tuple | None = None  # the narrow phase's static segments, binned once
        self._pymunk: PymunkPhysics | None = None

    def attach(self) -> None:
        """Build the pymunk oracle now, if it is the narrow phase (after construction, once)."""
        if self.narrow == "pymunk":
            self.oracle()

    def oracle(self) -> PymunkPhysics:
        """pymunk's world of the same geometry (built on first use)."""
        if self._pymunk is None:
            self._pymunk = PymunkPhysics(self.static_parts, self.movers)
        return self._pymunk

    @property
    def space(self):
        """The pymunk oracle's space (benchmarks cast pymunk's rays in it)."""
        return self.oracle().space

    def place(self, slot: int, x: float, y: float, a: float) -> None:
        """Put robot ``slot``'s pymunk body at a pose (the oracle's)."""
        self.oracle().place(slot, x, y, a)

    def _contact_static(self) -> tuple:
        """The static segments (non-degenerate), their heights and a grid of their boxes."""
        from ..casters import fastcast, kernels

        rows, zs = [], []
        for part in self.static_parts:
            keep = ~(
                (part.edges[:, 0] == part.edges[:, 2]) & (part.edges[:, 1] == part.edges[:, 3])
            )
            rows.append(part.edges[keep])
            zs.append(np.tile([part.zmin, part.zmax], (int(keep.sum()), 1)))
        se = np.ascontiguousarray(np.vstack(rows)) if rows else np.zeros((0, 4))
        sz = np.ascontiguousarray(np.vstack(zs)) if zs else np.zeros((0, 2))
        self._stamp = np.zeros(len(se) + 1, dtype=np.int64)
        if len(se) == 0:
            return se, sz, np.zeros(5), np.zeros(1, np.int64), np.zeros(0, np.int64)
        cell = max(CONTACT_CELL_RADII * float(self.radius.max(initial=0.0)), MIN_GRID_CELL)
        box = fastcast.grid_box(se, cell)
        start, items = kernels.bin_segments(se, box[0], box[1], box[2], int(box[3]), int(box[4]))
        return se, sz, box, start, items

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
        # float64 whatever ``cell`` is (a numpy float made the product float64, a Python
        # float left it float32): one type for the compiled broad phase, the same values
        self.grid = (np.maximum(dist - 2.0, 0.0) * cell).astype(np.float64)
        self.grid_origin = (x0, y0)
        self.grid_cell = cell

    # -- the step ----------------------------------------------------------------------------
    def move(self, old: np.ndarray, new: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Accept or refuse each robot's move; returns (poses, stalled)."""
        n = len(old)
        if n == 0:
            return new.copy(), np.zeros(0, dtype=bool)
        old = np.ascontiguousarray(old, dtype=float)
        new = np.ascontiguousarray(new, dtype=float)
        near, step = np.empty(n, dtype=bool), np.empty(n)
        candidates = broadphase.near_robots(
            old, new, self.radius, self.active, *self._grid_args, near, step
        )
        if not self.broadphase:
            near[:] = True
        elif candidates == 0:  # nothing near anything: every move stands
            return new.copy(), np.zeros(n, dtype=bool)
        cand = np.flatnonzero(near & self.active)
        if cand.size == 0:
            return new.copy(), np.zeros(n, dtype=bool)
        nsub = np.maximum(1, np.ceil(step / (SUBSTEP_FRACTION * self.min_extent))).astype(np.int64)
        if self.narrow == "pymunk":
            return self.oracle().move(old, new, cand, nsub)
        from . import contact

        if self._static is None:
            self._static = self._contact_static()
        out, stalled = np.empty_like(new), np.empty(n, dtype=bool)
        contact.resolve(old, new, nsub, cand, self._bodies, self._static, self._stamp, out, stalled)
        return out, stalled


class PymunkPhysics:
    """The narrow phase in pymunk (the compiled one's oracle): static segments, robot bodies as
    kinematic bodies of convex polygons and segments, ``shape_query`` for overlaps."""

    def __init__(self, static_parts: list[StaticPart], movers: list[list[MoverPart]]) -> None:
        import pymunk

        self.space = pymunk.Space()
        self._z: dict = {}
        self._owner: dict = {}  # shape -> -1 static, else robot slot
        self.hit_model: dict = {}
        for part in static_parts:
            for x0, y0, x1, y1 in part.edges:
                if x0 == x1 and y0 == y1:
                    continue
                s = pymunk.Segment(self.space.static_body, (x0, y0), (x1, y1), 0.0)
                self.space.add(s)
                self._register(s, -1, part)
        self.bodies: list = []
        self.shapes: list[list] = []
        for slot, parts in enumerate(movers):
            body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
            self.space.add(body)
            shapes = []
            filt = pymunk.ShapeFilter(group=slot + 1)
            for part in parts:
                for poly in part.polygons:
                    for piece in geometry.convex_parts(poly):
                        shapes.append(pymunk.Poly(body, [tuple(p) for p in piece]))
                        self._register(shapes[-1], slot, part)
                for x0, y0, x1, y1 in part.edges:
                    shapes.append(pymunk.Segment(body, (x0, y0), (x1, y1), 0.0))
                    self._register(shapes[-1], slot, part)
            for s in shapes:
                s.filter = filt
            if shapes:
                self.space.add(*shapes)
            self.bodies.append(body)
            self.shapes.append(shapes)
        #: Chipmunk itself, when this pymunk lets us at it: :meth:`place` calls it directly
        self._cp, self._space_ptr, self._body_ptrs = chipmunk(self.space, self.bodies)
        self._placed = np.full((len(movers), 3), np.nan)  # last pose given to each body

    def _register(self, s, owner: int, part: StaticPart | MoverPart) -> None:
        self._z[s] = (part.zmin, part.zmax)
        self._owner[s] = owner
        self.hit_model[s] = part.model_index

    def move(
        self, old: np.ndarray, new: np.ndarray, cand: np.ndarray, nsubs: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """The candidates' moves (``Physics.move``'s), tested by pymunk: (poses, stalled)."""
        out = new.copy()
        stalled = np.zeros(len(old), dtype=bool)
        cset = set(cand.tolist())
        # Bodies of robots that were candidates last step still sit where they were left.
        stale = cand[np.any(self._placed[cand] != old[cand], axis=1)]
        for i in stale.tolist():
            self.place(i, *old[i].tolist())
        olds, news = old[cand].tolist(), new[cand].tolist()
        for i, o, nw, nsub in zip(cand.tolist(), olds, news, nsubs[cand].tolist(), strict=True):
            if self._blocked(i, o, nw, nsub, cset):
                stalled[i] = True
                out[i] = old[i]
                self.place(i, *o)
        self._placed[cand] = out[cand]
        return out, stalled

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


def chipmunk(space, bodies: list) -> tuple:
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
