"""Generated test worlds: seeded Pioneer mazes and arenas (``zenstage worldgen``).

    zenstage worldgen --family maze|arena --seed N [--count K] --out DIR

writes ``DIR/FAMILY-00.world`` ... ``FAMILY-(K-1).world`` from seeds N, N + 1, ... Each file is
a Stage world for the bundled ``p3dx`` (``worlds/pioneer.inc``) built from ``worlds/map.inc``'s
``wall``, ``marker`` and ``finish``, in one of two families:

- ``maze``: a grid of square rooms like S1/S2. A route of rooms leads from the robot ``r0`` in
  the first room to a ``finish`` zone in the last, through doors near a room corner, each
  marked by a blue panel on the wall face of the room before it (worlds/README.md, "Marker
  placement": the gap g > m D / t, so no ray from the room after reaches the panel's end
  face). Dead-end rooms hang behind unmarked doors; square pillars stand in some rooms.
- ``arena``: an open arena like S3: boxes and octagonal pillars, maybe a partition wall, and
  the blue block carrying its goal zone. Decision (S3's protocol): the obstacles, the block and
  the robot have ``place_random`` boxes, so every reset re-places them from its seed, and the
  experiment's pair seed gives both modes of a pair one layout. What a world fixes is its
  size, its partition and its obstacles' number, shapes, sizes and colours. The poses written
  in the file (which Stage, having no place_random, shows) are zenstage's layout for seed 0.

Every random choice comes from one ``numpy`` Generator seeded with the world's seed, from the
ranges below (each marked [chosen] or taken from S1-S3). Every draw is checked with the
project's own tools: ``server/world.py`` loads it (no warning), ``server/placement.py`` lays
out an arena for a few seeds, and ``tools/route.py``'s ``Route`` over the physics' clearance
grid must give a finite distance from the start to the goal along a corridor wide enough for
the Pioneer. A draw that fails is redrawn from the same Generator, so a seed always gives the
same bytes. Each file's header states the family, the seed, the drawn values and the command
that made it.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .common import EXIT_USER_ERROR, ROOT, WORLDS, UserError

FAMILIES = ("maze", "arena")

# ---- shared ------------------------------------------------------------------------------
#: Walls as in S1-S3: 0.5 m high, 0.1 m thick (m).
WALL_HEIGHT_M = 0.5
WALL_THICKNESS_M = 0.1
#: The bundled worlds' settings: the transfer paper's fail limit (s), the step (ms), the
#: raster resolution (m).
QUIT_TIME_S = 900
INTERVAL_SIM_MS = 100
RESOLUTION_M = 0.02
#: [chosen] A draw is reachable when Route finds a path whose cells all have more than this
#: clearance (m) to every static edge: the P3-DX's half width (0.19 m) plus 0.06 m, so the
#: route is a corridor at least 0.5 m wide (the clearance grid is already two cells
#: conservative).
PASS_CLEARANCE_M = 0.25
#: [chosen] Draws tried for one seed before giving up (an error: the ranges cannot be met).
MAX_DRAWS = 50

# ---- maze (S1/S2's style) ------------------------------------------------------------------
#: [chosen] Side of the square rooms (m), one per world, drawn in 0.1 m steps (S1/S2: 4 m).
ROOM_SIZE_M = (3.5, 4.5)
ROOM_SIZE_STEP_M = 0.1
#: [chosen] Rooms on the route, the start's and the goal's included (S1: 5, S2: 8).
ROUTE_ROOMS = (3, 9)
#: [chosen] Rooms a grid has across and up, each; a grid has at most GRID_SPARE_ROOMS rooms
#: beyond the route (dead ends or closed rooms).
GRID_SIDE_ROOMS = (2, 4)
GRID_SPARE_ROOMS = 3
#: [chosen] Door width (m), per door (S1/S2: 1.2 m; the P3-DX is 0.38 m wide).
DOOR_WIDTH_M = (1.1, 1.4)
#: [chosen] From the inner face of the wall at the door's corner to the door (m) (S1/S2: 0.35).
DOOR_CORNER_M = (0.3, 0.5)
#: S1/S2's markers: a blue panel 0.6 m long and 1 cm thick, 0.15 m from its door's jamb.
MARKER_LENGTH_M = 0.6
MARKER_THICKNESS_M = 0.01
MARKER_GAP_M = 0.15
#: [chosen] Dead-end rooms behind unmarked doors, off route rooms other than the goal's (S2: 1).
DEAD_ENDS = (0, 2)
#: [chosen] Chance that a route room other than the first and the last has a square pillar,
#: its side (m), and how far its centre may lie from the room's centre (m) (S2: 0.6-0.8 m
#: pillars in 3 of 8 rooms, 0-0.8 m off centre).
PILLAR_CHANCE = 0.4
PILLAR_SIDE_M = (0.5, 0.9)
PILLAR_OFFSET_M = 0.5
#: [chosen] The start lies at least this far from the first room's wall faces (m); its heading
#: is drawn in 5 degree steps.
START_MARGIN_M = 0.8
START_HEADING_STEP_DEG = 5
#: S2's finish zone: the last room's inside less this margin on every side (m).
GOAL_MARGIN_M = 0.45

# ---- arena (S3's style) --------------------------------------------------------------------
#: [chosen] Width and height of the arena between its walls' centre lines (m), each, in 0.5 m
#: steps (S3: 12 x 12 m).
ARENA_SIDE_M = (9.0, 15.0)
ARENA_SIDE_STEP_M = 0.5
#: [chosen] Obstacles (S3: 10), and the chance that one is an octagonal pillar (S3: 4 of 10).
OBSTACLES = (6, 14)
PILLAR_SHARE = 0.4
#: [chosen] Box length and width (m; width at most the length), pillar width across the flats
#: (m); every size in 0.05 m steps (S3: boxes 0.5-2.0 m, pillars 0.5-1.0 m).
BOX_LENGTH_M = (0.4, 2.0)
BOX_WIDTH_M = (0.3, 1.0)
OCTAGON_WIDTH_M = (0.4, 1.2)
SIZE_STEP_M = 0.05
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
#: S3's values: the gap between re-placed models (m); each place_random box is the arena's
#: inside shrunk by the model's bounding radius plus this margin (m).
PLACE_CLEARANCE_M = 0.4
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


class WorldGenError(UserError):
    """Bad options, or a seed whose draws never pass the checks: one line for the user."""


def _q(x: float, step: float) -> float:
    """x on a grid of ``step`` (a float without binary noise: 0.1 steps print as 0.1)."""
    return round(round(x / step) * step, 6)


def _n(v: float) -> str:
    """A number as the files write it: at most 4 decimals, no trailing zeros, no -0."""
    v = round(float(v), 4) + 0.0
    return f"{v:.4f}".rstrip("0").rstrip(".")


def _rule(title: str) -> str:
    """A section line of a world file: ``# ---- title ------``, 96 characters."""
    return f"# ---- {title} ".ljust(96, "-")


