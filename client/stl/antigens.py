"""Antigens (ais-spec sec. 1): the paper's eight codes and its IR and sonar rules.

File codes 0..7 (the paper's codes 1..8 minus one): 0 target unseen, 1 target seen, 2/3/4
obstacle right/rear/left, 5/6/7 collision right/rear/left. One antigen per cycle; collision
beats obstacle beats target (zenstage's choice of priority).

The e-puck reads the index of its largest IR value (higher = closer), the Pioneer the index of
its smallest sonar range (lower = closer); each platform module calls its rule with its own
thresholds, and block 6 of the loop combines the result with the camera's answer.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .sensing import (
    LEVEL_COLLISION,
    LEVEL_NONE,
    LEVEL_OBSTACLE,
    SIDE_LEFT,
    SIDE_REAR,
    SIDE_RIGHT,
    Proximity,
)

TARGET_UNSEEN = 0
TARGET_SEEN = 1
OBSTACLE_RIGHT, OBSTACLE_REAR, OBSTACLE_LEFT = 2, 3, 4
COLLISION_RIGHT, COLLISION_REAR, COLLISION_LEFT = 5, 6, 7
N_ANTIGENS = 8

NAMES = (
    "target unseen",
    "target seen",
    "obstacle right",
    "obstacle rear",
    "obstacle left",
    "collision right",
    "collision rear",
    "collision left",
)

#: The paper's side of each e-puck IR sensor ps0..ps7: 0-2 right, 3-4 rear, 5-7 left.
EPUCK_IR_SIDES = (
    SIDE_RIGHT,
    SIDE_RIGHT,
    SIDE_RIGHT,
    SIDE_REAR,
    SIDE_REAR,
    SIDE_LEFT,
    SIDE_LEFT,
    SIDE_LEFT,
)
#: The paper's side of each Pioneer sonar 0..15: 4-9 right, 10-13 rear, 0-3 and 14-15 left.
PIONEER_SONAR_SIDES = (SIDE_LEFT,) * 4 + (SIDE_RIGHT,) * 6 + (SIDE_REAR,) * 4 + (SIDE_LEFT,) * 2


def ir_proximity(values: Sequence[float], obstacle: float, collision: float) -> Proximity:
    """The e-puck rule: index of the largest IR reading; obstacle above tau1, collision tau2."""
    v = values if isinstance(values, list) else np.asarray(values, dtype=float).tolist()
    if len(v) != len(EPUCK_IR_SIDES):
        raise ValueError(f"expected {len(EPUCK_IR_SIDES)} IR values, got {len(v)}")
    top = max(v)
    i = v.index(top)
    level = LEVEL_COLLISION if top > collision else LEVEL_OBSTACLE if top > obstacle else LEVEL_NONE
    return Proximity(EPUCK_IR_SIDES[i], level, top)


def sonar_proximity(
    ranges: Sequence[float],
    obstacle: float,
    collision: float,
    sides: Sequence[int] = PIONEER_SONAR_SIDES,
) -> Proximity:
    """The Pioneer rule: index of the smallest sonar range; obstacle below tau1, collision tau2.

    ``sides`` gives each sonar's side (the paper's grouping unless a platform passes its own).
    """
    r = ranges if isinstance(ranges, list) else np.asarray(ranges, dtype=float).tolist()
    if len(r) != len(sides):
        raise ValueError(f"expected {len(sides)} sonar ranges, got {len(r)}")
    low = min(r)
    i = r.index(low)
    level = LEVEL_COLLISION if low < collision else LEVEL_OBSTACLE if low < obstacle else LEVEL_NONE
    return Proximity(sides[i], level, -low)


#: A transducer this close to the axle line counts as on it (a side sensor, like the e-puck's
#: ps2 and ps5 at x = 0), whatever the rounding of the geometry it came from.
AXLE_TOLERANCE_M = 0.001


def axle_sides(poses: Sequence[tuple[float, float, float]]) -> tuple[int, ...]:
    """Each transducer's side by where it sits against the wheel axle (the rotation centre).

    ``poses`` are (x m, y m, heading rad) in the robot's frame, x forwards from the axle. A
    transducer behind the axle (x < 0) reads "rear": a turn on the spot swings that part of the
    body towards what it sees, and only a move forwards draws away from it, as from what the
    e-puck's rear IR sensors see (the e-puck's sensors all sit on a circle about its axle, so
    its paper grouping and this one agree). One ahead of the axle reads left or right by its
    heading.
    """
    out = []
    for x, _, heading in poses:
        if x < -AXLE_TOLERANCE_M:
            out.append(SIDE_REAR)
        else:
            out.append(SIDE_LEFT if math.sin(heading) > 0.0 else SIDE_RIGHT)
    return tuple(out)


def antigen(proximity: Proximity, target_seen: bool) -> int:
    """Block 6: the cycle's antigen (file code) from the nearest obstacle and the camera."""
    if proximity.level == LEVEL_COLLISION:
        return COLLISION_RIGHT + proximity.side
    if proximity.level == LEVEL_OBSTACLE:
        return OBSTACLE_RIGHT + proximity.side
    return TARGET_SEEN if target_seen else TARGET_UNSEEN


def is_obstacle(code: int) -> bool:
    """An obstacle or collision antigen (codes 2..7)."""
    return code >= OBSTACLE_RIGHT


def is_collision(code: int) -> bool:
    return code >= COLLISION_RIGHT
