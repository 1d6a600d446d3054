"""Generated arenas (``families.py``, family ``arena``): an open arena like S3, boxes and
octagonal pillars, maybe a partition wall, and the blue block carrying the goal zone, each
re-placed from the seed at every reset (``place_random``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .pieces import (
    PLACE_CLEARANCE_M,
    SIZE_STEP_M,
    WALL_HEIGHT_M,
    WALL_THICKNESS_M,
    Draw,
    load_candidate,
    route_m,
)
from .pieces import number as _n
from .pieces import rule as _rule
from .pieces import snap as _q
from .pieces import uniform as _uniform
from .pieces import wall as _wall

#: [chosen] Width and height of the arena between its walls' centre lines (m), each, in 0.5 m
#: steps (S3: 12 x 12 m).
ARENA_SIDE_M = (9.0, 15.0)
ARENA_SIDE_STEP_M = 0.5
#: [chosen] Obstacles (S3: 10), and the chance that one is an octagonal pillar (S3: 4 of 10).
OBSTACLES = (6, 14)
PILLAR_SHARE = 0.4
#: [chosen] Box length and width (m; width at most the length), pillar width across the flats
#: (m); every size in SIZE_STEP_M steps (S3: boxes 0.5-2.0 m, pillars 0.5-1.0 m).
BOX_LENGTH_M = (0.4, 2.0)
BOX_WIDTH_M = (0.3, 1.0)
OCTAGON_WIDTH_M = (0.4, 1.2)
#: [chosen] Chance of a partition wall: it stands out from one side wall across this share of
#: the arena, at this share along that wall (in 0.05 steps), leaving an open end.
PARTITION_CHANCE = 0.5
PARTITION_SPAN = (0.4, 0.7)
PARTITION_AT = (0.35, 0.65)
#: [chosen] Redraw an arena whose models' bounding discs, grown by half place_clearance,
#: cover more than this share of its floor (a layout would be slow or impossible to find).
ARENA_MAX_FILL = 0.3
#: [chosen] Seeds an arena must lay out for (0, 1, ...; seed 0's layout is the one written).
ARENA_CHECK_SEEDS = 4
#: S3's value: each place_random box is the arena's inside shrunk by the model's bounding
#: radius plus this margin (m).
PLACE_MARGIN_M = 0.45
#: S3's target: a 0.4 m blue block, 0.5 m high, with a 1.1 m goal zone on it.
BLOCK_SIDE_M = 0.4
GOAL_ZONE_M = 1.1
#: The P3-DX's bounding radius about its pose (m), rounded up: its octagon reaches 0.275 m.
ROBOT_RADIUS_M = 0.3
#: S3's obstacle colours (none of them blue).
OBSTACLE_COLORS = (
    "gray50", "tan", "sienna", "khaki", "DarkOliveGreen", "peru", "gray60", "tan4", "gray40",
    "DarkKhaki",
)  # fmt: skip
#: The octagon of S3's pillar: its flats span the model's size.
_OCTAGON = 0.20711


_OBSTACLE_DEFINES = """define obstacle model
(
  color "gray50"
  obstacle_return 1
  ranger_return 1
  blob_return 1        # opaque to the blobfinder: it can hide the block
  gui_nose 0
  gui_move 1
  gui_outline 0
  fiducial_return 0
  gripper_return 0
)

# a box is the default square body scaled to `size`; a pillar is an octagon (a coarse
# cylinder) whose flat sides span `size`
define box obstacle ( )
define pillar obstacle
(
  block
  (
    points 8
    point[0] [  0.5     -0.20711 ]
    point[1] [  0.5      0.20711 ]
    point[2] [  0.20711  0.5     ]
    point[3] [ -0.20711  0.5     ]
    point[4] [ -0.5      0.20711 ]
    point[5] [ -0.5     -0.20711 ]
    point[6] [ -0.20711 -0.5     ]
    point[7] [  0.20711 -0.5     ]
    z [ 0 1 ]
  )
)

