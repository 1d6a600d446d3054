"""The bundled robots and worlds: they load cleanly, the robots match their specs, S3 re-places."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from conftest import WORLDS
from zenstage.server.sim import world as world_mod
from zenstage.server.sim.models.blobfinder import BlobfinderModel
from zenstage.server.sim.models.camera import CameraModel
from zenstage.server.sim.models.ranger import RangerModel

BUNDLED = ["training", "s1", "s2", "s3"]


@pytest.mark.parametrize("name", BUNDLED)
def test_bundled_world_loads_without_warnings(name):
    w = world_mod.load(str(WORLDS / f"{name}.world"))
    assert [str(x) for x in w.wf.warnings] == []
    assert list(w.robots) == ["r0"]
    assert w.quit_time == 900 and w.interval_sim == pytest.approx(0.1)
    assert w.goals, "every bundled world has a goal zone"


def _device(w, cls):
    return [m for m in w.robots["r0"].descendants() if isinstance(m, cls)]


def test_pioneer_matches_the_paper_and_stage():
    w = world_mod.load(str(WORLDS / "s1.world"))
    r = w.robots["r0"]
    assert tuple(r.size) == pytest.approx((0.44, 0.38, 0.22))
    assert r.velocity_bounds[:2] == pytest.approx((-0.5, 0.5))
    assert r.velocity_bounds[6:] == pytest.approx((-math.pi / 2, math.pi / 2))
    (sonar,) = _device(w, RangerModel)
    assert len(sonar.sensors) == 16
    s0 = sonar.sensors[0]
    assert s0.pose[:2] == pytest.approx((0.069, 0.136)) and s0.pose[3] == pytest.approx(math.pi / 2)
    assert (s0.range_min, s0.range_max, s0.samples) == (0.0, 5.0, 3)
    assert s0.fov == pytest.approx(math.radians(15))
    (blob,) = _device(w, BlobfinderModel)
    assert (blob.width, blob.height, blob.range) == (80, 60, 12.0)
    assert blob.fov == pytest.approx(math.pi / 3)
    assert blob.channel_names == ["blue"]


def test_stage_pioneer_names_keep_stage_values(write_world):
    inc = WORLDS / "pioneer.inc"
    w = world_mod.load(
        write_world(
            f'include "{inc}"\n'
            'pioneer2dx( name "a" pose [0 0 0 0] )\n'
            'pioneer3dx( name "b" pose [3 0 0 0] )\n'
        )
    )
    a, b = w.robots["a"], w.robots["b"]
    assert tuple(a.size) == pytest.approx((0.44, 0.38, 0.22))
    assert tuple(a.origin[:2]) == pytest.approx((-0.04, 0.0))
    assert tuple(b.size[:2]) == pytest.approx((0.511, 0.4))
    sa = [m for m in a.descendants() if isinstance(m, RangerModel)][0]
    assert sa.sensors[0].pose[:2] == pytest.approx((0.075, 0.130))  # p2dx_sonar
    assert sa.sensors[0].fov == pytest.approx(math.radians(15))


def test_epuck_matches_webots():
    w = world_mod.load(str(WORLDS / "training.world"))
    r = w.robots["r0"]
    assert tuple(r.size[:2]) == pytest.approx((0.07, 0.07))
    g = r.wheels
    assert (g.radius, g.axle, g.step, g.speed_max) == pytest.approx((0.0205, 0.052, 0.00683, 1000))
    v, om = g.to_velocity(1000, 1000)
    assert v == pytest.approx(0.0205 * 6.83) and om == 0
    (ir,) = _device(w, RangerModel)
    assert len(ir.sensors) == 8
    # ps0 at (0.030, -0.010) heading -17.2 deg, ps5 at (0, 0.031) heading 90 deg (Webots proto)
    assert ir.sensors[0].pose[:2] == pytest.approx((0.030, -0.010), abs=1e-3)
    assert math.degrees(ir.sensors[0].pose[3]) % 360 == pytest.approx(360 - 17.2, abs=0.5)
    assert ir.sensors[0].lookup is not None and ir.sensors[0].lookup[0, 1] == 4095
    (cam,) = _device(w, CameraModel)
    assert (cam.width, cam.height) == (52, 39)
    assert cam.hfov == pytest.approx(0.84, abs=0.01)


def _layout(w):
    return {
        m.name: tuple(np.round(m.pose[[0, 1, 3]], 9))
        for i, m in enumerate(w.models)
        if i in w.place_boxes
    }


def test_s3_layout_is_seeded_without_overlaps_and_goal_follows_block():
    w = world_mod.load(str(WORLDS / "s3.world"), seed=11)
    first = _layout(w)
    start = tuple(w.poses[0])
    w.reset(12)
    other = _layout(w)
    assert other != first
    w.reset(11)
    assert _layout(w) == first and tuple(w.poses[0]) == start  # the same seed, the same layout
    # every pair of re-placed models keeps its bounding circles apart by place_clearance
    for seed in range(5):
        w.reset(seed)
        placed = []
        for idx in w.place_boxes:
            m = w.models[idx]
            x, y, _a = w.global_pose(m)
            pts = np.vstack(
                [b.points for p in [m, *m.descendants()] for b in p.blocks if not p.goal]
            )
            placed.append((x, y, float(np.hypot(*pts.T).max())))
        for (x1, y1, r1), (x2, y2, r2) in itertools.combinations(placed, 2):
            assert math.hypot(x1 - x2, y1 - y2) >= r1 + r2 + w.place_clearance - 1e-9
        # the goal zone sits around the block wherever the block went
        ((goal_model, polys),) = w.goals
        block = goal_model.parent
        bx, by, _ = w.global_pose(block)
        centre = np.vstack(polys).mean(axis=0)
        assert math.hypot(centre[0] - bx, centre[1] - by) < 1e-6


def test_s3_robot_drives_to_the_block_when_pointed_at_it():
    w = world_mod.load(str(WORLDS / "s3.world"), seed=4)
    ((goal_model, polys),) = w.goals
    bx, by, _ = w.global_pose(goal_model.parent)
    # teleport the robot next to the block's zone, facing it, and drive in
    w.set_pose("r0", bx - 1.2, by, 0.0)
    w.set_speed("r0", 0.3, 0.0, 0.0)
    for _ in range(60):
        w.step()
        if w.done:
            break
    assert w.episode.status == "goal" and w.episode.robot == "r0"
