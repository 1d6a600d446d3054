"""The camera painter compiled: the reference's image (``raycast.RayCaster.paint``), hit by hit.

``CompiledCaster.paint`` calls it. The same arithmetic in the same order (``rays.CameraView``;
the depth's cosine comes in precomputed by numpy), so the images are the same bytes: a hit
paints the rows of its span that no nearer hit of the same column has painted.
"""

from __future__ import annotations

import math

import numpy as np

from .jit import njit


@njit(cache=True)
def paint(img, ri, si, t, cos_off, z, zmin, zmax, rgb, column, h, fv, tilt, range_min):  # noqa: PLR0913
    """Paint hits (sorted by column, then distance) into ``img`` (H x W x 3, uint8) in place."""
    painted = np.zeros(h, dtype=np.bool_)
    col = -1
    half = h / 2.0
    for k in range(ri.shape[0]):
        if not t[k] >= range_min:
            continue
        r = ri[k]
        if r != col:
            col = r
            painted[:] = False
        depth = max(t[k] * cos_off[r], 1e-6)
        s = si[k]
        zc = z[r]
        top = half - fv * ((zmax[s] - zc) / depth - tilt)
        bot = half - fv * ((zmin[s] - zc) / depth - tilt)
        lo = max(int(math.ceil(top - 0.5)), 0)
        hi = min(int(math.floor(bot - 0.5)), h - 1)
        c = int(column[r])
        for row in range(lo, hi + 1):
            if not painted[row]:
                painted[row] = True
                img[row, c, 0] = rgb[s, 0]
                img[row, c, 1] = rgb[s, 1]
                img[row, c, 2] = rgb[s, 2]
