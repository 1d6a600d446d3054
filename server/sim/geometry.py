"""Plane geometry shared by collisions, ray casting and drawing: poses, polygons, bitmaps.

A pose is ``(x, y, a)`` (metres, radians); ``compose(p, q)`` is Stage's ``Pose::operator+``
(q expressed in p's frame). Polygons are ``(K, 2)`` float arrays. Floorplan bitmaps are traced
to the boundary between dark and light pixels, exactly along pixel edges, so the segments that
block a robot are the same segments a ray hits.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from ..casters import trig

#: A pixel is an obstacle when its grey level is below this (0 = black, 255 = white). Chosen:
#: Stage's bitmap loader treats dark pixels as occupied; mid-grey is the natural cut.
BITMAP_DARK_THRESHOLD = 128


def normalize_angle(a: float | np.ndarray) -> float | np.ndarray:
    """Wrap to (-pi, pi], like Player's ``normalize`` (the C library's trig: ``trig.py``)."""
    if isinstance(a, np.ndarray):
        return trig.wrap(a)
    return math.atan2(math.sin(a), math.cos(a))


def compose(p: tuple[float, float, float], q: tuple[float, float, float]) -> tuple:
    """Pose q given in the frame of pose p, expressed in p's parent frame."""
    c, s = math.cos(p[2]), math.sin(p[2])
    return (p[0] + q[0] * c - q[1] * s, p[1] + q[0] * s + q[1] * c, p[2] + q[2])


def transform_points(pts: np.ndarray, pose: tuple[float, float, float]) -> np.ndarray:
    """Points (K, 2) in a frame at ``pose`` -> the parent frame."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    out = np.empty_like(pts, dtype=float)
    out[:, 0] = pose[0] + pts[:, 0] * c - pts[:, 1] * s
    out[:, 1] = pose[1] + pts[:, 0] * s + pts[:, 1] * c
    return out


def transform_edges(edges: np.ndarray, pose: tuple[float, float, float]) -> np.ndarray:
    """Segments (K, 4) ``x0 y0 x1 y1`` in a frame at ``pose`` -> the parent frame."""
    return np.hstack([transform_points(edges[:, :2], pose), transform_points(edges[:, 2:], pose)])


def polygon_edges(poly: np.ndarray) -> np.ndarray:
    """The closed polygon's edges as an (K, 4) array of ``x0 y0 x1 y1``."""
    return np.hstack([poly, np.roll(poly, -1, axis=0)])


def polygon_area(poly: np.ndarray) -> float:
    """Signed area (positive when counter-clockwise)."""
    x, y = poly[:, 0], poly[:, 1]
    # a sum, not np.dot: BLAS's dot adds in an order of its own, chosen by the CPU
    return 0.5 * float(np.sum(x * np.roll(y, -1)) - np.sum(y * np.roll(x, -1)))


def is_convex(poly: np.ndarray) -> bool:
    d = np.roll(poly, -1, axis=0) - poly
    cross = d[:, 0] * np.roll(d[:, 1], -1) - d[:, 1] * np.roll(d[:, 0], -1)
    cross = cross[np.abs(cross) > 1e-12]
    return bool(np.all(cross > 0) or np.all(cross < 0))


