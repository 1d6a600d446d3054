"""Sensing against analytic answers: sonar and IR ranges, lookup tables, blobs, camera columns."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import STAGE_WORLDS
from zenstage.server.casters import raycast
from zenstage.server.sim import world as world_mod

RES = 0.02  # world resolution: the accuracy the issue asks for

SONAR_WORLD = """
resolution 0.02
define wall model ( color "gray30" obstacle_return 1 ranger_return 1 )
define sonar sensor ( size [0.01 0.05 0.01] range [0 5.0] fov 15 samples {samples} )
wall( name "wall" pose [3 0 0 0] size [0.2 10 0.5] )
position( name "r0" pose [{x} {y} 0 {a}] size [0.3 0.3 0.2]
  ranger( size [0.01 0.01 0.01] pose [0 0 -0.1 0]
    sonar( pose [0.1 0 0 0] ) sonar( pose [0 0.1 0 90] ) sonar( pose [0.1 0 0 30] ) ) )
"""


@pytest.mark.parametrize("x,y", [(0.0, 0.0), (1.2, -0.7), (2.0, 1.5)])
def test_sonar_ranges_match_wall_distance(write_world, x, y):
    w = world_mod.load(write_world(SONAR_WORLD.format(samples=1, x=x, y=y, a=0)))
    r = w.ranger_reading(w.rangers[0]).ranges
    face = 2.9
    assert r[0] == pytest.approx(face - (x + 0.1), abs=RES)
    assert r[1] == pytest.approx(5.0)  # facing +y: nothing within range -> range max
    assert r[2] == pytest.approx((face - (x + 0.1)) / math.cos(math.radians(30)), abs=RES)
    assert w.ranger_reading(w.rangers[0]).intensities[0] == pytest.approx(1.0)
    assert w.ranger_reading(w.rangers[0]).intensities[1] == 0.0


def test_sonar_cone_reports_nearest_sample(write_world):
    w = world_mod.load(write_world(SONAR_WORLD.format(samples=3, x=0.5, y=0, a=0)))
    r = w.ranger_reading(w.rangers[0]).ranges
    d = 2.9 - 0.6
    assert r[0] == pytest.approx(d, abs=RES)  # the centre sample is perpendicular
    # the 30 deg sensor's samples are at 22.5, 30, 37.5 deg: the nearest is 22.5
    assert r[2] == pytest.approx(d / math.cos(math.radians(22.5)), abs=RES)


def test_ranger_rotates_with_robot(write_world):
    w = world_mod.load(write_world(SONAR_WORLD.format(samples=1, x=0.0, y=0.0, a=-90)))
    r = w.ranger_reading(w.rangers[0]).ranges
    assert r[1] == pytest.approx(2.9 - 0.1, abs=RES)  # the +90 sensor now faces +x


def test_range_noise_is_seeded_and_bounded(write_world):
    text = SONAR_WORLD.replace("samples {samples} )", "samples 1 noise [0.01 0.02 0] )")
    path = write_world(text.format(x=0, y=0, a=0))
    a, b, c = (world_mod.load(path, seed=s) for s in (5, 5, 6))
    ra = [a.ranger_reading(a.rangers[0]).ranges[0]]
    rb = [b.ranger_reading(b.rangers[0]).ranges[0]]
    for _ in range(200):
        for w in (a, b, c):
            w.step()
        ra.append(a.ranger_reading(a.rangers[0]).ranges[0])
        rb.append(b.ranger_reading(b.rangers[0]).ranges[0])
    assert ra == rb
    assert c.ranger_reading(c.rangers[0]).ranges[0] != ra[-1]
    ra = np.array(ra)
    assert abs(ra.mean() - 2.8) < 0.01
    assert 0.01 < ra.std() < 0.05


IR_WORLD = """
define wall model ( color "gray30" obstacle_return 1 ranger_return 1 )
define ir sensor ( range [0 0.07] fov 5.7 samples {samples}
  lookup [ 0 4095 {n}  0.005 2133.33 {n}  0.01 1465.73 {n}  0.015 601.46 {n}  0.02 383.84 {n}
           0.03 234.93 {n}  0.04 158.03 {n}  0.05 120 {n}  0.06 104.09 {n}  0.07 67.19 {n} ] )
