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
ranges of ``maze.py``, ``arena.py`` and ``pieces.py`` (each marked [chosen] or taken from
S1-S3). Every draw is checked with the project's own tools: ``server/sim/world.py`` loads it (no
warning), ``server/sim/placement.py`` lays out an arena for a few seeds, and
``client/ltl/route.py``'s ``Route`` over the physics' clearance grid must give a finite distance
from the start to the goal along a corridor wide enough for the Pioneer. A draw that fails is
redrawn from the same Generator, so a seed always gives the same bytes. Each file's header
states the family, the seed, the drawn values and the command that made it.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

import numpy as np

from ..common import EXIT_USER_ERROR, ROOT, WORLDS
from .arena import ARENA_CHECK_SEEDS, OBSTACLES, check_arena, draw_arena
from .maze import DOOR_WIDTH_M, ROOM_SIZE_M, ROUTE_ROOMS, check_maze, draw_maze
from .pieces import PASS_CLEARANCE_M, Draw, WorldGenError, preamble
from .pieces import number as _n

#: What ``families.X`` offers: the command's parts, and the ranges a test checks draws against
#: (each family's ranges are beside its drawing, in ``maze.py`` and ``arena.py``).
__all__ = [
    "DOOR_WIDTH_M",
    "FAMILIES",
    "OBSTACLES",
    "PASS_CLEARANCE_M",
    "ROOM_SIZE_M",
    "ROUTE_ROOMS",
    "Draw",
    "WorldGenError",
    "command",
    "draw_checked",
    "file_name",
    "generate",
    "main",
    "world_text",
]

FAMILIES = ("maze", "arena")
#: [chosen] Draws tried for one seed before giving up (an error: the ranges cannot be met).
MAX_DRAWS = 50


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
                why = check_maze(d, tmp)
            else:
                d, things = draw_arena(rng)
                why = check_arena(d, things, tmp)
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
        "bytes. The generator and its ranges: tools/worldgen/; the families: worlds/README.md.",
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
        f"  through cells more than {_n(PASS_CLEARANCE_M)} m from any edge (client/ltl/route.py"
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
    return header + preamble(_include_dir(out_dir), arena) + window + d.body.lstrip("\n")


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
    """The ``zenstage worldgen`` entry (options from commands.py)."""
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
