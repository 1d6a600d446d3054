"""Pictures of a world (``server/render.py``): models are drawn in their own colours."""

from __future__ import annotations

import numpy as np
from conftest import WORLDS
from zenstage.server import render
from zenstage.server.sim import world as world_mod


def test_door_markers_are_drawn_blue(tmp_path):
    """S1's blue door markers (1 cm thick panels) came out almost black, RGB (1, 1, 22): a
    black outline was all there was of them. Each marker's pixels in the PNG are blue."""
    import cv2

    w = world_mod.load(str(WORLDS / "s1.world"))
    fig, ax = render.figure_for(w.bounds())
    render.draw_world(ax, w)
    out = tmp_path / "s1.png"
    fig.savefig(out, dpi=fig.dpi)  # the canvas's own size, so ax.transData maps into the PNG
    img = cv2.imread(str(out))[..., ::-1].astype(int)  # RGB
    h = img.shape[0]
    markers = [m for m in w.models if m.entity.declared == "marker"]
    assert len(markers) >= 3
    for m in markers:
        assert m.color[:3] == (0.0, 0.0, 1.0)  # "blue" from the X11 table
        pose, _ = w.frame(m)
        x, y = ax.transData.transform(pose[:2])
        r, c = int(round(h - y)), int(round(x))
        patch = img[r - 2 : r + 3, c - 2 : c + 3].reshape(-1, 3)
        best = patch[np.argmax(patch[:, 2] - patch[:, :2].max(axis=1))]
        assert best[2] >= 150 and best[2] - best[:2].max() >= 100, (m.name, best.tolist())
    import matplotlib.pyplot as plt

    plt.close(fig)
