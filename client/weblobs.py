"""Weblobs: blob finding on the e-puck's camera image (the paper's own software, redone in OpenCV).

The Webots API had no blob finder, so the paper wrote one; this is zenstage's: threshold the
RGB image in HSV for the target colour, label the connected components (8-connected), and
report each component of at least ``min_area_px`` pixels as a blob with its bounding box,
centroid and area. The thresholds are ``[weblobs]`` in the STL's defaults.toml.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

#: 8-connectivity: diagonal neighbours join a blob (as Player's CMVision does).
CONNECTIVITY = 8


@dataclass(frozen=True)
class ImageBlob:
    """One connected region of target-coloured pixels (pixel coordinates, x right, y down)."""

    x: float  # centroid column
    y: float  # centroid row
    area: int  # pixels
    left: int
    top: int
    width: int
    height: int


def mask(
    image: np.ndarray, hue_min: int, hue_max: int, saturation_min: int, value_min: int
) -> np.ndarray:
    """The uint8 mask (255 = target colour) of an (h, w, 3) RGB image."""
    hsv = cv2.cvtColor(np.ascontiguousarray(image, dtype=np.uint8), cv2.COLOR_RGB2HSV)
    lo = np.array([hue_min, saturation_min, value_min], dtype=np.uint8)
    hi = np.array([hue_max, 255, 255], dtype=np.uint8)
    return cv2.inRange(hsv, lo, hi)


def find_blobs(
    image: np.ndarray,
    hue_min: int,
    hue_max: int,
    saturation_min: int,
    value_min: int,
    min_area_px: int,
) -> list[ImageBlob]:
    """Every target-coloured blob of the image, largest first."""
    if image.size == 0:
        return []
    m = mask(image, hue_min, hue_max, saturation_min, value_min)
    if not m.any():
        return []
    count, _labels, stats, centroids = cv2.connectedComponentsWithStats(
        m, connectivity=CONNECTIVITY
    )
    blobs = [
        ImageBlob(
            float(centroids[k, 0]),
            float(centroids[k, 1]),
            int(stats[k, cv2.CC_STAT_AREA]),
            int(stats[k, cv2.CC_STAT_LEFT]),
            int(stats[k, cv2.CC_STAT_TOP]),
            int(stats[k, cv2.CC_STAT_WIDTH]),
            int(stats[k, cv2.CC_STAT_HEIGHT]),
        )
        for k in range(1, count)  # label 0 is the background
        if stats[k, cv2.CC_STAT_AREA] >= min_area_px
    ]
    blobs.sort(key=lambda b: (-b.area, b.x))
    return blobs


def largest_blob(image: np.ndarray, **thresholds: int) -> ImageBlob | None:
    """The largest blob (``find_blobs``'s keyword thresholds), or None if there is none."""
    blobs = find_blobs(image, **thresholds)
    return blobs[0] if blobs else None