def _uniform(rng: np.random.Generator, lo_hi: tuple[float, float], step: float) -> float:
    return _q(rng.uniform(*lo_hi), step)


@dataclass
class Draw:
    """One drawn world: its models (the text below the header), its description, its checks."""

    family: str
    body: str
    describe: list[str]
    size: tuple[float, float]  # the world's extent (m), for the window
    centre: tuple[float, float]
    notes: dict = field(default_factory=dict)  # the checks' findings, for the header


# ==========================================================================================
# Mazes
# ==========================================================================================
_SIDES = {(1, 0): "east", (-1, 0): "west", (0, 1): "north", (0, -1): "south"}


@dataclass
class _Door:
    name: str
    a: tuple[int, int]  # the room before the door (column, row)
    b: tuple[int, int]  # the room after it
    width: float
    corner: int  # 0: near the wall's low end (south / west), 1: its high end
    offset: float
    marker: str | None  # its marker's name, None for an unmarked door
    line: tuple[str, int] = ("", 0)  # "v" (x = index * S) or "h" (y = index * S)
    opening: tuple[float, float] = (0.0, 0.0)  # along the line (m)


def _route(rng: np.random.Generator, cols: int, rows: int, n: int) -> list[tuple[int, int]]:
    """A self-avoiding walk of n rooms on the grid (randomised depth-first search)."""
    cells = [(i, j) for i in range(cols) for j in range(rows)]

    def extend(path: list[tuple[int, int]]) -> bool:
        if len(path) == n:
            return True
        i, j = path[-1]
        steps = list(_SIDES)
        for k in rng.permutation(len(steps)):
            di, dj = steps[int(k)]
            c = (i + di, j + dj)
            if 0 <= c[0] < cols and 0 <= c[1] < rows and c not in path:
                path.append(c)
                if extend(path):
                    return True
                path.pop()
        return False

    for k in rng.permutation(len(cells)):
        path = [cells[int(k)]]
        if extend(path):
            return path
    raise AssertionError(f"no route of {n} rooms on a {cols} x {rows} grid")  # pragma: no cover


