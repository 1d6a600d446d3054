"""The compiled narrow phase (``contact.py``) against pymunk's, its oracle.

Recorded moves: worlds stepped with robots driven into walls and into each other, every
step's proposed moves given to both narrow phases from the same poses; and random moves of
crowded robots near walls. The tolerance is none: the same robots stall at the same poses,
move by move (a separating-axis test and pymunk's GJK differ only where shapes touch to the
last bit, which no recorded move does). And the invariants: no robot crosses a thin wall at
any speed, a stalled robot stays where it was.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import ROOT
from zenstage.server.sim import world as world_mod

#: robots in the crowd world; its arena's side (m)
CROWD, CROWD_SIDE = 40, 6.0


def _crowd_world(tmp_path) -> str:
    """A small walled arena with a crowd of Pioneer-sized boxes, a pillar and a thin wall."""
    rng = np.random.default_rng(5)
    lines = [
        'define wall model ( color "gray" obstacle_return 1 )',
        f"wall( pose [ 0 {CROWD_SIDE / 2} 0 0 ] size [ {CROWD_SIDE} 0.1 0.5 ] )",
        f"wall( pose [ 0 {-CROWD_SIDE / 2} 0 0 ] size [ {CROWD_SIDE} 0.1 0.5 ] )",
        f"wall( pose [ {CROWD_SIDE / 2} 0 0 0 ] size [ 0.1 {CROWD_SIDE} 0.5 ] )",
        f"wall( pose [ {-CROWD_SIDE / 2} 0 0 0 ] size [ 0.1 {CROWD_SIDE} 0.5 ] )",
        "wall( pose [ 1 1 0 30 ] size [ 0.4 0.4 0.5 ] )",
        "wall( pose [ -1 0 0 0 ] size [ 0.001 2 0.5 ] )",  # a thin wall
    ]
    side = int(np.ceil(np.sqrt(CROWD)))
    pitch = (CROWD_SIDE - 1.0) / side
    for k in range(CROWD):
        x = -CROWD_SIDE / 2 + 0.5 + (k % side + 0.5) * pitch + rng.uniform(-0.1, 0.1)
        y = -CROWD_SIDE / 2 + 0.5 + (k // side + 0.5) * pitch + rng.uniform(-0.1, 0.1)
        lines.append(
            f'position( name "r{k}" pose [ {x:.3f} {y:.3f} 0 {rng.uniform(-180, 180):.1f} ] '
            'size [ 0.44 0.38 0.22 ] drive "diff" )'
        )
    path = tmp_path / "crowd.world"
    path.write_text("\n".join(lines) + "\n")
    return str(path)


def _record_and_compare(w: world_mod.World, steps: int, seed: int) -> tuple[int, int]:
    """Steps ``w`` with random commands; each step both narrow phases judge the same moves.
    Returns (candidate moves judged, stalls)."""
    rng = np.random.default_rng(seed)
    ph = w.physics
    judged = stalls = 0
    for k in range(steps):
        if k % 20 == 0:
            for name in w.robots:
                w.set_speed(name, float(rng.uniform(-0.2, 1.5)), 0.0, float(rng.uniform(-2, 2)))
        proposed = w.drive.propose(w.poses, w.interval_sim)
        ph.narrow = "pymunk"
        want = ph.move(w.poses, proposed)
        ph.narrow = "compiled"
        got = ph.move(w.poses, proposed)
        assert np.array_equal(got[1], want[1]), f"step {k}: stalls differ"
        assert got[0].tobytes() == want[0].tobytes(), f"step {k}: poses differ"
        judged += len(w.poses)
        stalls += int(want[1].sum())
        w.step()
    return judged, stalls


@pytest.mark.parametrize(
    "path",
    [
        ROOT / "worlds" / "s1.world",
        ROOT / "worlds" / "training.world",
        ROOT / "worlds" / "duo.world",
    ],  # fmt: skip
    ids=lambda p: p.name,
)
def test_recorded_moves_stall_as_pymunk_says(path):
    w = world_mod.load(str(path), 3)
    w.quit_time = 0.0
    judged, stalls = _record_and_compare(w, 400, 11)
    assert stalls > 20  # the robots did meet walls


def test_a_crowd_stalls_as_pymunk_says(tmp_path):
    w = world_mod.load(_crowd_world(tmp_path), 0)
    judged, stalls = _record_and_compare(w, 300, 12)
    assert stalls > 200 and judged == 300 * CROWD


def test_random_moves_near_walls_and_robots_agree_with_pymunk(tmp_path):
    """Robots scattered anywhere (overlapping each other, inside walls), random moves."""
    w = world_mod.load(_crowd_world(tmp_path), 0)
    ph = w.physics
    rng = np.random.default_rng(2)
    stalls = 0
    for _ in range(200):
        old = np.column_stack([rng.uniform(-3.2, 3.2, CROWD), rng.uniform(-3.2, 3.2, CROWD),
                               rng.uniform(-np.pi, np.pi, CROWD)])  # fmt: skip
        new = old + rng.normal(0.0, 0.1, old.shape)
        ph.narrow = "pymunk"
        want = ph.move(old, new)
        ph.narrow = "compiled"
        got = ph.move(old, new)
        assert np.array_equal(got[1], want[1]) and np.array_equal(got[0], want[0])
        stalls += int(want[1].sum())
    assert 0.2 * 200 * CROWD < stalls < 0.95 * 200 * CROWD


@pytest.mark.parametrize("speed", [0.5, 2.0, 10.0, 50.0])
def test_no_robot_crosses_a_thin_wall_at_any_speed(tmp_path, speed):
    """Driven straight at the 1-mm wall from 1 m away, a robot stalls before it, and stays."""
    w = world_mod.load(_crowd_world(tmp_path), 0)
    w.quit_time = 0.0
    w.set_pose("r0", -2.0, 0.5, 0.0)
    for name in w.robots:
        w.set_speed(name, 0.0, 0.0, 0.0)
    w.set_speed("r0", speed, 0.0, 0.0)
    i = w.robot("r0").slot
    for _ in range(int(40 / speed) + 20):
        before = w.poses[i].copy()
        w.step()
        assert w.poses[i, 0] < -1.0  # never past the wall's plane
        if w.drive.stall[i]:
            assert np.array_equal(w.poses[i], before)  # a stalled robot stays put
    assert w.drive.stall[i] and w.drive.collisions[i] > 0


def test_a_turn_is_the_remainder_pymunk_s_loop_took():
    """``contact.turn`` is ``math.remainder(x, tau)`` bit for bit over every change of heading
    a step can make (both headings in [-pi, pi]), ties and the wrap at pi included."""
    import math

    from zenstage.server.sim import contact

    rng = np.random.default_rng(9)
    xs = np.concatenate([rng.uniform(-2 * np.pi, 2 * np.pi, 20_000),
                         [0.0, -0.0, np.pi, -np.pi, 2 * np.pi, -2 * np.pi, 1e-300]])  # fmt: skip
    for x in xs:
        assert contact.turn(float(x)) == math.remainder(float(x), math.tau), x
