"""Generated mazes (``families.py``, family ``maze``): a grid of square rooms like S1/S2, a route of
rooms through doors near a corner, each marked by a blue panel, dead ends behind unmarked doors,
pillars in some rooms.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .pieces import (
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


def check_maze(d: Draw, tmp: str) -> str | None:
    w = load_candidate(d.body, tmp, place=False)
    dist = route_m(w)
    if not math.isfinite(dist):
        return "the goal cannot be reached"
    d.notes["route_m"] = dist
    return None
