"""The simulation core: Stage's simple.world, position semantics, collisions, episodes."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import BOT_DEFINE, ROOT, STAGE_WORLDS, run_cli
from zenstage.server.sim import world as world_mod
from zenstage.server.sim.models.ranger import RangerModel
from zenstage.server.sim.worldfile import WorldFileError

SIMPLE = str(STAGE_WORLDS / "simple.world")


def test_simple_world_loads_like_stage():
    w = world_mod.load(SIMPLE)
    assert w.wf.warnings == []
    assert w.quit_time == 3600 and w.resolution == pytest.approx(0.02)
    assert w.interval_sim == pytest.approx(0.1)
    cave = w.by_name["cave"]
    assert cave.bitmap_mask is not None and cave.bitmap_mask.shape == (500, 500)
    x0, y0, x1, y1 = w.bounds()
    assert (x1 - x0, y1 - y0) == pytest.approx((16.0, 16.0), abs=1e-6)
    assert len(cave.segments) > 100  # traced outlines plus the 4 boundary edges
    assert set(w.robots) == {"r0", "r1"}
    assert tuple(w.poses[w.robots["r0"].slot]) == pytest.approx((-6.946, -6.947, math.pi / 4))
    assert tuple(w.poses[w.robots["r1"].slot]) == pytest.approx((-3.946, -6.947, math.pi / 4))
    for r in ("r0", "r1"):
        rangers = [m for m in w.by_name[r].children if isinstance(m, RangerModel)]
        assert [m.entity.declared for m in rangers] == ["p2dx_sonar", "sicklaser"]
        sonar, laser = rangers
        assert len(sonar.sensors) == 16
        assert sonar.sensors[0].pose[:2] == pytest.approx((0.075, 0.130))
        assert sonar.sensors[0].pose[3] == pytest.approx(math.pi / 2)
        assert sonar.sensors[0].fov == pytest.approx(math.radians(15))
        assert len(laser.sensors) == 1 and laser.sensors[0].samples == 180
        assert laser.sensors[0].fov == pytest.approx(math.pi)
        assert laser.sensors[0].range_max == pytest.approx(8.0)
    # Stage's pioneer2dx block is scaled onto size [0.44 0.38] and shifted by origin -0.04.
    body = w.by_name["r0"].blocks[0].points
    assert body[:, 0].min() == pytest.approx(-0.26) and body[:, 0].max() == pytest.approx(0.18)
    assert body[:, 1].min() == pytest.approx(-0.19) and body[:, 1].max() == pytest.approx(0.19)


@pytest.mark.slow
def test_render_simple_world_cli(tmp_path):
    out = tmp_path / "simple.png"
    r = run_cli("render", SIMPLE, "-o", str(out))
    assert r.returncode == 0, r.stderr
    assert out.stat().st_size > 10_000
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


WALL_WORLD = (
    BOT_DEFINE
    + """
interval_sim 100
wall( name "wall" pose [2 0 0 0] size [0.1 4 0.5] )
bot( name "r0" pose [0 0 0 0] )
"""
)


def _front_x(w, name="r0"):
    m = w.robots[name]
    x, y, a = w.poses[m.slot]
    pts = m.blocks[0].points
    return float((x + pts[:, 0] * math.cos(a) - pts[:, 1] * math.sin(a)).max())


def test_wall_at_full_speed_stalls_without_overlap_and_counts_each_second(write_world):
    w = world_mod.load(write_world(WALL_WORLD))
    w.set_speed("r0", 5.0, 0, 0)  # clamped to velocity_bounds: 0.5 m/s
    w.step()
    assert w.drive.vel[0, 0] == pytest.approx(0.5)
    fronts = []
    stalled_steps = 0
    for _ in range(100):
        w.step()
        stalled_steps += bool(w.drive.stall[0])
        fronts.append(_front_x(w))
        assert fronts[-1] <= 1.95 + 1e-9  # the wall's near face
    assert w.drive.stall[0] and stalled_steps == 66  # 3.4 s to the wall, then pinned
    # one collision when the stall begins, one more for each further second (10 steps) of it
    assert w.episode.collisions["r0"] == 7 == 1 + (stalled_steps - 1) // 10
    assert int(w.drive.collisions[0]) == 7
    assert fronts[-1] > 1.95 - 0.05 - 1e-9  # stopped within one step of the wall
    # backing off clears the stall; driving in again counts a new collision at once
    w.set_speed("r0", -0.5, 0, 0)
    for _ in range(5):
        w.step()
    assert not w.drive.stall[0]
    w.set_speed("r0", 0.5, 0, 0)
    for _ in range(7):
        w.step()
    assert w.drive.stall[0] and w.drive.stall_steps[0] < 10
    assert w.episode.collisions["r0"] == 8


def test_collision_repeat_zero_counts_a_contact_once(write_world):
    w = world_mod.load(write_world("collision_repeat 0\n" + WALL_WORLD))
    w.set_speed("r0", 0.5, 0, 0)
    for _ in range(100):
        w.step()
    assert w.drive.stall[0] and w.episode.collisions["r0"] == 1


def test_collision_repeat_must_not_be_negative(write_world):
    with pytest.raises(WorldFileError, match=r":\d+:\d+: collision_repeat must be >= 0"):
        world_mod.load(write_world("collision_repeat -1\n" + WALL_WORLD))


def test_no_tunnelling_through_thin_wall(write_world):
    text = """
