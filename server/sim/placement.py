"""Seeded re-placement of models (zenstage's ``place_random`` extension, for world S3).

A top-level model with ``place_random [xmin ymin xmax ymax]`` gets a new pose at every
``World.reset(seed)``: uniform in that box with a uniform heading, at least the world's
``place_clearance`` (m) from every other placed model and from the fixed obstacles. A layout is
kept only if every goal zone can be reached by every placed robot (a flood fill of free space
inflated by the robot's radius), so paired trials always get a solvable layout.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from . import geometry

#: Chosen: attempts for one model's pose, and for a whole layout, before giving up.
MAX_POSE_TRIES = 2000
MAX_LAYOUT_TRIES = 200
#: Chosen: cell of the reachability grid (m). Fine enough for 1 m doors, cheap for a 14 m arena.
REACH_CELL = 0.05


class PlacementError(Exception):
    pass


@dataclass
class Placeable:
    """What the placer needs to know of one model."""

    index: int  # model index
    box: tuple[float, float, float, float]
    radius: float  # bounding radius of the model and its children about its pose (m)
    polygons: list[np.ndarray]  # body outline(s) in the model's frame (for the reach grid)
    is_robot: bool


def _segment_distance(p: np.ndarray, seg: np.ndarray) -> float:
    """Smallest distance from point p to segments (M, 4)."""
    if len(seg) == 0:
        return math.inf
    a, b = seg[:, :2], seg[:, 2:]
    ab = b - a
    den = np.maximum((ab * ab).sum(axis=1), 1e-18)
    t = np.clip(((p - a) * ab).sum(axis=1) / den, 0.0, 1.0)
    d = a + ab * t[:, None] - p
    return float(np.sqrt((d * d).sum(axis=1)).min())


def place(
    items: list[Placeable],
    fixed_edges: np.ndarray,
    goals: list[tuple[int | None, list[np.ndarray]]],
    clearance: float,
    rng: np.random.Generator,
) -> dict[int, tuple[float, float, float]]:
    """Poses (x, y, a) for every placeable model, from ``rng``.

    ``goals`` lists goal zones as (index of the placed model that carries it or None, polygons
    in that model's frame, or world polygons when None).
    """
    for _ in range(MAX_LAYOUT_TRIES):
        poses: dict[int, tuple[float, float, float]] = {}
        centres: list[tuple[np.ndarray, float]] = []
        ok = True
        for it in items:
            x0, y0, x1, y1 = it.box
            for _try in range(MAX_POSE_TRIES):
                p = np.array([rng.uniform(x0, x1), rng.uniform(y0, y1)])
                if _segment_distance(p, fixed_edges) < it.radius + clearance:
                    continue
                if any(np.hypot(*(p - c)) < it.radius + r + clearance for c, r in centres):
                    continue
                a = float(rng.uniform(-math.pi, math.pi))
                poses[it.index] = (float(p[0]), float(p[1]), a)
                centres.append((p, it.radius))
                break
            else:
                ok = False
                break
        if ok and _reachable(items, poses, fixed_edges, goals):
            return poses
    raise PlacementError(
        f"no layout with every goal reachable after {MAX_LAYOUT_TRIES} tries "
        "(enlarge the place_random boxes or lower place_clearance)"
    )


def _reachable(items, poses, fixed_edges, goals) -> bool:
    robots = [it for it in items if it.is_robot]
    if not robots or not goals:
        return True
    world_goals = []
    for carrier, polys in goals:
        if carrier is None:
            world_goals.extend(polys)
        else:
            world_goals.extend(geometry.transform_points(p, poses[carrier]) for p in polys)
    obstacles = [
        geometry.transform_points(poly, poses[it.index])
        for it in items
        if not it.is_robot
        for poly in it.polygons
    ]
    pts = [fixed_edges[:, :2], fixed_edges[:, 2:], *obstacles, *world_goals]
    pts += [np.array([poses[r.index][:2]]) for r in robots]
    allp = np.vstack([p for p in pts if len(p)])
    lo = allp.min(axis=0) - 1.0
    hi = allp.max(axis=0) + 1.0
    w, h = (np.ceil((hi - lo) / REACH_CELL).astype(int) + 1).tolist()
    occ = np.zeros((h, w), dtype=np.uint8)

    def px(q: np.ndarray) -> np.ndarray:
        return np.round((q - lo) / REACH_CELL).astype(np.int32)

    for x0, y0, x1, y1 in fixed_edges:
        cv2.line(occ, tuple(px(np.array([x0, y0]))), tuple(px(np.array([x1, y1]))), 1, 1)
    for poly in obstacles:
        cv2.fillPoly(occ, [px(poly)], 1)
    for r in robots:
        k = max(1, int(math.ceil(r.radius / REACH_CELL)))
        grown = cv2.dilate(
            occ, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * k + 1, 2 * k + 1))
        )
        free = (grown == 0).astype(np.uint8)
        sx, sy = px(np.array(poses[r.index][:2])).tolist()
        if not free[sy, sx]:
            return False
        n, labels = cv2.connectedComponents(free, connectivity=4)
        mine = labels == labels[sy, sx]
        for g in world_goals:
            gm = np.zeros_like(occ)
            cv2.fillPoly(gm, [px(g)], 1)
            if not np.any(mine & (gm == 1)):
                return False
    return True
