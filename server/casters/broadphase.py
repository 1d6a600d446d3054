"""The numpy caster's broad phases (``raycast.py``): which (ray, segment) pairs to test exactly
when brute force would be too big. Static segments are cut into pieces no longer than a cell
and registered in a uniform grid; robots are found near each ray's owner by a k-d tree and an
angular window, then by a ray-circle test.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial import cKDTree

from .rays import Rays, Segments

#: Chosen: grid cell bounds (m); the cell is a quarter of the longest ray within these.
GRID_CELL_MIN, GRID_CELL_MAX = 0.25, 2.0


def robot_pairs(
    rays: Rays,
    rp: np.ndarray,
    rad: np.ndarray,
    n_robots: int,
    n_static: int,
    csr: tuple[np.ndarray, np.ndarray],
) -> tuple[np.ndarray, np.ndarray]:
    """(ray, robot edge) candidates for many robots at poses ``rp`` with bounding radii ``rad``
    (robot edges follow the ``n_static`` static segments; ``csr``: each robot's first template
    edge and edge count).

    Robots near each ray's owner come from a k-d tree; of the owner's rays only those whose
    heading falls in the angular window the target subtends (widened by how far the
    owner's sensors sit from its centre) are kept, found by binary search in the owner's
    rays sorted by heading. A ray-circle test and the target's edges follow.
    """
    tau = 2.0 * math.pi
    owned = rays.slot >= 0
    oslot = np.where(owned, rays.slot, 0)
    off = np.where(owned, np.hypot(rays.ox - rp[oslot, 0], rays.oy - rp[oslot, 1]), 0.0)
    r_off = float(off.max(initial=0.0))
    reach = float(rays.length.max(initial=0.0)) + float(rad.max(initial=0.0)) + r_off
    pairs = cKDTree(rp[:, :2]).query_pairs(r=reach, output_type="ndarray")
    owners = np.concatenate([pairs[:, 0], pairs[:, 1]])
    targets = np.concatenate([pairs[:, 1], pairs[:, 0]])
    # owned rays sorted by (owner, heading relative to the owner's heading in [0, 2pi))
    idx = np.nonzero(owned)[0]
    rel = np.remainder(rays.angle[idx] - rp[rays.slot[idx], 2], tau)
    key = rays.slot[idx] * 8.0 + rel
    srt = np.argsort(key)
    key, idx = key[srt], idx[srt]
    vx, vy = rp[targets, 0] - rp[owners, 0], rp[targets, 1] - rp[owners, 1]
    d = np.hypot(vx, vy)
    ratio = (rad[targets] + r_off) / np.maximum(d, 1e-9)
    hw = np.where(ratio >= 1.0, math.pi, np.arcsin(np.minimum(ratio, 1.0)))
    centre = np.remainder(np.arctan2(vy, vx) - rp[owners, 2], tau)
    lo_a, hi_a = centre - hw, centre + hw
    full = hw >= math.pi
    # windows as up to two intervals inside [0, 2pi)
    w_lo = [np.where(full, 0.0, np.maximum(lo_a, 0.0))]
    w_hi = [np.where(full, tau, np.minimum(hi_a, tau))]
    w_pair = [np.arange(len(owners))]
    wrap_lo = ~full & (lo_a < 0)
    wrap_hi = ~full & (hi_a > tau)
    w_lo += [lo_a[wrap_lo] + tau, np.zeros(int(wrap_hi.sum()))]
    w_hi += [np.full(int(wrap_lo.sum()), tau), hi_a[wrap_hi] - tau]
    w_pair += [np.nonzero(wrap_lo)[0], np.nonzero(wrap_hi)[0]]
    wl, wh, wp = np.concatenate(w_lo), np.concatenate(w_hi), np.concatenate(w_pair)
    base = owners[wp] * 8.0
    a = np.searchsorted(key, base + wl, side="left")
    b = np.searchsorted(key, base + wh, side="right")
    cnt = b - a
    ray_idx = idx[np.repeat(a, cnt) + ranges(cnt)]
    tgt = np.repeat(targets[wp], cnt)
    # rays of static sensors (slot -1) may hit any robot
    free = np.nonzero(~owned)[0]
    if len(free):
        ray_idx = np.concatenate([ray_idx, np.repeat(free, n_robots)])
        tgt = np.concatenate([tgt, np.tile(np.arange(n_robots), len(free))])
    dx, dy = np.cos(rays.angle[ray_idx]), np.sin(rays.angle[ray_idx])
    wx, wy = rp[tgt, 0] - rays.ox[ray_idx], rp[tgt, 1] - rays.oy[ray_idx]
    along = wx * dx + wy * dy
    perp2 = wx * wx + wy * wy - along * along
    r = rad[tgt]
    near = (perp2 <= r * r) & (along >= -r) & (along <= rays.length[ray_idx] + r)
    ray_idx, tgt = ray_idx[near], tgt[near]
    start, count = csr
    c = count[tgt]
    edge = n_static + np.repeat(start[tgt], c) + ranges(c)
    return np.repeat(ray_idx, c), edge


def static_grid_pairs(
    rays: Rays, static: Segments, grids: dict[float, tuple]
) -> tuple[np.ndarray, np.ndarray]:
    """(ray, static segment) candidates from a grid of short static pieces (``grids`` keeps
    each cell size's grid between calls)."""
    cell = float(np.clip(rays.length.max(initial=1.0) / 4.0, GRID_CELL_MIN, GRID_CELL_MAX))
    if cell not in grids:
        pieces, parent = split_long(static, cell)
        pe = pieces.edges
        mx, my = (pe[:, 0] + pe[:, 2]) / 2, (pe[:, 1] + pe[:, 3]) / 2
        pr = np.hypot(pe[:, 2] - pe[:, 0], pe[:, 3] - pe[:, 1]) / 2
        origin = (float((mx - pr).min()) - cell, float((my - pr).min()) - cell)
        grow = pr + cell / 4.0
        i0 = np.floor((mx - grow - origin[0]) / cell).astype(np.int64)
        i1 = np.floor((mx + grow - origin[0]) / cell).astype(np.int64)
        j0 = np.floor((my - grow - origin[1]) / cell).astype(np.int64)
        j1 = np.floor((my + grow - origin[1]) / cell).astype(np.int64)
        ni, nj = i1 - i0 + 1, j1 - j0 + 1
        n = ni * nj
        obj = np.repeat(np.arange(len(mx)), n)
        k = ranges(n)
        ci, cj = i0[obj] + k % ni[obj], j0[obj] + k // ni[obj]
        width = int(ci.max()) + 3
        key = cj * width + ci
        srt = np.argsort(key, kind="stable")
        grids[cell] = (origin, width, key[srt], parent[obj[srt]])
    origin, width, okey, oseg = grids[cell]
    sample = cell / 2.0
    # beyond the farthest corner of the static geometry a ray meets nothing static
    e = static.edges
    lo, hi = e.reshape(-1, 2).min(axis=0), e.reshape(-1, 2).max(axis=0)
    far = np.max(
        [np.hypot(cx - rays.ox, cy - rays.oy) for cx in (lo[0], hi[0]) for cy in (lo[1], hi[1])],
        axis=0,
    )
    length = np.minimum(rays.length, far)
    nsamp = np.maximum(1, np.ceil(length / sample).astype(np.int64)) + 1
    ray_of = np.repeat(np.arange(len(rays.ox)), nsamp)
    tt = np.minimum(ranges(nsamp) * sample, length[ray_of])
    ci = np.floor((rays.ox[ray_of] + np.cos(rays.angle[ray_of]) * tt - origin[0]) / cell).astype(
        np.int64
    )
    cj = np.floor((rays.oy[ray_of] + np.sin(rays.angle[ray_of]) * tt - origin[1]) / cell).astype(
        np.int64
    )
    inside = (ci >= 0) & (ci < width) & (cj >= 0)
    rkey = np.where(inside, cj * width + ci, -1)
    # one entry per (ray, cell): a straight ray never comes back to a cell it left
    new = np.ones(len(rkey), dtype=bool)
    new[1:] = (rkey[1:] != rkey[:-1]) | (ray_of[1:] != ray_of[:-1])
    new &= rkey >= 0
    rr, rk = ray_of[new], rkey[new]
    lo = np.searchsorted(okey, rk, side="left")
    hi = np.searchsorted(okey, rk, side="right")
    cnt = hi - lo
    pos = np.repeat(lo, cnt) + ranges(cnt)
    return np.repeat(rr, cnt), oseg[pos]


def robot_edge_csr(slots: np.ndarray, n_robots: int) -> tuple[np.ndarray, np.ndarray]:
    """First template edge and edge count of every robot (templates sorted by slot)."""
    if np.any(np.diff(slots) < 0):
        raise ValueError("robot edge templates must be sorted by slot")
    count = np.bincount(slots, minlength=n_robots)
    return (np.cumsum(count) - count, count)


def split_long(seg: Segments, max_len: float) -> tuple[Segments, np.ndarray]:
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


def ranges(counts: np.ndarray) -> np.ndarray:
    """Concatenated aranges: [0..c0-1, 0..c1-1, ...]."""
    counts = np.asarray(counts, dtype=np.int64)
    total = int(counts.sum())
    if total == 0:
        return np.zeros(0, dtype=np.int64)
    return np.arange(total) - np.repeat(np.cumsum(counts) - counts, counts)
