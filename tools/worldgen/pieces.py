"""What the generated worlds' families share (``families.py``): walls, the bundled settings,
the number format of the files, the preamble, and the checks' world loading and route.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..common import WORLDS, UserError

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
#: [chosen] Pillar and obstacle sizes are drawn in steps of this (m).
SIZE_STEP_M = 0.05
#: S3's value: the gap between re-placed models (m), the arenas' ``place_clearance``.
PLACE_CLEARANCE_M = 0.4


class WorldGenError(UserError):
    """Bad options, or a seed whose draws never pass the checks: one line for the user."""


def snap(x: float, step: float) -> float:
    """x on a grid of ``step`` (a float without binary noise: 0.1 steps print as 0.1)."""
    return round(round(x / step) * step, 6)


def number(v: float) -> str:
    """A number as the files write it: at most 4 decimals, no trailing zeros, no -0."""
    v = round(float(v), 4) + 0.0
    return f"{v:.4f}".rstrip("0").rstrip(".")


def rule(title: str) -> str:
    """A section line of a world file: ``# ---- title ------``, 96 characters."""
    return f"# ---- {title} ".ljust(96, "-")


def uniform(rng: np.random.Generator, lo_hi: tuple[float, float], step: float) -> float:
    return snap(rng.uniform(*lo_hi), step)


@dataclass
class Draw:
    """One drawn world: its models (the text below the header), its description, its checks."""

    family: str
    body: str
    describe: list[str]
    size: tuple[float, float]  # the world's extent (m), for the window
    centre: tuple[float, float]
    notes: dict = field(default_factory=dict)  # the checks' findings, for the header


def wall(x0: float, y0: float, x1: float, y1: float, note: str = "") -> str:
    """A wall piece covering the rectangle [x0, x1] x [y0, y1]."""
    line = (
        f"wall( pose [ {number((x0 + x1) / 2)} {number((y0 + y1) / 2)} 0 0 ] "
        f"size [ {number(x1 - x0)} {number(y1 - y0)} {number(WALL_HEIGHT_M)} ] )"
    )
    return line + (f"   # {note}" if note else "")


def preamble(worlds: Path | str, place: bool) -> str:
    inc = Path(worlds).as_posix() if not isinstance(worlds, str) else worlds
    lines = [
        f'include "{inc}/pioneer.inc"',
        f'include "{inc}/map.inc"',
        "",
        f"quit_time {QUIT_TIME_S}        # the transfer paper's fail limit (s)",
        f"interval_sim {INTERVAL_SIM_MS}     # ms per step",
        f"resolution {number(RESOLUTION_M)}",
        "speedup -1           # as fast as possible",
        "paused 0",
    ]
    if place:
        lines.append(
            f"place_clearance {number(PLACE_CLEARANCE_M)}  # zenstage: minimum gap (m) "
            "between models re-placed by place_random"
        )
    return "\n".join(lines) + "\n\n"


def load_candidate(body: str, tmp: str, place: bool):
    """The world of a body, through a file in ``tmp`` with absolute includes (as the final
    file's, which differ only in comments and in how the includes are named)."""
    from ...server.sim import world as world_mod

    path = os.path.join(tmp, "candidate.world")
    Path(path).write_text(preamble(WORLDS, place) + body, encoding="utf-8")
    w = world_mod.load(path, 0)
    if w.wf.warnings:
        raise AssertionError(f"a generated world warns: {w.wf.warnings[0]}")  # a bug here
    return w


def route_m(world) -> float:
    """Route's distance (m) from r0 to the goal along a PASS_CLEARANCE_M corridor (inf: none)."""
    from ...client.ltl.route import Route

    try:
        route = Route(world, clearance=PASS_CLEARANCE_M)
    except ValueError:  # no free cell in the goal zone
        return math.inf
    x, y = world.poses[0, :2]
    return route.remaining(float(x), float(y))