# the target: a blue block the robot must reach
define target model
(
  color "blue"
  size [ 0.4 0.4 0.5 ]
  obstacle_return 1    # it is solid: touching it is a collision
  ranger_return 1
  blob_return 1        # the blobfinder's "blue" channel sees it
  stack_children 0     # its goal zone lies on the floor, not on the block's top
  gui_nose 0
  gui_move 1
  gui_outline 0
  fiducial_return 0
  gripper_return 0
)
"""


@dataclass
class _Thing:
    name: str
    kind: str  # box, pillar, target, p3dx
    size: tuple[float, float]
    color: str | None
    radius: float  # bounding radius about its pose (m)
    box: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)  # its place_random box
    pose: tuple[float, float, float] = (0.0, 0.0, 0.0)  # x, y, heading (deg), once laid out


def draw_arena(rng: np.random.Generator) -> tuple[Draw, list[_Thing]]:
    """One arena from ``rng`` (unchecked; the models at the centres of their boxes)."""
    t = WALL_THICKNESS_M
    w = _uniform(rng, ARENA_SIDE_M, ARENA_SIDE_STEP_M)
    hgt = _uniform(rng, ARENA_SIDE_M, ARENA_SIDE_STEP_M)
    n = int(rng.integers(OBSTACLES[0], OBSTACLES[1] + 1))
    things: list[_Thing] = []
    nb = no = 0
    for _ in range(n):
        color = OBSTACLE_COLORS[int(rng.integers(len(OBSTACLE_COLORS)))]
        if rng.random() < PILLAR_SHARE:
            no += 1
            d = _uniform(rng, OCTAGON_WIDTH_M, SIZE_STEP_M)
            r = d * math.hypot(0.5, _OCTAGON)
            things.append(_Thing(f"o{no}", "pillar", (d, d), color, r))
        else:
            nb += 1
            ln = _uniform(rng, BOX_LENGTH_M, SIZE_STEP_M)
            wd = _uniform(rng, (BOX_WIDTH_M[0], min(BOX_WIDTH_M[1], ln)), SIZE_STEP_M)
            things.append(_Thing(f"b{nb}", "box", (ln, wd), color, math.hypot(ln, wd) / 2))
    things.append(_Thing("block", "target", (BLOCK_SIDE_M,) * 2, None, GOAL_ZONE_M / math.sqrt(2)))
    things.append(_Thing("r0", "p3dx", (0.44, 0.38), None, ROBOT_RADIUS_M))
    partition = None
    if rng.random() < PARTITION_CHANCE:
        side = ("south", "north", "west", "east")[int(rng.integers(4))]
        span = _q(rng.uniform(*PARTITION_SPAN), 0.05)
        at = _q(rng.uniform(*PARTITION_AT), 0.05)
        partition = (side, span, at)
    for th in things:  # S3's rule: the inside shrunk by the bounding radius + PLACE_MARGIN_M
        m = math.ceil((t / 2 + th.radius + PLACE_MARGIN_M) * 100) / 100
        th.box = (m, m, round(w - m, 6), round(hgt - m, 6))
        th.pose = ((th.box[0] + th.box[2]) / 2, (th.box[1] + th.box[3]) / 2, 0.0)
    describe = [
        f"arena {_n(w)} x {_n(hgt)} m; obstacles {n}: {nb} boxes, {no} octagonal pillars",
        *[
            f"  {th.name} {th.kind} {_n(th.size[0])} x {_n(th.size[1])} m {th.color}"
            for th in things[:n]
        ],
        "partition: none"
        if partition is None
        else f"partition: from the {partition[0]} wall across {partition[1]:.0%} of the arena, "
        f"at {partition[2]:.0%} along it",
    ]
    return Draw("arena", "", describe, (w, hgt), (w / 2, hgt / 2), {"partition": partition}), things


def _arena_body(d: Draw, things: list[_Thing]) -> str:
    t, h = WALL_THICKNESS_M, WALL_HEIGHT_M
    w, hgt = d.size
    lines = [
        _rule("obstacle kinds (as s3.world)"),
        _OBSTACLE_DEFINES,
        _rule("arena walls"),
        _wall(-t / 2, -t / 2, w + t / 2, t / 2, "south"),
        _wall(-t / 2, hgt - t / 2, w + t / 2, hgt + t / 2, "north"),
        _wall(-t / 2, t / 2, t / 2, hgt - t / 2, "west"),
        _wall(w - t / 2, t / 2, w + t / 2, hgt - t / 2, "east"),
    ]
    part = d.notes["partition"]
    if part is not None:
        side, span, at = part
        if side in ("south", "north"):
            x, ln = _q(at * w, 0.01), _q(span * hgt, 0.01)
            y0, y1 = (t / 2, t / 2 + ln) if side == "south" else (hgt - t / 2 - ln, hgt - t / 2)
            wall = _wall(x - t / 2, y0, x + t / 2, y1, f"partition from the {side} wall")
        else:
            y, ln = _q(at * hgt, 0.01), _q(span * w, 0.01)
            x0, x1 = (t / 2, t / 2 + ln) if side == "west" else (w - t / 2 - ln, w - t / 2)
            wall = _wall(x0, y - t / 2, x1, y + t / 2, f"partition from the {side} wall")
        lines.append(wall.replace("wall( ", 'wall( name "partition" ', 1))
    lines += ["", _rule("obstacles (poses: zenstage's layout for seed 0)")]

    def head(th: _Thing) -> str:
        x, y, a = th.pose
        box = " ".join(_n(v) for v in th.box)
        return f'name "{th.name}" pose [ {_n(x)} {_n(y)} 0 {_n(a)} ]', f"place_random [ {box} ]"

    for th in things:
        if th.kind not in ("box", "pillar"):
            continue
        named, placed = head(th)
        pad = " " * (len(th.kind) + 2)
        lines += [
            f"{th.kind}( {named} size [ {_n(th.size[0])} {_n(th.size[1])} {_n(h)} ] "
            f'color "{th.color}"',
            f"{pad}{placed} )",
        ]
    block = next(th for th in things if th.kind == "target")
    robot = next(th for th in things if th.kind == "p3dx")
    named, placed = head(block)
    lines += [
        "",
        _rule("the target and its goal zone (as s3.world)"),
        "target",
        "(",
        f"  {named}",
        f"  {placed}",
        f'  finish( name "goal" pose [ 0 0 0 0 ] size [ {_n(GOAL_ZONE_M)} {_n(GOAL_ZONE_M)} '
        "0.01 ] )",
        ")",
        "",
        _rule("robot"),
    ]
    named, placed = head(robot)
    lines.append(f"p3dx( {named} {placed} )")
    return "\n".join(lines) + "\n"


def _arena_fill(d: Draw, things: list[_Thing]) -> float:
    w, hgt = d.size
    area = (w - WALL_THICKNESS_M) * (hgt - WALL_THICKNESS_M)
    return sum(math.pi * (th.radius + PLACE_CLEARANCE_M / 2) ** 2 for th in things) / area


def check_arena(d: Draw, things: list[_Thing], tmp: str) -> str | None:
    from ...server.sim.worldfile import WorldFileError

    fill = _arena_fill(d, things)
    if fill > ARENA_MAX_FILL:
        return f"too full ({fill:.0%} > {ARENA_MAX_FILL:.0%})"
    d.body = _arena_body(d, things)
    try:
        w = load_candidate(
            d.body, tmp, place=True
        )  # seed 0: re-placed, every goal reachable (placement.py)
        for seed in range(1, ARENA_CHECK_SEEDS):
            w.sensing = False
            w.reset(seed)
        w.reset(0)
    except WorldFileError:
        return "no layout for one of the check seeds"
    dist = route_m(w)
    if not math.isfinite(dist):
        return "the goal cannot be reached at seed 0"
    for th in things:  # write seed 0's layout as the poses Stage shows
        m = w.by_name[th.name]
        x, y, a = w.global_pose(m) if th.kind != "p3dx" else tuple(w.poses[0])
        th.pose = (_q(x, 0.001), _q(y, 0.001), _q(math.degrees(a), 0.1))
    d.body = _arena_body(d, things)
    d.notes["route_m"] = dist
    d.notes["fill"] = fill
    return None
