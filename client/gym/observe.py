"""What an agent of the Gym envs observes and how its action maps to speeds: the observation
space of one robot, the blobfinder summary, the action's scaling (both envs use them)."""

from __future__ import annotations

import math

import numpy as np
from gymnasium import spaces


def scale(u: float, lo: float, hi: float) -> float:
    """[-1, 1] -> [lo, hi], with 0 -> 0 when the bounds straddle 0 (stop means stop)."""
    if lo < 0.0 < hi:
        return float(u * (hi if u >= 0 else -lo))
    return float(lo + (u + 1.0) * 0.5 * (hi - lo))


def _reading_high(m) -> float:
    """The largest reading a ranger model gives: its raw-value table's top (with noise) for
    an IR sensor, else its longest range."""
    return max(
        float(np.max(s.lookup[:, 1]) * (1.0 + 3.0 * np.max(s.lookup[:, 2])) * 1.1)
        if s.lookup is not None
        else float(s.range_max)
        for s in m.sensors
    )


def observation_space(w, rangers: list) -> spaces.Dict:
    """One robot's observation space in world ``w``: ``ranger<k>`` for each of ``rangers``
    (its ranger models, in device order), ``blob``, ``pose`` (within the world's bounds, a
    metre to spare) and ``stall``."""
    x0, y0, x1, y1 = w.bounds()
    d: dict[str, spaces.Space] = {}
    for k, m in enumerate(rangers):
        n = len(w.ranger_reading(m).ranges)
        d[f"ranger{k}"] = spaces.Box(0.0, _reading_high(m), (n,), dtype=np.float32)
    d["blob"] = spaces.Box(
        np.array([0.0, -1.0, 0.0], np.float32), np.array([1.0, 1.0, 1.0], np.float32)
    )
    d["pose"] = spaces.Box(
        np.array([x0 - 1, y0 - 1, -math.pi], np.float32),
        np.array([x1 + 1, y1 + 1, math.pi], np.float32),
    )
    d["stall"] = spaces.Discrete(2)
    return spaces.Dict(d)


def blob_summary(blobs, width: int, height: int) -> np.ndarray:
    """(seen, the largest blob's x in [-1, 1], its area over the image's) of a blob list."""
    if not blobs:
        return np.zeros(3, np.float32)
    best = max(blobs, key=lambda b: b.area)
    w, h = max(width, 1), max(height, 1)
    return np.array(
        [1.0, np.clip(2.0 * best.x / w - 1.0, -1, 1), min(best.area / (w * h), 1.0)], np.float32
    )