define dart position ( size [0.1 0.1 0.1] drive "diff" velocity_bounds [-10 10 0 0 0 0 -90 90] )
model( name "film" pose [1 0 0 0] size [0.002 2 0.5] obstacle_return 1 )
dart( name "r0" pose [0 0 0 0] )
"""
    w = world_mod.load(write_world(text))
    w.set_speed("r0", 10.0, 0, 0)  # 1 m per step: ten times the robot's length
    for _ in range(5):
        w.step()
        assert w.poses[0, 0] + 0.05 <= 0.999 + 1e-9
    assert w.drive.stall[0] and w.episode.collisions["r0"] == 1


def test_robots_collide_with_each_other(write_world):
    text = BOT_DEFINE + 'bot( name "a" pose [0 0 0 0] )\nbot( name "b" pose [1.5 0 0 180] )\n'
    w = world_mod.load(write_world(text))
    w.set_speed("a", 0.5, 0, 0)
    w.set_speed("b", 0.5, 0, 0)
    for _ in range(40):
        w.step()
    # they meet after about 1 s and stay pressed together: one collision each, then one a second
    stalled = int(w.drive.stall_steps[0])
    assert w.drive.stall.all() and 20 < stalled < 40
    assert w.episode.collisions == {"a": 1 + (stalled - 1) // 10, "b": 1 + (stalled - 1) // 10}
    gap = w.poses[1, 0] - w.poses[0, 0]
    assert gap > 0.44 - 0.05  # bodies (0.26 behind, 0.18 ahead of the pose) never overlap


def test_repeatable_from_seed_and_reset(write_world):
    text = (
        BOT_DEFINE
        + """
wall( pose [0 0 0 0] size [10 10 0.5] boundary 1 noblocks 1 )
wall( pose [1 1 0 0] size [1 1 0.5] )
bot( name "a" pose [-2 -2 0 0] localization "odom" odom_error [0.1 0.1 0 0.1] )
bot( name "b" pose [2 -2 0 90] localization "odom" odom_error [0.1 0.1 0 0.1] )
"""
    )
    path = write_world(text)

    def run(seed):
        w = world_mod.load(path, seed=seed)
        w.set_speed("a", 0.4, 0, 0.3)
        w.set_speed("b", 0.3, 0, -0.2)
        for _ in range(300):
            w.step()
        return w

    a, b, c = run(7), run(7), run(8)
    assert a.state_hash() == b.state_hash()
    assert a.state_hash() != c.state_hash()  # the odometry error is drawn from the seed
    assert np.array_equal(a.poses, c.poses)  # ...but the true motion does not depend on it
    h7 = a.state_hash()
    a.reset(7)
    assert a.time == 0 and a.episode.collisions == {"a": 0, "b": 0}
    a.set_speed("a", 0.4, 0, 0.3)
    a.set_speed("b", 0.3, 0, -0.2)
    for _ in range(300):
        a.step()
    assert a.state_hash() == h7


def test_goal_zone_ends_episode(write_world):
    text = (
        BOT_DEFINE
        + """