wall( name "wall" pose [1 0 0 0] size [0.1 2 0.2] )
position( name "r0" pose [{x} 0 0 0] size [0.07 0.07 0.05]
  ranger( pose [0 0 -0.03 0] ir( pose [0.035 0 0 0] ) ir( pose [0 0.035 0 90] ) ) )
"""
IR_TABLE = np.array(
    [
        [0, 4095],
        [0.005, 2133.33],
        [0.01, 1465.73],
        [0.015, 601.46],
        [0.02, 383.84],
        [0.03, 234.93],
        [0.04, 158.03],
        [0.05, 120],
        [0.06, 104.09],
        [0.07, 67.19],
    ]
)


@pytest.mark.parametrize("gap", [0.003, 0.01, 0.025, 0.045, 0.069])
def test_ir_raw_values_follow_lookup_table(write_world, gap):
    x = 0.95 - 0.035 - gap
    w = world_mod.load(write_world(IR_WORLD.format(samples=1, n=0, x=x)))
    r = w.ranger_reading(w.rangers[0]).ranges
    assert r[0] == pytest.approx(np.interp(gap, IR_TABLE[:, 0], IR_TABLE[:, 1]), rel=1e-6)
    assert r[1] == pytest.approx(67.19)  # nothing in range: the table's last value


def test_ir_noise_is_relative_and_samples_are_averaged(write_world):
    gap = 0.02
    x = 0.95 - 0.035 - gap
    w = world_mod.load(write_world(IR_WORLD.format(samples=1, n=0.05, x=x)), seed=2)
    vals = []
    for _ in range(400):
        w.step()
        vals.append(w.ranger_reading(w.rangers[0]).ranges[0])
    vals = np.array(vals)
    assert vals.mean() == pytest.approx(383.84, rel=0.02)
    assert vals.std() == pytest.approx(0.05 * 383.84, rel=0.2)
    # three samples averaged: the spread falls by about sqrt(3)
    w3 = world_mod.load(write_world(IR_WORLD.format(samples=3, n=0.05, x=x)), seed=2)
    v3 = []
    for _ in range(400):
        w3.step()
        v3.append(w3.ranger_reading(w3.rangers[0]).ranges[0])
    assert np.std(v3) < vals.std() * 0.8


BLOB_WORLD = """
define wall model ( color "gray30" obstacle_return 1 )
model( name "marker" pose [{mx} {my} 0 0] size [0.1 {mw} 0.5] color "blue" )
model( name "other" pose [4 -3 0 0] size [0.1 0.5 0.5] color "red" )
position( name "r0" pose [0 0 0 0] size [0.4 0.4 0.2]
  blobfinder( colors_count 1 colors ["blue"] image [80 60] range 12 fov 60 )
  camera( resolution [52 39] fov [48.1 37] range [0.01 12] ) )
"""


def _column_of_bearing(bearing: float, w: int = 80, fov: float = math.radians(60)) -> float:
    """Stage's blobfinder: sample s at -fov/2 + s*fov/(w-1); pixel x = w - 1 - s."""
    s = (bearing + fov / 2) / (fov / (w - 1))
    return w - 1 - s


@pytest.mark.parametrize("bearing_deg", [0.0, 15.0, -20.0])
def test_blob_left_right_x_for_marker_at_bearing(write_world, bearing_deg):
    d = 4.0
    b = math.radians(bearing_deg)
    mx, my = d * math.cos(b), d * math.sin(b)
    w = world_mod.load(write_world(BLOB_WORLD.format(mx=mx, my=my, mw=0.6)))
    blobs = w.blobs(w.blobfinders[0])
    assert len(blobs) == 1  # the red model is filtered out by colors
    bl = blobs[0]
    half = math.atan2(0.3, d - 0.05)
    lo, hi = _column_of_bearing(b + half), _column_of_bearing(b - half)
    assert abs(bl.left - lo) <= 1.0 and abs(bl.right - hi) <= 1.0
    assert abs(bl.x - _column_of_bearing(b)) <= 1.0
    assert bl.color == 0x0000FF and bl.id == 0
    assert bl.range == pytest.approx(d - 0.05, abs=0.02)
    assert bl.area == abs((bl.right - bl.left) * (bl.top - bl.bottom))
    assert 0 <= bl.top < 30 < bl.bottom <= 60


