"""Antigens from given IR and sonar readings; the blob side; Weblobs on synthetic images."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from zenstage.client import weblobs
from zenstage.client.stl import antigens, params
from zenstage.client.stl.sensing import (
    BLOB_CENTRE,
    BLOB_LEFT,
    BLOB_RIGHT,
    LEVEL_COLLISION,
    LEVEL_NONE,
    LEVEL_OBSTACLE,
    SIDE_LEFT,
    SIDE_REAR,
    SIDE_RIGHT,
    blob_side,
)

P = params.load()
#: The paper's sonar thresholds tau1 = 0.15 m, tau2 = 0.04 m (the defaults hold the calibrated
#: ones; the grouping and priorities below do not depend on which).
EP, PI = P.epuck, dataclasses.replace(P.pioneer, obstacle_m=0.15, collision_m=0.04)


def ir(index: int, value: float) -> list[float]:
    """Background IR of 60-120 (nothing near) with one reading set."""
    v = [60.0, 75.0, 90.0, 120.0, 100.0, 80.0, 70.0, 65.0]
    v[index] = value
    return v


def sonar(index: int, metres: float) -> list[float]:
    r = [5.0] * 16
    r[index] = metres
    return r


def code(prox, seen: bool = False) -> int:
    return antigens.antigen(prox, seen)


@pytest.mark.parametrize(
    ("index", "value", "expected"),
    [
        (0, 300.0, antigens.OBSTACLE_RIGHT),  # ps0, front right, above tau1 = 250
        (2, 251.0, antigens.OBSTACLE_RIGHT),
        (3, 900.0, antigens.OBSTACLE_REAR),
        (4, 2400.5, antigens.COLLISION_REAR),  # above tau2 = 2400
        (5, 2600.0, antigens.COLLISION_LEFT),
        (7, 400.0, antigens.OBSTACLE_LEFT),
        (1, 4095.0, antigens.COLLISION_RIGHT),
        (6, 250.0, antigens.TARGET_UNSEEN),  # not above tau1: no obstacle
    ],
)
def test_epuck_ir_antigens(index: int, value: float, expected: int):
    prox = antigens.ir_proximity(ir(index, value), EP.obstacle_ir, EP.collision_ir)
    assert code(prox) == expected
    if expected != antigens.TARGET_UNSEEN:
        assert prox.nearness == value


def test_epuck_no_obstacle_gives_target_antigens():
    prox = antigens.ir_proximity(ir(3, 120.0), EP.obstacle_ir, EP.collision_ir)
    assert prox.level == LEVEL_NONE
    assert code(prox, seen=False) == antigens.TARGET_UNSEEN
    assert code(prox, seen=True) == antigens.TARGET_SEEN


@pytest.mark.parametrize(
    ("index", "metres", "expected"),
    [
        (0, 0.10, antigens.OBSTACLE_LEFT),  # 0-3 left
        (3, 0.149, antigens.OBSTACLE_LEFT),
        (4, 0.12, antigens.OBSTACLE_RIGHT),  # 4-9 right
        (9, 0.039, antigens.COLLISION_RIGHT),  # below tau2 = 0.04
        (10, 0.10, antigens.OBSTACLE_REAR),  # 10-13 rear
        (13, 0.02, antigens.COLLISION_REAR),
        (14, 0.14, antigens.OBSTACLE_LEFT),  # 14-15 left
        (15, 0.01, antigens.COLLISION_LEFT),
        (7, 0.15, antigens.TARGET_UNSEEN),  # not below tau1
    ],
)
def test_pioneer_sonar_antigens(index: int, metres: float, expected: int):
    prox = antigens.sonar_proximity(sonar(index, metres), PI.obstacle_m, PI.collision_m)
    assert code(prox) == expected


def test_side_tables_are_the_papers():
    assert antigens.EPUCK_IR_SIDES == (SIDE_RIGHT,) * 3 + (SIDE_REAR,) * 2 + (SIDE_LEFT,) * 3
    sides = antigens.PIONEER_SONAR_SIDES
    assert [i for i, s in enumerate(sides) if s == SIDE_RIGHT] == list(range(4, 10))
    assert [i for i, s in enumerate(sides) if s == SIDE_REAR] == list(range(10, 14))
    assert [i for i, s in enumerate(sides) if s == SIDE_LEFT] == [0, 1, 2, 3, 14, 15]


def test_priority_collision_over_obstacle_over_target():
    # several sonars near: the minimum decides the side and the level
    r = sonar(5, 0.10)
    r[12] = 0.03
    prox = antigens.sonar_proximity(r, PI.obstacle_m, PI.collision_m)
    assert (prox.side, prox.level) == (SIDE_REAR, LEVEL_COLLISION)
    assert code(prox, seen=True) == antigens.COLLISION_REAR
    prox = antigens.sonar_proximity(sonar(5, 0.10), PI.obstacle_m, PI.collision_m)
    assert prox.level == LEVEL_OBSTACLE and code(prox, seen=True) == antigens.OBSTACLE_RIGHT


def test_wrong_reading_counts():
    with pytest.raises(ValueError, match="expected 8 IR values"):
        antigens.ir_proximity([1.0] * 7, 250, 2400)
    with pytest.raises(ValueError, match="expected 16 sonar ranges"):
        antigens.sonar_proximity([1.0] * 8, 0.15, 0.04)


def test_blob_side_thirds():
    # an 80-pixel image: thirds at 26.67 and 53.33
    assert blob_side(0, 80, 1 / 3) == BLOB_LEFT
    assert blob_side(26, 80, 1 / 3) == BLOB_LEFT
    assert blob_side(27, 80, 1 / 3) == BLOB_CENTRE
    assert blob_side(53, 80, 1 / 3) == BLOB_CENTRE
    assert blob_side(54, 80, 1 / 3) == BLOB_RIGHT
    assert blob_side(79, 80, 1 / 3) == BLOB_RIGHT


def _image(w: int = 52, h: int = 39) -> np.ndarray:
    img = np.full((h, w, 3), 204, dtype=np.uint8)  # gray80 floor
    img[: h // 2] = 255  # white sky
    img[h // 2 : h // 2 + 4] = 77  # gray30 wall
    return img


THRESH = {
    "hue_min": P.weblobs.hue_min,
    "hue_max": P.weblobs.hue_max,
    "saturation_min": P.weblobs.saturation_min,
    "value_min": P.weblobs.value_min,
    "min_area_px": P.weblobs.min_area_px,
}


def test_weblobs_finds_the_largest_blue_blob():
    img = _image()
    img[10:20, 2:8] = (0, 0, 255)  # 60 px, left
    img[12:16, 30:33] = (0, 0, 255)  # 12 px, centre
    img[5:30, 44:46] = (255, 0, 0)  # red: not the target colour
    blobs = weblobs.find_blobs(img, **THRESH)
    assert [b.area for b in blobs] == [60, 12]
    best = blobs[0]
    assert (best.left, best.top, best.width, best.height) == (2, 10, 6, 10)
    assert best.x == pytest.approx(4.5) and best.y == pytest.approx(14.5)
    assert blob_side(best.x, 52, P.target.centre_band) == BLOB_LEFT
    assert blob_side(blobs[1].x, 52, P.target.centre_band) == BLOB_CENTRE


def test_weblobs_right_side_and_small_blobs_ignored():
    img = _image()
    img[20:22, 45] = (0, 0, 255)  # 2 px: below min_area_px = 3
    assert weblobs.largest_blob(img, **THRESH) is None
    img[18:25, 40:50] = (10, 20, 200)  # dark-ish blue, 70 px
    best = weblobs.largest_blob(img, **THRESH)
    assert best is not None and best.area == 70
    assert blob_side(best.x, 52, P.target.centre_band) == BLOB_RIGHT


def test_weblobs_empty_and_blank_images():
    assert weblobs.find_blobs(np.zeros((0, 0, 3), np.uint8), **THRESH) == []
    assert weblobs.find_blobs(_image(), **THRESH) == []
