"""Batched numpy ray casting against the same edges the physics uses.

Every obstacle outline is a set of segments: static ones (walls, blocks, traced bitmaps) in
world coordinates, and robot bodies as edge templates in their robot's frame, moved each step.
Rangers, blobfinders and cameras cast all their rays of one step in one call.

Two strategies give the same answer: a brute-force (rays x segments) test when the product is
small, and a uniform grid when it is not (a thousand robots, a traced cave). In the grid every
"object" (a robot, or a piece of a static segment no longer than a cell) is registered in the
cells its bounding circle touches, grown by a quarter cell; rays are sampled every half cell,
so any object a ray crosses is registered in a cell one of its samples falls in. Candidates are
then tested exactly, with a ray-circle test first for robots.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Ray kinds: what a ray can see (Stage's ranger_match / blob_match; the camera sees any body).
RANGER, BLOB, CAMERA = 0, 1, 2
#: Chosen: above this many ray-segment pairs per call the grid replaces brute force.
BRUTE_FORCE_MAX_PAIRS = 250_000
#: Chosen: grid cell bounds (m); the cell is a quarter of the longest ray within these.
GRID_CELL_MIN, GRID_CELL_MAX = 0.25, 2.0
_EPS = 1e-12


@dataclass
class Segments:
    """Segments and who they belong to. ``slot`` is the robot slot (-1 for static)."""

    edges: np.ndarray  # (S, 4) x0 y0 x1 y1
    model: np.ndarray  # (S,) model index
    slot: np.ndarray  # (S,) robot slot or -1
    visible: np.ndarray  # (3, S) bool: seen by RANGER, BLOB, CAMERA rays
    ranger_return: np.ndarray  # (S,) intensity
    color: np.ndarray  # (S, 4) RGBA
    zmin: np.ndarray
    zmax: np.ndarray

    @staticmethod
    def empty() -> Segments:
        return Segments(
            np.zeros((0, 4)),
            np.zeros(0, dtype=np.int64),
            np.zeros(0, dtype=np.int64),
            np.zeros((3, 0), dtype=bool),
            np.zeros(0),
            np.zeros((0, 4)),
            np.zeros(0),
            np.zeros(0),
        )

    @staticmethod
    def concat(parts: list[Segments]) -> Segments:
        parts = [p for p in parts if len(p.edges)] or [Segments.empty()]
        return Segments(
            np.vstack([p.edges for p in parts]),
            np.concatenate([p.model for p in parts]),
            np.concatenate([p.slot for p in parts]),
            np.hstack([p.visible for p in parts]),
            np.concatenate([p.ranger_return for p in parts]),
            np.vstack([p.color for p in parts]),
            np.concatenate([p.zmin for p in parts]),
            np.concatenate([p.zmax for p in parts]),
        )

    def take(self, idx: np.ndarray) -> Segments:
        return Segments(
            self.edges[idx],
            self.model[idx],
            self.slot[idx],
            self.visible[:, idx],
            self.ranger_return[idx],
            self.color[idx],
            self.zmin[idx],
            self.zmax[idx],
        )


@dataclass
class Rays:
    """A batch of rays: origins, headings (rad), lengths (m), heights (m), owner slot, kind."""

    ox: np.ndarray
    oy: np.ndarray
    angle: np.ndarray
    length: np.ndarray
    z: np.ndarray
    slot: np.ndarray  # the robot carrying the sensor (-1 static): its own body is invisible
    kind: int


@dataclass
class Hits:
    """First hit per ray: distance (``length`` on a miss) and segment index (-1 on a miss)."""

    dist: np.ndarray
    seg: np.ndarray


def _split_long(seg: Segments, max_len: float) -> tuple[Segments, np.ndarray]:
    """Cut segments longer than ``max_len`` into collinear pieces; returns pieces and parents."""
    e = seg.edges
    length = np.hypot(e[:, 2] - e[:, 0], e[:, 3] - e[:, 1])
    n = np.maximum(1, np.ceil(length / max_len).astype(np.int64))
    parent = np.repeat(np.arange(len(e)), n)
    k = np.arange(len(parent)) - np.repeat(np.cumsum(n) - n, n)
    f0 = k / n[parent]
    f1 = (k + 1) / n[parent]
    a, d = e[parent, :2], e[parent, 2:] - e[parent, :2]
    pieces = np.hstack([a + d * f0[:, None], a + d * f1[:, None]])
    out = seg.take(parent)
    out.edges = pieces
    return out, parent


class RayCaster:
    """Casts rays against static segments plus robot bodies at their current poses."""

    def __init__(self, static: Segments, robot_templates: Segments, n_robots: int) -> None:
        self.static = static
        self.templates = robot_templates  # edges in each robot's frame, ``slot`` set
        self.n_robots = n_robots
        self.current = static
        self.robot_radius = np.zeros(n_robots)
        if len(robot_templates.edges):
            r = np.maximum(
                np.hypot(robot_templates.edges[:, 0], robot_templates.edges[:, 1]),
                np.hypot(robot_templates.edges[:, 2], robot_templates.edges[:, 3]),
            )
            np.maximum.at(self.robot_radius, robot_templates.slot, r)
        self._poses = np.zeros((n_robots, 3))
        self._static_grid: dict[float, tuple] = {}
        self._moved = True

    # -- scene ----------------------------------------------------------------------------
    def update(self, poses: np.ndarray) -> None:
        """Place the robot bodies at ``poses`` (N, 3)."""
        self._poses = np.asarray(poses, dtype=float)
        t = self.templates
        if len(t.edges) == 0:
            self.current = self.static
            return
        p = self._poses[t.slot]
        c, s = np.cos(p[:, 2]), np.sin(p[:, 2])
        e = t.edges
        moved = np.empty_like(e)
        moved[:, 0] = p[:, 0] + e[:, 0] * c - e[:, 1] * s
        moved[:, 1] = p[:, 1] + e[:, 0] * s + e[:, 1] * c
        moved[:, 2] = p[:, 0] + e[:, 2] * c - e[:, 3] * s
        moved[:, 3] = p[:, 1] + e[:, 2] * s + e[:, 3] * c
        dyn = Segments(moved, t.model, t.slot, t.visible, t.ranger_return, t.color, t.zmin, t.zmax)
        self.current = Segments.concat([self.static, dyn])
        self._n_static = len(self.static.edges)

    # -- exact tests ----------------------------------------------------------------------
    @staticmethod
    def _intersect(ox, oy, dx, dy, e) -> np.ndarray:
        """Distance along each ray (unit direction) to each paired segment; inf if none."""
        ex, ey = e[..., 2] - e[..., 0], e[..., 3] - e[..., 1]
        den = dx * ey - dy * ex
        wx, wy = e[..., 0] - ox, e[..., 1] - oy
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (wx * ey - wy * ex) / den
            u = (wx * dy - wy * dx) / den
        ok = (np.abs(den) > _EPS) & (t >= 0.0) & (u >= 0.0) & (u <= 1.0)
        return np.where(ok, t, np.inf)

    def _pair_mask(self, rays: Rays, ri: np.ndarray, si: np.ndarray, seg: Segments) -> np.ndarray:
        vis = seg.visible[rays.kind, si]
        own = (seg.slot[si] >= 0) & (seg.slot[si] == rays.slot[ri])
        if rays.kind == CAMERA:
            return vis & ~own
        z = rays.z[ri]
        return vis & ~own & (seg.zmin[si] <= z) & (seg.zmax[si] >= z)

    def _pairs(self, rays: Rays) -> tuple[np.ndarray, np.ndarray]:
        """Candidate (ray, segment) index pairs into ``self.current``."""
        nr, ns = len(rays.ox), len(self.current.edges)
        if nr * ns <= BRUTE_FORCE_MAX_PAIRS:
            ri = np.repeat(np.arange(nr), ns)
            si = np.tile(np.arange(ns), nr)
            return ri, si
        return self._grid_pairs(rays)

    def _distances(self, rays: Rays) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(ray index, segment index, distance) of every valid hit within the ray lengths."""
        seg = self.current
        ri, si = self._pairs(rays)
        if len(ri) == 0:
            return ri, si, np.zeros(0)
        keep = self._pair_mask(rays, ri, si, seg)
        ri, si = ri[keep], si[keep]
        dx, dy = np.cos(rays.angle), np.sin(rays.angle)
        t = self._intersect(rays.ox[ri], rays.oy[ri], dx[ri], dy[ri], seg.edges[si])
        ok = t <= rays.length[ri]
        return ri[ok], si[ok], t[ok]

    def first_hits(self, rays: Rays) -> Hits:
        """The nearest hit of every ray."""
        nr = len(rays.ox)
        dist = rays.length.astype(float).copy()
        segi = np.full(nr, -1, dtype=np.int64)
        ri, si, t = self._distances(rays)
        if len(t):
            order = np.lexsort((t, ri))
            ri, si, t = ri[order], si[order], t[order]
            first = np.ones(len(ri), dtype=bool)
            first[1:] = ri[1:] != ri[:-1]
            dist[ri[first]] = t[first]
            segi[ri[first]] = si[first]
        return Hits(dist, segi)

    def all_hits(self, rays: Rays) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every hit (ray, segment, distance), sorted by ray then distance (for cameras)."""
        ri, si, t = self._distances(rays)
        order = np.lexsort((t, ri))
        return ri[order], si[order], t[order]

    # -- grid broad phase -----------------------------------------------------------------
    def _cell_size(self, rays: Rays) -> float:
        return float(np.clip(rays.length.max(initial=1.0) / 4.0, GRID_CELL_MIN, GRID_CELL_MAX))

    @staticmethod
    def _register(cx, cy, r, cell, origin):
        """CSR map cell -> object ids for circles (cx, cy, r), each grown by a quarter cell."""
        grow = r + cell / 4.0
        i0 = np.floor((cx - grow - origin[0]) / cell).astype(np.int64)
        i1 = np.floor((cx + grow - origin[0]) / cell).astype(np.int64)
        j0 = np.floor((cy - grow - origin[1]) / cell).astype(np.int64)
        j1 = np.floor((cy + grow - origin[1]) / cell).astype(np.int64)
        ni, nj = i1 - i0 + 1, j1 - j0 + 1
        cnt = ni * nj
        obj = np.repeat(np.arange(len(cx)), cnt)
        k = np.arange(len(obj)) - np.repeat(np.cumsum(cnt) - cnt, cnt)
        ci = i0[obj] + k % ni[obj]
        cj = j0[obj] + k // ni[obj]
        return ci, cj, obj

    def _grid_pairs(self, rays: Rays) -> tuple[np.ndarray, np.ndarray]:
        cell = self._cell_size(rays)
        ns_static = len(self.static.edges)
        # static objects: pieces no longer than a cell (cached per cell size)
        if cell not in self._static_grid:
            pieces, parent = _split_long(self.static, cell)
            pe = pieces.edges
            mx, my = (pe[:, 0] + pe[:, 2]) / 2, (pe[:, 1] + pe[:, 3]) / 2
            pr = np.hypot(pe[:, 2] - pe[:, 0], pe[:, 3] - pe[:, 1]) / 2
            self._static_grid[cell] = (mx, my, pr, parent)
        mx, my, pr, parent = self._static_grid[cell]
        # robot objects: one circle per robot, their edges via CSR
        rp = self._poses
        n_obj_static = len(mx)
        cx = np.concatenate([mx, rp[:, 0]])
        cy = np.concatenate([my, rp[:, 1]])
        cr = np.concatenate([pr, self.robot_radius])
        sample = cell / 2.0
        nsamp = np.maximum(1, np.ceil(rays.length / sample).astype(np.int64)) + 1
        ray_of = np.repeat(np.arange(len(rays.ox)), nsamp)
        k = np.arange(len(ray_of)) - np.repeat(np.cumsum(nsamp) - nsamp, nsamp)
        tt = np.minimum(k * sample, rays.length[ray_of])
        px = rays.ox[ray_of] + np.cos(rays.angle[ray_of]) * tt
        py = rays.oy[ray_of] + np.sin(rays.angle[ray_of]) * tt
        origin = (min(px.min(), (cx - cr).min()) - cell, min(py.min(), (cy - cr).min()) - cell)
        ci, cj, obj = self._register(cx, cy, cr, cell, origin)
        width = int(max(ci.max(), np.floor((px.max() - origin[0]) / cell)) + 2)
        okey = cj * width + ci
        order = np.argsort(okey, kind="stable")
        okey, obj = okey[order], obj[order]
        rkey = np.floor((py - origin[1]) / cell).astype(np.int64) * width + np.floor(
            (px - origin[0]) / cell
        ).astype(np.int64)
        # one entry per (ray, cell)
        span = int(rkey.max()) + 1
        pair = np.unique(ray_of * span + rkey)
        rr, rk = pair // span, pair % span
        lo = np.searchsorted(okey, rk, side="left")
        hi = np.searchsorted(okey, rk, side="right")
        cnt = hi - lo
        ray_idx = np.repeat(rr, cnt)
        pos = np.repeat(lo - (np.cumsum(cnt) - cnt), cnt) + np.arange(cnt.sum())
        objs = obj[pos]
        # dedupe (ray, object)
        key = np.unique(ray_idx * (len(cx) + 1) + objs)
        ray_idx, objs = key // (len(cx) + 1), key % (len(cx) + 1)
        is_static = objs < n_obj_static
        out_r = [ray_idx[is_static]]
        out_s = [parent[objs[is_static]]]
        # robots: ray-circle test, then that robot's edges
        rr2, robj = ray_idx[~is_static], objs[~is_static] - n_obj_static
        if len(rr2) and len(self.templates.edges):
            dx, dy = np.cos(rays.angle[rr2]), np.sin(rays.angle[rr2])
            wx, wy = rp[robj, 0] - rays.ox[rr2], rp[robj, 1] - rays.oy[rr2]
            along = wx * dx + wy * dy
            perp2 = wx * wx + wy * wy - along * along
            rad = self.robot_radius[robj]
            near = (perp2 <= rad * rad) & (along >= -rad) & (along <= rays.length[rr2] + rad)
            rr2, robj = rr2[near], robj[near]
            start, count = self._robot_edge_csr()
            c = count[robj]
            out_r.append(np.repeat(rr2, c))
            off = np.repeat(start[robj] - (np.cumsum(c) - c), c) + np.arange(c.sum())
            out_s.append(ns_static + off)
        return np.concatenate(out_r), np.concatenate(out_s).astype(np.int64)

    def _robot_edge_csr(self) -> tuple[np.ndarray, np.ndarray]:
        """First template edge and edge count of every robot (templates sorted by slot)."""
        if not hasattr(self, "_csr"):
            slots = self.templates.slot
            count = np.bincount(slots, minlength=self.n_robots)
            start = np.cumsum(count) - count
            if np.any(np.diff(slots) < 0):
                raise ValueError("robot edge templates must be sorted by slot")
            self._csr = (start, count)
        return self._csr


def ray_fan(fov: float, samples: int) -> np.ndarray:
    """Stage's sample angles across a field of view: first at -fov/2, spaced fov/(n-1)."""
    if samples <= 1:
        return np.zeros(1)
    return -fov / 2.0 + np.arange(samples) * (fov / (samples - 1))


def place_rays(
    local: np.ndarray, slot: np.ndarray, poses: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Ray origins and headings (R, 3) given in their robot's frame -> world coordinates.

    Rows with ``slot`` -1 belong to sensors on static models and are already in world frame.
    """
    x, y, a = local[:, 0].copy(), local[:, 1].copy(), local[:, 2].copy()
    on = slot >= 0
    if np.any(on):
        p = poses[slot[on]]
        c, s = np.cos(p[:, 2]), np.sin(p[:, 2])
        lx, ly = local[on, 0], local[on, 1]
        x[on] = p[:, 0] + lx * c - ly * s
        y[on] = p[:, 1] + lx * s + ly * c
        a[on] = p[:, 2] + local[on, 2]
    return x, y, a