def test_blob_hidden_behind_wall(write_world):
    text = BLOB_WORLD.format(mx=4, my=0, mw=0.6).replace(
        'model( name "other"',
        'wall( name "w" pose [2 0 0 0] size [0.1 3 0.5] )\nmodel( name "other"',
    )
    w = world_mod.load(write_world(text))
    assert w.blobs(w.blobfinders[0]) == []


def test_camera_shows_marker_at_expected_columns(write_world):
    d, b = 3.0, math.radians(10.0)
    w = world_mod.load(
        write_world(BLOB_WORLD.format(mx=d * math.cos(b), my=d * math.sin(b), mw=0.5))
    )
    img = w.image(w.cameras[0])
    assert img.shape == (39, 52, 3) and img.dtype == np.uint8
    blue = (img[:, :, 2] > 200) & (img[:, :, 0] < 50) & (img[:, :, 1] < 50)
    cols = np.nonzero(blue.any(axis=0))[0]
    f = 26 / math.tan(math.radians(48.1) / 2)
    near = d - 0.05

    def col(y_lateral):  # pinhole: column of a point at lateral offset y (left +) and depth near
        return 26 - f * (y_lateral / near)

    ml = math.tan(b) * near
    expect = (col(ml + 0.25 * math.cos(b)), col(ml - 0.25 * math.cos(b)))
    assert abs(cols.min() - expect[0]) <= 1.5 and abs(cols.max() + 1 - expect[1]) <= 1.5
    rows = np.nonzero(blue.any(axis=1))[0]
    assert rows.min() < 19.5 < rows.max()  # the marker straddles the horizon
    assert (img[0, 0] == 255).all()  # sky above
    assert (img[-1, 0] == round(0.8 * 255)).all()  # floor below


def test_sicklaser_in_simple_world_gives_180_ranges():
    w = world_mod.load(str(STAGE_WORLDS / "simple.world"))
    for r in ("r0", "r1"):
        laser = w.by_name[f"{r}.ranger:1"]
        reading = w.ranger_reading(laser)
        assert len(reading.ranges) == 180
        assert np.all((reading.ranges > 0) & (reading.ranges <= 8.0))
        assert np.any(reading.ranges < 8.0)
        sonar = w.ranger_reading(w.by_name[f"{r}.ranger:0"])
        assert len(sonar.ranges) == 16


def test_grid_and_brute_force_agree(monkeypatch):
    rng = np.random.default_rng(0)
    n = 60
    templates = []
    for slot in range(n):
        sq = np.array([[-0.2, -0.2], [0.2, -0.2], [0.2, 0.2], [-0.2, 0.2]])
        e = np.hstack([sq, np.roll(sq, -1, axis=0)])
        templates.append(_segs(e, slot))
    walls = np.array(
        [[-10, -10, 10, -10], [10, -10, 10, 10], [10, 10, -10, 10], [-10, 10, -10, -10]]
    )
    walls = np.vstack([walls, rng.uniform(-9, 9, (30, 4))])
    caster = raycast.RayCaster(_segs(walls, -1), raycast.Segments.concat(templates), n)
    poses = np.column_stack([rng.uniform(-9, 9, (n, 2)), rng.uniform(-3, 3, n)])
    caster.update(poses)
    k = 2000
    slot = rng.integers(-1, n, k)
    ox = np.where(slot >= 0, poses[np.maximum(slot, 0), 0], rng.uniform(-9, 9, k))
    oy = np.where(slot >= 0, poses[np.maximum(slot, 0), 1], rng.uniform(-9, 9, k))
    rays = raycast.Rays(
        ox, oy, rng.uniform(-4, 4, k), rng.uniform(0.5, 6, k), np.full(k, 0.1), slot, 0
    )
    monkeypatch.setattr(raycast, "BRUTE_FORCE_MAX_PAIRS", 10**12)
    brute = caster.first_hits(rays)
    monkeypatch.setattr(raycast, "BRUTE_FORCE_MAX_PAIRS", 0)
    grid = caster.first_hits(rays)
    assert np.array_equal(brute.seg >= 0, grid.seg >= 0)
    assert np.allclose(brute.dist, grid.dist)
    assert (brute.seg >= 0).sum() > 500


def _segs(edges: np.ndarray, slot: int) -> raycast.Segments:
    n = len(edges)
    return raycast.Segments(
        np.asarray(edges, dtype=float),
        np.zeros(n, dtype=np.int64),
        np.full(n, slot, dtype=np.int64),
        np.ones((3, n), dtype=bool),
        np.ones(n),
        np.tile([0.5, 0.5, 0.5, 1.0], (n, 1)),
        np.zeros(n),
        np.ones(n),
    )