def _place_door(d: _Door, s: float) -> None:
    """Where door ``d`` opens: its wall line and its interval along that line."""
    (i, j), (k, m) = d.a, d.b
    t = WALL_THICKNESS_M
    if k != i:  # a vertical wall x = max(i, k) * S, along the row j
        d.line = ("v", max(i, k))
        lo, hi = j * s + t / 2, (j + 1) * s - t / 2
    else:
        d.line = ("h", max(j, m))
        lo, hi = i * s + t / 2, (i + 1) * s - t / 2
    if d.corner == 0:
        d.opening = (round(lo + d.offset, 6), round(lo + d.offset + d.width, 6))
    else:
        d.opening = (round(hi - d.offset - d.width, 6), round(hi - d.offset, 6))


def _marker_line(d: _Door, s: float) -> str:
    """The door's marker: flush on the wall face of the room before it, on the wall's long side
    beyond the door, MARKER_GAP_M from the jamb."""
    t, mt, ml, g = WALL_THICKNESS_M, MARKER_THICKNESS_M, MARKER_LENGTH_M, MARKER_GAP_M
    # worlds/README.md, "Marker placement": a ray through the door climbs at least t / D across
    # the wall, reaching the panel's end face needs at most m / g
    assert g > mt * d.width / t, (d.name, g, mt * d.width / t)
    kind, idx = d.line
    c = idx * s
    away = 1.0 if (d.a[0] if kind == "v" else d.a[1]) >= idx else -1.0  # side of the room before
    across = c + away * (t / 2 + mt / 2)
    lo, hi = d.opening
    along = hi + g + ml / 2 if d.corner == 0 else lo - g - ml / 2
    if kind == "v":
        pose, size = (across, along), (mt, ml)
    else:
        pose, size = (along, across), (ml, mt)
    return (
        f'marker( name "{d.marker}" pose [ {_n(pose[0])} {_n(pose[1])} 0 0 ] '
        f"size [ {_n(size[0])} {_n(size[1])} {_n(WALL_HEIGHT_M)} ] )"
    )


def _pieces(lo: float, hi: float, holes: list[tuple[float, float]]) -> list[tuple[float, float]]:
    out, at = [], lo
    for a, b in sorted(holes):
        if a > at + 1e-9:
            out.append((at, a))
        at = max(at, b)
    if hi > at + 1e-9:
        out.append((at, hi))
    return out


def _wall(x0: float, y0: float, x1: float, y1: float, note: str = "") -> str:
    """A wall piece covering the rectangle [x0, x1] x [y0, y1]."""
    line = (
        f"wall( pose [ {_n((x0 + x1) / 2)} {_n((y0 + y1) / 2)} 0 0 ] "
        f"size [ {_n(x1 - x0)} {_n(y1 - y0)} {_n(WALL_HEIGHT_M)} ] )"
    )
    return line + (f"   # {note}" if note else "")


def _sketch(cols: int, rows: int, label: dict, doors: list[_Door]) -> list[str]:
    """The grid in text, north up: rooms by label, a gap where a door is."""
    gaps_v = {(d.line[1], d.a[1]) for d in doors if d.line[0] == "v"}
    gaps_h = {(d.line[1], d.a[0]) for d in doors if d.line[0] == "h"}

    def hline(j: int) -> str:
        return "+" + "+".join("-   -" if (j, i) in gaps_h else "-----" for i in range(cols)) + "+"

    out = [hline(rows)]
    for j in range(rows - 1, -1, -1):
        row = ""
        for i in range(cols + 1):
            row += " " if (i, j) in gaps_v else "|"
            if i < cols:
                row += f"{label.get((i, j), '#'):^5}"
        out += [row, hline(j)]
    return out


