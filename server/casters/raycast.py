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

import numpy as np

from .broadphase import robot_edge_csr, robot_pairs, static_grid_pairs
from .rays import (  # noqa: F401  (re-exported: the sensors' one import)
    ANY_HEIGHT,
    BLOB,
    BODY,
    CAMERA,
    RANGER,
    RAY_KINDS,
    Hits,
    Rays,
    Segments,
    one_robot,
    place_rays,
    ray_fan,
)

#: Chosen: above this many ray-segment pairs per call the grid replaces brute force.
BRUTE_FORCE_MAX_PAIRS = 250_000
_EPS = 1e-12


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
            return
        if self.current is self.static:  # first call: static rows, then the robots' rows
            self.current = Segments.concat([self.static, t])
        p = self._poses[t.slot]
        c, s = np.cos(p[:, 2]), np.sin(p[:, 2])
        e = t.edges
        moved = self.current.edges[len(self.static.edges) :]
        moved[:, 0] = p[:, 0] + e[:, 0] * c - e[:, 1] * s
        moved[:, 1] = p[:, 1] + e[:, 0] * s + e[:, 1] * c
        moved[:, 2] = p[:, 0] + e[:, 2] * c - e[:, 3] * s
        moved[:, 3] = p[:, 1] + e[:, 2] * s + e[:, 3] * c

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
        if ANY_HEIGHT[rays.kind]:
            return vis & ~own
        z = rays.z[ri]
        return vis & ~own & (seg.zmin[si] <= z) & (seg.zmax[si] >= z)

    def _brute_matrix(self, rays: Rays, lo: int, hi: int) -> tuple[np.ndarray, np.ndarray]:
        """Distances (R, k) of every ray to the usable segments among lo..hi, and their indices.

        Segments no ray can see (wrong kind, wrong height when all rays share one height, the
        rays' own robot when all rays share one) are dropped before the matrix is formed.
        """
        seg = self.current
        cols = np.arange(lo, hi)
        keep = seg.visible[rays.kind, lo:hi].copy()
        z_const = ANY_HEIGHT[rays.kind] or bool(np.all(rays.z == rays.z[0]))
        if not ANY_HEIGHT[rays.kind] and z_const:
            keep &= (seg.zmin[lo:hi] <= rays.z[0]) & (seg.zmax[lo:hi] >= rays.z[0])
        sl = seg.slot[lo:hi]
        one_owner = bool(np.all(rays.slot == rays.slot[0]))
        if one_owner and rays.slot[0] >= 0:
            keep &= sl != rays.slot[0]
        if not keep.all():
            cols = cols[keep]
        mask = np.ones((1, len(cols)), dtype=bool)
        if not one_owner and np.any(sl >= 0):
            s2 = seg.slot[cols]
            mask = mask & ~((s2[None, :] >= 0) & (s2[None, :] == rays.slot[:, None]))
        if not z_const:
            z = rays.z[:, None]
            mask = mask & (seg.zmin[cols][None, :] <= z) & (seg.zmax[cols][None, :] >= z)
        t = self._masked_matrix(rays.ox, rays.oy, rays.angle, rays.length, (cols, mask, None))
        return cols, t

    def _pair_distances(self, rays: Rays, ri: np.ndarray, si: np.ndarray):
        """Exact distances for candidate (ray, segment) pairs; only valid hits are kept."""
        seg = self.current
        if len(ri) == 0:
            return ri, si, np.zeros(0)
        keep = self._pair_mask(rays, ri, si, seg)
        ri, si = ri[keep], si[keep]
        dx, dy = np.cos(rays.angle), np.sin(rays.angle)
        t = self._intersect(rays.ox[ri], rays.oy[ri], dx[ri], dy[ri], seg.edges[si])
        ok = t <= rays.length[ri]
        return ri[ok], si[ok], t[ok]

    def _sources(self, rays: Rays):
        """Hits from static segments and from robot bodies, each by the cheaper strategy.

        Yields ("matrix", segment indices (k,), (R, k) distances) or ("pairs", ri, si, t).
        """
        nr = len(rays.ox)
        ns = len(self.static.edges)
        ne = len(self.current.edges) - ns
        if ne and self.n_robots == 1 and bool(np.all(rays.slot == 0)):
            ne = 0  # a lone robot's sensors never see its own body
        static_brute = nr * ns <= BRUTE_FORCE_MAX_PAIRS
        robot_brute = nr * ne <= BRUTE_FORCE_MAX_PAIRS
        if static_brute and robot_brute:
            if ns + ne:
                yield ("matrix", *self._brute_matrix(rays, 0, ns + ne))
            return
        if ns:
            if static_brute:
                yield ("matrix", *self._brute_matrix(rays, 0, ns))
            else:
                yield ("pairs", *self._pair_distances(rays, *self._static_grid_pairs(rays)))
        if ne:
            if robot_brute:
                yield ("matrix", *self._brute_matrix(rays, ns, ns + ne))
            else:
                yield ("pairs", *self._pair_distances(rays, *self._robot_pairs(rays)))

    def static_mask(self, rays: Rays) -> np.ndarray:
        """Which segments each ray may hit, for a fixed set of rays: kind, height, owner.

        With it, :meth:`first_hits_masked` casts rays of several kinds in one matrix.
        """
        seg = self.current if len(self.current.edges) else self.static
        vis = seg.visible[rays.kind_array()]  # (R, S)
        own = (seg.slot[None, :] >= 0) & (seg.slot[None, :] == rays.slot[:, None])
        z = rays.z[:, None]
        anyz = np.asarray(ANY_HEIGHT)[rays.kind_array()][:, None]
        zok = anyz | ((seg.zmin[None, :] <= z) & (seg.zmax[None, :] >= z))
        return vis & ~own & zok

    def fused_plan(self, mask: np.ndarray) -> tuple:
        """Precompute what a fixed ray set needs: the columns its mask ever allows and, when
        those are all static, the segment side of the intersection products."""
        cols = np.nonzero(mask.any(axis=0))[0]
        static = bool(np.all(cols < len(self.static.edges)))
        terms = self._segment_terms(self.current.edges[cols]) if static else None
        return cols, mask[:, cols], terms

    @staticmethod
    def _segment_terms(e: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The segment side of the line intersection, for three small matrix products:
        den = c*ey - s*ex, tn = (x0*ey - y0*ex) - ox*ey + oy*ex, un = s*x0 - c*y0 - b
        (b = ox*s - oy*c); then t = tn/den and u = un/den. One BLAS call each beats
        broadcasting at these shapes (measured)."""
        x0, y0 = e[:, 0], e[:, 1]
        ex, ey = e[:, 2] - x0, e[:, 3] - y0
        return (
            np.vstack([ey, -ex]),
            np.vstack([x0 * ey - y0 * ex, -ey, ex]),
            np.vstack([x0, -y0, -np.ones_like(x0)]),
        )

    def _masked_matrix(self, ox, oy, ang, length, plan: tuple) -> np.ndarray:
        """(R, k) distances to the plan's k columns; inf where the mask or geometry says no."""
        cols, mask, terms = plan
        d_t, n_t, u_t = (
            terms if terms is not None else self._segment_terms(self.current.edges[cols])
        )
        c, s = np.cos(ang), np.sin(ang)
        den = np.column_stack([c, s]) @ d_t
        tn = np.column_stack([np.ones_like(c), ox, oy]) @ n_t
        un = np.column_stack([s, c, ox * s - oy * c]) @ u_t
        with np.errstate(divide="ignore", invalid="ignore"):
            t = tn / den
            u = un / den
        ok = mask & (t >= 0.0) & (t <= length[:, None]) & (u >= 0.0) & (u <= 1.0)
        return np.where(ok, t, np.inf)

    def first_hits_masked(self, ox, oy, ang, length, plan: tuple) -> Hits:
        """Nearest hit of each ray among the segments its mask allows (brute force, one
        matrix for rays of every kind)."""
        cols = plan[0]
        if len(cols) == 0:
            return Hits(length.copy(), np.full(len(ox), -1, dtype=np.int64))
        t = self._masked_matrix(ox, oy, ang, length, plan)
        j = np.argmin(t, axis=1)
        d = t[np.arange(len(j)), j]
        hit = d < np.inf
        return Hits(np.where(hit, d, length), np.where(hit, cols[j], -1))

    def all_hits_masked(self, ox, oy, ang, length, plan: tuple):
        """Every hit (ray, segment, distance) among the mask's segments, sorted by ray then
        distance (what cameras paint)."""
        cols = plan[0]
        if len(cols) == 0:
            z = np.zeros(0, dtype=np.int64)
            return z, z, np.zeros(0)
        t = self._masked_matrix(ox, oy, ang, length, plan)
        ri, sj = np.nonzero(t < np.inf)  # row-major: already grouped by ray
        d = t[ri, sj]
        order = np.lexsort((d, ri))
        return ri[order], cols[sj[order]], d[order]

    def first_hits(self, rays: Rays) -> Hits:
        """The nearest hit of every ray."""
        nr = len(rays.ox)
        dist = np.full(nr, np.inf)
        segi = np.full(nr, -1, dtype=np.int64)
        rows = np.arange(nr)
        for kind, *data in self._sources(rays):
            if kind == "matrix":
                cols, t = data
                if t.shape[1] == 0:
                    continue
                j = np.argmin(t, axis=1)
                d = t[rows, j]
                better = d < dist
                dist[better] = d[better]
                segi[better] = cols[j[better]]
            else:
                ri, si, t = data
                if len(t) == 0:
                    continue
                best = dist.copy()
                np.minimum.at(best, ri, t)
                win = (t == best[ri]) & (t < dist[ri])
                dist = best
                segi[ri[win]] = si[win]
        hit = segi >= 0
        return Hits(np.where(hit, dist, rays.length), segi)

    def all_hits(self, rays: Rays) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every hit (ray, segment, distance), sorted by ray then distance (for cameras)."""
        rs, ss, ts = [np.zeros(0, dtype=np.int64)], [np.zeros(0, dtype=np.int64)], [np.zeros(0)]
        for kind, *data in self._sources(rays):
            if kind == "matrix":
                cols, t = data
                ri, sj = np.nonzero(np.isfinite(t))
                rs.append(ri)
                ss.append(cols[sj])
                ts.append(t[ri, sj])
            else:
                rs.append(data[0])
                ss.append(data[1])
                ts.append(data[2])
        ri, si, t = np.concatenate(rs), np.concatenate(ss), np.concatenate(ts)
        order = np.lexsort((t, ri))
        return ri[order], si[order], t[order]

    # -- broad phases (broadphase.py) -------------------------------------------------------
    def _robot_pairs(self, rays: Rays) -> tuple[np.ndarray, np.ndarray]:
        """(ray, robot edge) candidates for many robots."""
        n_static = len(self.static.edges)
        csr = self._robot_edge_csr()
        return robot_pairs(rays, self._poses, self.robot_radius, self.n_robots, n_static, csr)

    def _static_grid_pairs(self, rays: Rays) -> tuple[np.ndarray, np.ndarray]:
        """(ray, static segment) candidates from a grid of short static pieces."""
        return static_grid_pairs(rays, self.static, self._static_grid)

    def _robot_edge_csr(self) -> tuple[np.ndarray, np.ndarray]:
        """First template edge and edge count of every robot (templates sorted by slot)."""
        if not hasattr(self, "_csr"):
            self._csr = robot_edge_csr(self.templates.slot, self.n_robots)
        return self._csr