def points_in_polygon(pts: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Even-odd test for many points (N, 2) against one polygon; returns a bool array."""
    x, y = pts[:, 0:1], pts[:, 1:2]
    x0, y0 = poly[:, 0], poly[:, 1]
    x1, y1 = np.roll(x0, -1), np.roll(y0, -1)
    crosses = (y0 > y) != (y1 > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        xint = x0 + (y - y0) * (x1 - x0) / (y1 - y0)
    return np.count_nonzero(crosses & (x < xint), axis=1) % 2 == 1


def rect(cx: float, cy: float, w: float, h: float) -> np.ndarray:
    """Axis-aligned rectangle centred on (cx, cy), counter-clockwise."""
    return np.array(
        [
            [cx - w / 2, cy - h / 2],
            [cx + w / 2, cy - h / 2],
            [cx + w / 2, cy + h / 2],
            [cx - w / 2, cy + h / 2],
        ]
    )


# ------------------------------------------------------------------------------------------
# Bitmaps
# ------------------------------------------------------------------------------------------
class BitmapError(Exception):
    pass


def load_bitmap_mask(path: str) -> np.ndarray:
    """Occupancy mask of an image file (True = obstacle), row 0 at the bottom (+y up)."""
    img = cv2.imread(path, cv2.IMREAD_UNCHANGED)
    if img is None:
        raise BitmapError(f"cannot read bitmap {path} (expected an image file OpenCV can read)")
    if img.ndim == 3:
        if img.shape[2] == 4:
            alpha = img[:, :, 3]
            grey = cv2.cvtColor(img[:, :, :3], cv2.COLOR_BGR2GRAY)
            grey = np.where(alpha < 128, 255, grey)  # transparent pixels are free space
        else:
            grey = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
    else:
        grey = img
    if grey.dtype != np.uint8:
        grey = cv2.normalize(grey, None, 0, 255, cv2.NORM_MINMAX).astype(np.uint8)
    return np.flipud(grey < BITMAP_DARK_THRESHOLD)


def _runs(change: np.ndarray) -> list[tuple[int, int, int]]:
    """For each row of a bool array, maximal runs of True as (row, start, end_exclusive)."""
    out = []
    padded = np.zeros((change.shape[0], change.shape[1] + 2), dtype=np.int8)
    padded[:, 1:-1] = change
    d = np.diff(padded, axis=1)
    rows_s, cols_s = np.nonzero(d == 1)
    _, cols_e = np.nonzero(d == -1)  # row-major order pairs each start with its end
    for r, s, e in zip(rows_s, cols_s, cols_e, strict=True):
        out.append((int(r), int(s), int(e)))
    return out


def trace_mask_edges(mask: np.ndarray) -> np.ndarray:
    """Boundary segments (M, 4) between obstacle and free pixels, in pixel units.

    Pixel (col c, row r) covers [c, c+1] x [r, r+1]. Collinear unit edges are merged into
    maximal runs, so a straight wall of any length is one segment.
    """
    h, w = mask.shape
    m = np.zeros((h + 2, w + 2), dtype=bool)
    m[1:-1, 1:-1] = mask
    segs: list[tuple[float, float, float, float]] = []
    # horizontal edges at y = r (between padded rows r and r+1, i.e. pixel rows r-1 and r)
    hchange = m[1:, 1:-1] != m[:-1, 1:-1]  # (h+1, w)
    for r, s, e in _runs(hchange):
        segs.append((s, r, e, r))
    vchange = (m[1:-1, 1:] != m[1:-1, :-1]).T  # (w+1, h)
    for c, s, e in _runs(vchange):
        segs.append((c, s, c, e))
    return np.array(segs, dtype=float).reshape(-1, 4)


def mask_bbox(mask: np.ndarray) -> tuple[float, float, float, float] | None:
    """Pixel-unit bounding box (x0, y0, x1, y1) of the obstacle pixels, or None if none."""
    rows = np.nonzero(mask.any(axis=1))[0]
    cols = np.nonzero(mask.any(axis=0))[0]
    if rows.size == 0:
        return None
    return float(cols[0]), float(rows[0]), float(cols[-1] + 1), float(rows[-1] + 1)


def convex_parts(poly: np.ndarray) -> list[np.ndarray]:
    """Split a simple polygon into convex pieces (pymunk's Poly is convex)."""
    if len(poly) < 3:
        return []
    if is_convex(poly):
        return [poly]
    import pymunk.autogeometry as ag

    pts = [tuple(p) for p in poly]
    if polygon_area(poly) < 0:
        pts = pts[::-1]
    pts.append(pts[0])
    parts = ag.convex_decomposition(pts, 1e-6)
    return [np.array([tuple(v) for v in part[:-1]]) for part in parts if len(part) >= 4]