def draw_maze(rng: np.random.Generator) -> Draw:
    """One maze from ``rng`` (unchecked)."""
    t, h = WALL_THICKNESS_M, WALL_HEIGHT_M
    n = int(rng.integers(ROUTE_ROOMS[0], ROUTE_ROOMS[1] + 1))
    lo, hi = GRID_SIDE_ROOMS
    shapes = [
        (c, r)
        for c in range(lo, hi + 1)
        for r in range(lo, hi + 1)
        if n <= c * r <= n + GRID_SPARE_ROOMS
    ]
    cols, rows = shapes[int(rng.integers(len(shapes)))]
    s = _uniform(rng, ROOM_SIZE_M, ROOM_SIZE_STEP_M)
    route = _route(rng, cols, rows, n)

    def door(name: str, a, b, marker: str | None) -> _Door:
        d = _Door(
            name,
            a,
            b,
            width=_uniform(rng, DOOR_WIDTH_M, 0.01),
            corner=int(rng.integers(2)),
            offset=_uniform(rng, DOOR_CORNER_M, 0.01),
            marker=marker,
        )
        _place_door(d, s)
        return d

    pairs = zip(route[:-1], route[1:], strict=True)
    doors = [door(f"d{k + 1}", a, b, f"m{k + 1}") for k, (a, b) in enumerate(pairs)]
    # dead ends: off-route rooms beside a route room other than the goal's
    hosts: dict[tuple[int, int], list[tuple[int, int]]] = {}
    for p in route[:-1]:
        for di, dj in _SIDES:
            c = (p[0] + di, p[1] + dj)
            if 0 <= c[0] < cols and 0 <= c[1] < rows and c not in route:
                hosts.setdefault(c, []).append(p)
    spare = sorted(hosts)
    k_dead = int(rng.integers(DEAD_ENDS[0], min(DEAD_ENDS[1], len(spare)) + 1))
    dead = [spare[int(i)] for i in rng.choice(len(spare), k_dead, replace=False)] if k_dead else []
    for q, c in enumerate(dead):
        host = hosts[c][int(rng.integers(len(hosts[c])))]
        doors.append(door(f"e{q + 1}", host, c, None))
    label = {c: f"R{k + 1}" for k, c in enumerate(route)}
    label.update({c: f"D{q + 1}" for q, c in enumerate(dead)})

    def room_name(c) -> str:
        return label[c]

    # pillars in the middle route rooms
    pillars = []
    for c in route[1:-1]:
        if rng.random() < PILLAR_CHANCE:
            side = _uniform(rng, PILLAR_SIDE_M, SIZE_STEP_M)
            off = [_q(rng.uniform(-PILLAR_OFFSET_M, PILLAR_OFFSET_M), 0.01) for _ in range(2)]
            x, y = (c[0] + 0.5) * s + off[0], (c[1] + 0.5) * s + off[1]
            pillars.append((f"p{len(pillars) + 1}", c, x, y, side))
    # the start, in the first room
    c0 = route[0]
    m = t / 2 + START_MARGIN_M
    sx = _q(rng.uniform(c0[0] * s + m, (c0[0] + 1) * s - m), 0.01)
    sy = _q(rng.uniform(c0[1] * s + m, (c0[1] + 1) * s - m), 0.01)
    heading = int(rng.integers(360 // START_HEADING_STEP_DEG)) * START_HEADING_STEP_DEG
    # the finish zone: the last room's inside less GOAL_MARGIN_M
    cg = route[-1]
    zone = round(s - t - 2 * GOAL_MARGIN_M, 6)
    gx, gy = (cg[0] + 0.5) * s, (cg[1] + 0.5) * s

    # ---- the text ----
    width, height = cols * s, rows * s
    lines = [_rule(f"walls: a {cols} x {rows} grid of {_n(s)} m rooms")]
    for j in range(rows + 1):  # horizontal lines, the whole width
        y = j * s
        holes = [d.opening for d in doors if d.line == ("h", j)]
        notes = [
            f"{d.name} {room_name(d.a)}->{room_name(d.b)} x {_n(d.opening[0])}..{_n(d.opening[1])}"
            for d in doors
            if d.line == ("h", j)
        ]
        lines.append(f"# y = {_n(y)}" + (": " + ", ".join(notes) if notes else ""))
        for a, b in _pieces(-t / 2, width + t / 2, holes):
            lines.append(_wall(a, y - t / 2, b, y + t / 2))
    for i in range(cols + 1):  # vertical lines, room by room between the horizontal walls
        x = i * s
        notes = [
            f"{d.name} {room_name(d.a)}->{room_name(d.b)} y {_n(d.opening[0])}..{_n(d.opening[1])}"
            for d in doors
            if d.line == ("v", i)
        ]
        lines.append(f"# x = {_n(x)}" + (": " + ", ".join(notes) if notes else ""))
        for j in range(rows):
            holes = [d.opening for d in doors if d.line == ("v", i) and d.a[1] == j]
            for a, b in _pieces(j * s + t / 2, (j + 1) * s - t / 2, holes):
                lines.append(_wall(x - t / 2, a, x + t / 2, b))
    if pillars:
        lines += ["", _rule("pillars")]
        for name, c, x, y, side in pillars:
            lines.append(
                f'wall( name "{name}" pose [ {_n(x)} {_n(y)} 0 0 ] size [ {_n(side)} {_n(side)} '
                f'{_n(h)} ] color "gray50" )   # in {room_name(c)}'
            )
    lines += ["", _rule("door markers: on the wall face of the room before the door")]
    for d in doors:
        if d.marker:
            lines.append(_marker_line(d, s) + f"   # in {room_name(d.a)}, beside {d.name}")
    lines += [
        "",
        _rule("finish"),
        f'finish( name "finish" pose [ {_n(gx)} {_n(gy)} 0 0 ] size [ {_n(zone)} {_n(zone)} '
        f"0.01 ] )   # in {room_name(cg)}",
        "",
        _rule("robot"),
        f'p3dx( name "r0" pose [ {_n(sx)} {_n(sy)} 0 {heading} ] )   # in {room_name(c0)}',
    ]

    def where(d: _Door) -> str:
        side = _SIDES[(d.b[0] - d.a[0], d.b[1] - d.a[1])]
        end = (("south", "north") if d.line[0] == "v" else ("west", "east"))[d.corner]
        return (
            f"{d.name} {room_name(d.a)}->{room_name(d.b)} {side}, {_n(d.width)} m wide, "
            f"{_n(d.offset)} m from the {end} corner"
        )

    describe = [
        f"route rooms {n}; grid {cols} x {rows} ({_n(width)} x {_n(height)} m); rooms "
        f"{_n(s)} x {_n(s)} m",
        *_sketch(cols, rows, label, doors),
        "(Rn = route room n, Dn = dead end n, # = closed room; a gap in a wall is a door)",
        "marked doors (dN, its marker mN in the room before it):",
        *[f"  {where(d)}" for d in doors if d.marker],
        f"dead ends {len(dead)}" + (", behind unmarked doors:" if dead else ""),
        *[f"  {where(d)}" for d in doors if not d.marker],
        f"pillars {len(pillars)}" + (": " if pillars else "")
        + ", ".join(f"{nm} in {room_name(c)} {_n(sd)} m square at ({_n(x)}, {_n(y)})"
                    for nm, c, x, y, sd in pillars),
        f"start r0 in {room_name(c0)} at ({_n(sx)}, {_n(sy)}) heading {heading} deg; finish zone "
        f"{_n(zone)} x {_n(zone)} m in {room_name(cg)}",
    ]  # fmt: skip
    return Draw("maze", "\n".join(lines) + "\n", describe, (width, height), (width / 2, height / 2))


# ==========================================================================================
# Arenas
# ==========================================================================================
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


# ==========================================================================================
# Checks, the file, the command
# ==========================================================================================
def _load(body: str, tmp: str, place: bool):
    """The world of a body, through a file in ``tmp`` with absolute includes (as the final
    file's, which differ only in comments and in how the includes are named)."""
    from ..server import world as world_mod

    path = os.path.join(tmp, "candidate.world")
    Path(path).write_text(_preamble(WORLDS, place) + body, encoding="utf-8")
    w = world_mod.load(path, 0)
    if w.wf.warnings:
        raise AssertionError(f"a generated world warns: {w.wf.warnings[0]}")  # a bug here
    return w


def _route_m(world) -> float:
    """Route's distance (m) from r0 to the goal along a PASS_CLEARANCE_M corridor (inf: none)."""
    from .route import Route

    try:
        route = Route(world, clearance=PASS_CLEARANCE_M)
    except ValueError:  # no free cell in the goal zone
        return math.inf
    x, y = world.poses[0, :2]
    return route.remaining(float(x), float(y))


def _check_maze(d: Draw, tmp: str) -> str | None:
    w = _load(d.body, tmp, place=False)
    dist = _route_m(w)
    if not math.isfinite(dist):
        return "the goal cannot be reached"
    d.notes["route_m"] = dist
    return None


def _check_arena(d: Draw, things: list[_Thing], tmp: str) -> str | None:
    from ..server.worldfile import WorldFileError

    fill = _arena_fill(d, things)
    if fill > ARENA_MAX_FILL:
        return f"too full ({fill:.0%} > {ARENA_MAX_FILL:.0%})"
    d.body = _arena_body(d, things)
    try:
        w = _load(d.body, tmp, place=True)  # seed 0: re-placed, every goal reachable (placement.py)
        for seed in range(1, ARENA_CHECK_SEEDS):
            w.sensing = False
            w.reset(seed)
        w.reset(0)
    except WorldFileError:
        return "no layout for one of the check seeds"
    dist = _route_m(w)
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


def draw_checked(family: str, seed: int) -> Draw:
    """The world of ``family`` for ``seed``: draws from one Generator until one passes."""
    if family not in FAMILIES:
        raise WorldGenError(f"unknown family {family!r} (known: {', '.join(FAMILIES)})")
    rng = np.random.default_rng(seed)
    rejected: list[str] = []
    with tempfile.TemporaryDirectory(prefix="zenstage-worldgen-") as tmp:
        for _ in range(MAX_DRAWS):
            if family == "maze":
                d = draw_maze(rng)
                why = _check_maze(d, tmp)
            else:
                d, things = draw_arena(rng)
                why = _check_arena(d, things, tmp)
            if why is None:
                d.notes["rejected"] = rejected
                return d
            rejected.append(why)
    raise WorldGenError(f"{family} seed {seed}: no draw passed in {MAX_DRAWS} ({rejected[-1]})")


def _include_dir(out_dir: Path) -> str:
    """How a file in ``out_dir`` names the bundled worlds folder: relative inside the project,
    absolute outside it."""
    out = out_dir.resolve()
    try:
        out.relative_to(ROOT)
    except ValueError:
        return WORLDS.as_posix()
    return Path(os.path.relpath(WORLDS, out)).as_posix()


def _preamble(worlds: Path | str, place: bool) -> str:
    inc = Path(worlds).as_posix() if not isinstance(worlds, str) else worlds
    lines = [
        f'include "{inc}/pioneer.inc"',
        f'include "{inc}/map.inc"',
        "",
        f"quit_time {QUIT_TIME_S}        # the transfer paper's fail limit (s)",
        f"interval_sim {INTERVAL_SIM_MS}     # ms per step",
        f"resolution {_n(RESOLUTION_M)}",
        "speedup -1           # as fast as possible",
        "paused 0",
    ]
    if place:
        lines.append(
            f"place_clearance {_n(PLACE_CLEARANCE_M)}  # zenstage: minimum gap (m) between models "
            "re-placed by place_random"
        )
    return "\n".join(lines) + "\n\n"


def _shown_dir(out_dir: Path) -> str:
    try:
        return out_dir.resolve().relative_to(ROOT).as_posix()
    except ValueError:
        return out_dir.resolve().as_posix()


def command(family: str, seed: int, count: int, out_dir: Path) -> str:
    """The command line that makes these files, as their headers give it."""
    more = f" --count {count}" if count != 1 else ""
    return f"zenstage worldgen --family {family} --seed {seed}{more} --out {_shown_dir(out_dir)}"


def file_name(family: str, index: int) -> str:
    return f"{family}-{index:02d}.world"


def world_text(family: str, seed: int, out_dir: Path, cmd: str, name: str) -> str:
    """The full file for ``seed``, as it is written into ``out_dir`` by ``cmd``."""
    d = draw_checked(family, seed)
    what = {
        "maze": "a maze of rooms with blue door markers, as S1/S2",
        "arena": "an open arena with a blue block among obstacles, as S3",
    }[family]
    rejected = d.notes["rejected"]
    head = [
        f"{name} - a generated Pioneer test world, family {family}:",
        f"{what}.",
        "",
        f"Made by `{cmd}`",
        f"(this file: family {family}, seed {seed}); do not edit: the command makes the same",
        "bytes. The generator and its ranges: tools/families.py; the families: worlds/README.md.",
        "",
        f"Drawn from seed {seed}:",
        *[f"  {x}" for x in d.describe],
    ]
    if family == "arena":
        head += [
            f"  floor covered by the models' bounding discs: {d.notes['fill']:.0%}",
            "Every obstacle, the block (with its goal zone) and the robot are re-placed from the",
            "seed at each reset (place_random, as s3.world); the poses below are zenstage's layout",
            "for seed 0. Fixed here: the arena, the partition and the obstacles' shapes and sizes.",
        ]
    arena = family == "arena"
    seeds = f"; lays out for seeds 0..{ARENA_CHECK_SEEDS - 1}" if arena else ""
    head += [
        f"Checked: loads without warnings{seeds}; the route from r0 to the goal",
        f"  through cells more than {_n(PASS_CLEARANCE_M)} m from any edge (tools/route.py"
        + (", seed 0" if arena else "")
        + f"): {d.notes['route_m']:.1f} m",
        f"  draws rejected before this one: {len(rejected)}"
        + (f" ({'; '.join(rejected)})" if rejected else ""),
        "",
        "Walls 0.5 m high and 0.1 m thick. zenstage extensions: goal (map.inc's finish)"
        + (", place_random," if arena else ";"),
        ("place_clearance; " if arena else "") + "reduce in pioneer.inc.",
    ]
    header = "\n".join(("# " + x).rstrip() for x in head) + "\n\n"
    w, h = d.size
    scale = max(20, int(700 / max(w, h)))
    window = (
        "window\n(\n"
        f"  size [ {int(w * scale) + 100} {int(h * scale) + 100} ]\n"
        f"  scale {scale}            # pixels per metre\n"
        f"  center [ {_n(d.centre[0])} {_n(d.centre[1])} ]\n"
        "  rotate [ 0 0 ]\n  show_data 1\n)\n\n"
    )
    return header + _preamble(_include_dir(out_dir), arena) + window + d.body.lstrip("\n")


def generate(family: str, seed: int, count: int, out_dir: str | Path) -> dict[Path, str]:
    """Each file ``zenstage worldgen`` writes for these options, and its text."""
    out = Path(out_dir)
    if seed < 0:
        raise WorldGenError(f"--seed must be >= 0, got {seed}")
    if count < 1:
        raise WorldGenError(f"--count must be >= 1, got {count}")
    if seed + count > 2**32:
        raise WorldGenError(f"--seed + --count must stay below 2^32, got {seed + count}")
    if count > 100:
        raise WorldGenError(f"--count must be <= 100 (two-digit file names), got {count}")
    cmd = command(family, seed, count, out)
    return {
        out / file_name(family, i): world_text(family, seed + i, out, cmd, file_name(family, i))
        for i in range(count)
    }


def main(args: argparse.Namespace) -> int:
    """The ``zenstage worldgen`` entry (arguments from tools/cli.py)."""
    out = Path(args.out)
    try:
        if not out.is_dir():
            raise WorldGenError(f"--out {out}: no such folder")
        files = generate(args.family, args.seed, args.count, out)
        for path, text in files.items():
            path.write_text(text, encoding="utf-8")
            print(f"wrote {path}")
    except WorldGenError as e:
        print(f"zenstage worldgen: {e}", file=sys.stderr)
        return EXIT_USER_ERROR
    except OSError as e:
        print(f"zenstage worldgen: {out}: {e.strerror or e}", file=sys.stderr)
        return EXIT_USER_ERROR
    return 0
