"""The compiled caster gives the numpy reference's answers, ray for ray, in every bundled world.

Random rays anywhere in each world (inside walls, from robots, from nowhere), every ray kind
(sonar, IR, laser, blobfinder/camera visibility), robots moved off their starting poses: the
first hit's distance agrees to float precision and the all-hits sets (the camera's and the
blobfinder's) are the same pairs at the same distances. A tie between two segments at the same
distance (walls that share an edge, a ray through a corner) may name either segment (the
reference takes numpy's lowest index over a matrix, the grid the first it meets): the other
segment must be one the reference meets at that distance too, and ties must be rare.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import ROOT, STAGE_WORLDS
from zenstage.server.casters.fastcast import CompiledCaster
from zenstage.server.casters.raycast import RayCaster, Rays
from zenstage.server.sim import world as world_mod

WORLD_FILES = sorted((ROOT / "worlds").glob("*.world")) + sorted(
    (ROOT / "worlds" / "calibration").glob("*.world")
)
#: rays per world and kind, in each of TRIALS robot layouts (>= 10,000 per world and kind)
RAYS = 4000
TRIALS = 3
#: float32-level relative agreement of two distances computed in a different order
REL = 2.0**-23
#: the number of ray kinds (sonar, ir, laser, visibility) in ``server/casters/rays.py``
KINDS = 4


def _canonical(hits: tuple[np.ndarray, np.ndarray, np.ndarray]):
    ray, seg, t = hits
    _, first = np.unique(ray * 10**7 + seg, return_index=True)
    ray, seg, t = ray[first], seg[first], t[first]
    order = np.lexsort((seg, ray))  # pairs in (ray, segment) order: equal t may differ in bits
    return ray[order], seg[order], t[order]


#: the worlds the fast tier compares the casters in (the others are marked slow): a room maze,
#: the e-puck's rooms, two robots, and Stage's own world
FAST_WORLDS = {"s1.world", "training.world", "duo.world", "simple.world"}


@pytest.mark.parametrize(
    "path",
    [
        pytest.param(p, marks=() if Path(p).name in FAST_WORLDS else pytest.mark.slow)
        for p in [*WORLD_FILES, Path(STAGE_WORLDS) / "simple.world"]
    ],
    ids=lambda p: Path(p).name,
)
def test_compiled_caster_equals_the_numpy_reference(path):
    w = world_mod.load(str(path), 1, caster="numpy")
    ref: RayCaster = w.caster
    fast = CompiledCaster(*w.scene.ray_segments(), len(w.positions))
    rng = np.random.default_rng(7)
    x0, y0, x1, y1 = w.bounds()
    off = ties = hits = 0
    for _ in range(TRIALS):
        poses = w.poses.copy()
        poses[:, :2] += rng.normal(0.0, 0.3, poses[:, :2].shape)
        poses[:, 2] += rng.normal(0.0, 1.0, len(poses))
        ref.update(poses)
        fast.update(poses)
        n = RAYS
        ox, oy = rng.uniform(x0, x1, n), rng.uniform(y0, y1, n)
        robot = rng.integers(-1, max(len(poses), 1), n)
        mine = robot >= 0
        ox[mine], oy[mine] = poses[robot[mine], 0], poses[robot[mine], 1]
        ang, length = rng.uniform(-np.pi, np.pi, n), rng.uniform(0.01, 8.0, n)
        z = rng.uniform(0.0, 0.6, n)
        for kind in range(KINDS):
            rays = Rays(ox, oy, ang, length, z, robot, kind)
            a, b = ref.first_hits(rays), fast.first_hits(rays)
            assert np.array_equal(a.seg >= 0, b.seg >= 0), f"{path.name}: hit or miss differs"
            close = np.abs(a.dist - b.dist) <= REL * np.maximum(np.abs(a.dist), 1e-9)
            off += int(np.sum(~close))
            tie = np.flatnonzero(close & (a.seg != b.seg))
            ties += len(tie)
            hits += int(np.sum(a.seg >= 0))
            ra, rb = _canonical(ref.all_hits(rays)), _canonical(fast.all_hits(rays))
            # a tie names another segment the reference also meets there, at the same distance
            met = {(int(r), int(g)): t for r, g, t in zip(*ra, strict=True)}
            for r in tie:
                t = met.get((int(r), int(b.seg[r])))
                assert t is not None and abs(t - b.dist[r]) <= REL * b.dist[r], path.name
            assert np.array_equal(ra[0], rb[0]) and np.array_equal(ra[1], rb[1]), path.name
            assert np.allclose(ra[2], rb[2], rtol=REL, atol=0.0), path.name
    assert off == 0, f"{path.name}: {off} distances differ"
    assert ties <= 0.01 * TRIALS * RAYS * KINDS, f"{path.name}: {ties} ties named otherwise"
    assert hits > 0.05 * TRIALS * RAYS * KINDS  # the rays do meet walls


def test_the_compiled_painter_paints_the_numpy_painters_images():
    w = world_mod.load(str(ROOT / "worlds" / "training.world"), 1, caster="numpy")
    cams = w.sensors.arrays["camera"]
    fast = CompiledCaster(*w.scene.ray_segments(), len(w.positions))
    rng = np.random.default_rng(3)
    x0, y0, x1, y1 = w.bounds()
    painted = 0
    for _ in range(200):
        poses = w.poses.copy()
        poses[:, 0] = rng.uniform(x0, x1, len(poses))
        poses[:, 1] = rng.uniform(y0, y1, len(poses))
        poses[:, 2] = rng.uniform(-np.pi, np.pi, len(poses))
        w.caster.update(poses)
        fast.update(poses)
        cams.update(w.caster, poses)
        ref = [im.copy() for im in cams.images]
        cams.update(fast, poses)
        for a, b in zip(ref, cams.images, strict=True):
            assert np.array_equal(a, b)
            painted += int((a != cams._background[0]).any())
    assert painted > 100  # most views show something


def test_a_robot_alone_needs_no_moving_bodies_and_reads_the_same():
    # one robot in its world: its rays never hit its own body, so sensing skips placing the
    # bodies; with a second robot they are placed. Readings equal the numpy reference's.
    one = world_mod.load(ROOT / "worlds" / "s1.world", 3, "compiled")
    assert one.sensors.fused.static_only
    ref = world_mod.load(ROOT / "worlds" / "s1.world", 3, "numpy")
    for w in (one, ref):
        w.set_speed("r0", 0.3, 0.0, 0.4)
        for _ in range(40):
            w.step()
    assert one.state_hash() == ref.state_hash()
    a, b = one.sensors.array_of("ranger"), ref.sensors.array_of("ranger")
    assert np.allclose(a.values, b.values, rtol=REL, atol=1e-12)
    two = world_mod.load(STAGE_WORLDS / "simple.world", 0, "compiled")
    assert len(two.positions) > 1 and not two.sensors.fused.static_only


def test_an_epuck_alone_with_its_camera_sees_what_the_reference_sees():
    # the camera's rays ride on the only robot too: its body is never moved for them
    one = world_mod.load(ROOT / "worlds" / "training.world", 5, "compiled")
    ref = world_mod.load(ROOT / "worlds" / "training.world", 5, "numpy")
    assert one.sensors._alone and not ref.sensors._alone
    for w in (one, ref):
        w.set_speed(w.positions[0].name, 0.05, 0.0, 0.8)
        for _ in range(60):
            w.step()
    assert one.state_hash() == ref.state_hash()
    a, b = one.sensors.array_of("camera"), ref.sensors.array_of("camera")
    assert all(np.array_equal(x, y) for x, y in zip(a.images, b.images, strict=True))


def test_a_few_bodies_behind_circles_give_the_robot_grids_answers(monkeypatch):
    """Up to FEW_BODIES robots are tested behind bounding circles instead of a grid binned
    over them: the same first hits and all hits, bit for bit, rays grazing the bodies too."""
    from zenstage.server.casters import fastcast

    w = world_mod.load(str(Path(STAGE_WORLDS) / "simple.world"), 1)
    few = CompiledCaster(*w.scene.ray_segments(), len(w.positions))
    monkeypatch.setattr(fastcast, "FEW_BODIES", 0)
    grid = CompiledCaster(*w.scene.ray_segments(), len(w.positions))
    assert len(few._bodies[0]) == 2 and len(grid._bodies[0]) == 0
    rng = np.random.default_rng(3)
    for _ in range(5):
        poses = w.poses.copy()
        poses[1, :2] = poses[0, :2] + rng.uniform(-0.6, 0.6, 2)  # the two Pioneers close
        poses[:, 2] = rng.uniform(-np.pi, np.pi, 2)
        few.update(poses)
        grid.update(poses)
        n = 3000
        robot = rng.integers(-1, 2, n)
        ox = np.where(robot >= 0, poses[np.maximum(robot, 0), 0], poses[0, 0])
        oy = np.where(robot >= 0, poses[np.maximum(robot, 0), 1], poses[0, 1])
        ox, oy = ox + rng.normal(0, 0.4, n), oy + rng.normal(0, 0.4, n)
        ang, length = rng.uniform(-np.pi, np.pi, n), rng.uniform(0.01, 3.0, n)
        for kind in range(KINDS):
            rays = Rays(ox, oy, ang, length, rng.uniform(0.0, 0.6, n), robot, kind)
            a, b = few.first_hits(rays), grid.first_hits(rays)
            assert a.dist.tobytes() == b.dist.tobytes() and np.array_equal(a.seg, b.seg)
            assert np.sum(a.seg >= len(few.static.edges)) > 50  # bodies are hit
            for x, y in zip(few.all_hits(rays), grid.all_hits(rays), strict=True):
                assert x.tobytes() == y.tobytes()