model( name "finish" pose [3.02 0 0 0] size [1 1 0.01] goal 1 obstacle_return 0 ranger_return -1 )
bot( name "r0" pose [0 0 0 0] )
"""
    )
    w = world_mod.load(write_world(text))
    w.set_speed("r0", 0.5, 0, 0)
    for _ in range(100):
        w.step()
    assert w.episode.status == "goal" and w.episode.robot == "r0"
    # the zone starts at x = 2.52; at 0.05 m per step the centre is inside after step 51
    assert w.episode.time == pytest.approx(5.1)
    t = w.time
    w.step()
    assert w.time == t  # an ended episode stands still


def test_quit_time_times_out(write_world):
    w = world_mod.load(write_world(BOT_DEFINE + 'quit_time 2\nbot( name "r0" )\n'))
    for _ in range(30):
        w.step()
    assert w.episode.status == "timeout" and w.time == pytest.approx(2.0)
    assert w.step_count == 20


def test_diff_ignores_sideways_omni_does_not(write_world):
    text = """
define o position ( drive "omni" velocity_bounds [-1 1 -1 1 0 0 -90 90] )
define d position ( drive "diff" )
o( name "omni" pose [0 0 0 0] )
d( name "diff" pose [0 5 0 0] )
"""
    w = world_mod.load(write_world(text))
    w.set_speed("omni", 0.0, 0.5, 0.0)
    w.set_speed("diff", 0.0, 0.5, 0.0)
    for _ in range(10):
        w.step()
    assert tuple(w.poses[0]) == pytest.approx((0.0, 0.5, 0.0))
    assert tuple(w.poses[1]) == pytest.approx((0.0, 5.0, 0.0))


def test_first_order_step_in_robot_frame(write_world):
    w = world_mod.load(write_world('position( name "r0" pose [1 2 0 90] )\n'))
    w.set_speed("r0", 1.0, 0.0, math.radians(45))
    w.step()
    # Stage: newpose = pose + v*dt rotated by the heading *before* the step
    assert tuple(w.poses[0]) == pytest.approx((1.0, 2.1, math.pi / 2 + math.radians(4.5)))
    # turn rate is clamped by the default velocity_bounds (+-90 deg/s)
    w.set_speed("r0", 0.0, 0.0, 10.0)
    w.step()
    assert w.drive.vel[0, 2] == pytest.approx(math.pi / 2)


def test_goto_reaches_the_goal_with_stage_gains(write_world):
    w = world_mod.load(write_world('position( name "r0" pose [0 0 0 0] )\n'))
    w.goto("r0", 2.0, 1.0, math.pi)
    for _ in range(200):
        w.step()
    x, y, a = w.poses[0]
    assert math.hypot(x - 2.0, y - 1.0) < 0.05
    assert abs(math.remainder(a - math.pi, math.tau)) < 0.05
    assert max(abs(w.drive.vel[0, 0]), 0) <= 0.4


def test_children_move_with_their_parent():
    w = world_mod.load(SIMPLE)
    laser = w.by_name["r0.ranger:1"]
    before = w.global_pose(laser)
    w.set_speed("r0", 0.5, 0, 0)
    for _ in range(10):
        w.step()
    after = w.global_pose(laser)
    d = math.hypot(after[0] - before[0], after[1] - before[1])
    assert d == pytest.approx(0.5, abs=1e-9)
    assert after[2] == pytest.approx(math.pi / 4)


def test_odometry_drifts_gps_does_not(write_world):
    text = """