def _ranger_world(tmp_path, rng, i: int) -> str:
    """A world of one robot whose ranger has 1-6 sensors of random samples, reductions and
    lookup tables (a Stage laser's 180 samples among them now and then)."""
    sensors = []
    for _ in range(int(rng.integers(1, 7))):
        samples = int(rng.choice([1, 2, 3, 7, 8, 9, 16, 33, 128, 180]))
        reduce = str(rng.choice(["nearest", "mean", "first"]))
        table = "lookup [ 0 4000 0.1  0.05 2000 0.2  0.1 100 0 ]" if rng.random() < 0.3 else ""
        sensors.append(
            f"sensor( pose [ 0 0 0 {int(rng.integers(-180, 180))} ] fov 40 samples {samples} "
            f'range [ 0 {float(rng.uniform(0.1, 5)):.2f} ] reduce "{reduce}" {table} )'
        )
    text = (
        "define wall model ( obstacle_return 1 ranger_return 0.5 )\n"
        "wall( pose [ 1 0 0 0 ] size [ 0.1 2 0.5 ] )\n"
        "wall( pose [ 0 1 0 0 ] size [ 2 0.1 0.5 ] ranger_return 0.9 )\n"
        f'position( name "r0" size [ 0.2 0.2 0.2 ] ranger( {" ".join(sensors)} ) )\n'
    )
    path = tmp_path / f"rangers{i}.world"
    path.write_text(text)
    return str(path)


def test_compiled_sample_reduction_equals_numpy(tmp_path):
    """The compiled reduction of every kind of ranger (nearest, mean, first; lookup tables;
    mixed sample counts; ties, misses and NaN) is bit for bit numpy's."""
    from zenstage.server.sim.models.ranger import PAIRWISE_BLOCK, _reduce_samples
    from zenstage.server.sim.world import load

    rng = np.random.default_rng(7)
    for trial in range(60):
        w = load(_ranger_world(tmp_path, rng, trial))
        a = w.sensors.arrays["ranger"]
        long_mean = np.any((a.reduce == 1) & (a.counts > PAIRWISE_BLOCK))
        assert a.compiled_reduce != long_mean  # such a sensor is reduced by numpy
        if long_mean:
            continue
        ret = w.caster.current.ranger_return
        n = len(a.local)
        for _ in range(10):
            v = np.round(rng.uniform(0.0, 5.0, n), 1)  # rounded: ties are common
            v *= 10.0 ** rng.integers(-6, 6, n)  # wide magnitudes: the summation order shows
            if rng.random() < 0.3:
                v[rng.integers(0, n, 2)] = np.nan
            seg = rng.integers(-1, len(ret), n)
            k = len(a.pad)
            got = (np.empty(n), np.empty(k), np.empty(k))
            _reduce_samples(
                v, seg, ret, a.pad, a.counts, a.reduce, a.is_lookup, a.single is not None, got
            )
            want = a.reduce_numpy(v, seg, ret)
            for g, x in zip(got, want, strict=True):
                np.testing.assert_array_equal(g, x)
                assert g.tobytes() == x.tobytes()  # the same bits (NaN, signed zeros too)


def test_compiled_colour_runs_equal_numpy_runs():
    """The blobfinder's compiled scan splits a line where numpy's neighbour comparison does."""
    from zenstage.server.sim.models.blobfinder import _color_runs

    rng = np.random.default_rng(11)
    rgb = np.array([0xFF0000, 0x00FF00, 0xFF0000, 0x0000FF], dtype=np.int64)
    for _ in range(300):
        n = int(rng.integers(0, 90))
        seg = rng.choice([-1, 0, 1, 2, 3], n, p=[0.4, 0.3, 0.1, 0.1, 0.1]).astype(np.int64)
        key = np.where(seg >= 0, rgb[np.maximum(seg, 0)], -1)
        cut = np.flatnonzero(key[1:] != key[:-1]) + 1
        starts = np.concatenate([[0], cut])[: 1 if n else 0].tolist() + cut.tolist()
        ends = [e - 1 for e in cut.tolist()] + ([n - 1] if n else [])
        want = [[s, e, int(key[s])] for s, e in zip(starts, ends, strict=True)]
        assert _color_runs(seg, rgb).tolist() == want