position( name "g" pose [0 0 0 0] localization "gps" )
position( name "o" pose [0 3 0 0] localization "odom" odom_error [0.2 0.2 0 0.2] )
"""
    w = world_mod.load(write_world(text), seed=3)
    for n in ("g", "o"):
        w.set_speed(n, 0.5, 0, 0.2)
    for _ in range(50):
        w.step()
    assert np.allclose(w.drive.est[0], w.poses[0])
    drift = np.hypot(*(w.drive.est[1, :2] - w.poses[1, :2]))
    assert 0.0 < drift < 0.5


@pytest.mark.slow
def test_sim_cli_prints_poses_stalls_collisions(write_world):
    path = write_world(WALL_WORLD)
    r = run_cli("sim", path, "--steps", "60", "--speed", "0.5", "0")
    assert r.returncode == 0, r.stderr
    assert "60 steps, sim time 6.00 s" in r.stdout
    line = next(s for s in r.stdout.splitlines() if s.strip().startswith("r0"))
    assert "stalled" in line and "collisions 3" in line  # pinned for 2.6 s: at 0, 1 and 2 s


@pytest.mark.slow
def test_unknown_robot_is_a_clear_error(write_world):
    path = write_world(WALL_WORLD)
    r = run_cli("sim", path, "--robot", "nobody", "--steps", "1")
    assert r.returncode == 2
    assert r.stderr.strip() == 'zenstage: unknown robot "nobody" (known: r0)'


@pytest.mark.parametrize("n", [1, 2, 30, 300])
def test_the_compiled_broad_phase_finds_what_brute_force_finds(n):
    """``broadphase.near_robots``: a robot is near when the static grid's clearance under it is
    within its reach, or another robot's reach overlaps its own; brute force over every pair
    and every cell agrees, robots off the grid and crowds included."""
    from zenstage.server.sim import broadphase

    w = world_mod.load(ROOT / "worlds" / "s1.world", 0)
    ph = w.physics
    grid, gx0, gy0, cell = ph._grid_args
    rng = np.random.default_rng(n)
    x0, y0, x1, y1 = w.bounds()
    seen = np.zeros(2, dtype=int)  # robots found near, and not near
    for _ in range(20):
        old = np.column_stack([rng.uniform(x0 - 2, x1 + 2, n), rng.uniform(y0 - 2, y1 + 2, n),
                               rng.uniform(-3, 3, n)])  # fmt: skip
        new = old + rng.normal(0.0, 0.05, old.shape)
        radius = rng.uniform(0.05, 0.4, n)
        active = rng.random(n) < 0.8
        near, step = np.ones(n, dtype=bool), np.empty(n)  # near's garbage: cleared
        cand = broadphase.near_robots(old, new, radius, active, grid, gx0, gy0, cell, near, step)
        want_step = np.hypot(new[:, 0] - old[:, 0], new[:, 1] - old[:, 1])
        reach = radius + want_step
        ij = np.floor((old[:, :2] - (gx0, gy0)) / cell).astype(np.int64)
        inside = (ij >= 0).all(axis=1) & (ij[:, 0] < grid.shape[1]) & (ij[:, 1] < grid.shape[0])
        clear = np.full(n, np.inf)
        clear[inside] = grid[ij[inside, 1], ij[inside, 0]]
        want = clear <= reach
        d = np.hypot(*(old[:, None, :2] - old[None, :, :2]).transpose(2, 0, 1))
        touch = (d <= reach[:, None] + reach[None, :]) & ~np.eye(n, dtype=bool)
        want |= touch.any(axis=1)
        assert np.array_equal(near, want) and np.array_equal(step, want_step)
        assert cand == int(np.sum(want & active))
        seen += (int(want.sum()), int((~want).sum()))
    assert seen.all()


def test_the_compiled_proposal_is_numpys_bit_for_bit():
    """``position._propose`` (every drive but car-like) against numpy's clip and
    ``trig.advance``: the same velocities and poses, signed zeros and bounds included."""
    from zenstage.server.casters import trig
    from zenstage.server.sim.models.position import _clip, _propose

    rng = np.random.default_rng(8)
    for _ in range(200):
        n = int(rng.integers(1, 30))
        poses = np.column_stack([rng.uniform(-9, 9, (n, 2)), rng.uniform(-np.pi, np.pi, n)])
        cmd = rng.choice([0.0, -0.0, 0.3, -2.0, 5.0, 1e-300], (n, 3)) * rng.uniform(0, 2, (n, 3))
        keep = rng.choice([0.0, 1.0], (n, 3))
        vmin, vmax = -rng.uniform(0, 3, (n, 3)), rng.uniform(0, 3, (n, 3))
        want_v = _clip(cmd * keep, vmin, vmax)
        want = np.empty((n, 3))
        trig._advance(poses, want_v * 0.1, want)
        vel, got = np.empty((n, 3)), np.empty((n, 3))
        _propose(poses, cmd, keep, vmin, vmax, 0.1, vel, got)
        assert vel.tobytes() == want_v.tobytes() and got.tobytes() == want.tobytes()
