"""The six behaviour types as wheel speeds (ais-spec sec. 3): one control cycle's (L, R) in psi/s.

The types are the paper's; what a type does in one cycle is zenstage's reconstruction. Turning
"to the left" slows the left wheel by A% (the robot curves left), "to the right" the right
wheel. Random choices (whether a wander turns this cycle, and which way) come from the robot's
one seeded generator, so a run repeats from its seed.
"""

from __future__ import annotations

import numpy as np

from .genome import LEFT, RIGHT, Behaviour
from .sensing import BLOB_LEFT, BLOB_RIGHT

WANDER_ONE_WAY = 1
WANDER_BOTH_WAYS = 2
TURN_FORWARDS = 3
TURN_ON_SPOT = 4
TURN_BACKWARDS = 5
TRACK_TARGET = 6

NAMES = {
    WANDER_ONE_WAY: "wander one way",
    WANDER_BOTH_WAYS: "wander both ways",
    TURN_FORWARDS: "turn forwards",
    TURN_ON_SPOT: "turn on the spot",
    TURN_BACKWARDS: "turn backwards",
    TRACK_TARGET: "track target",
}


def _slowed(speed: float, percent: float) -> float:
    return speed * (1.0 - percent / 100.0)


def _turn(speed: float, percent: float, direction: int) -> tuple[float, float]:
    """Forwards at ``speed`` with the ``direction``-side wheel slowed by ``percent``."""
    if direction == LEFT:
        return _slowed(speed, percent), speed
    return speed, _slowed(speed, percent)


def wheel_speeds(
    b: Behaviour, rng: np.random.Generator, blob_side: int | None = None
) -> tuple[float, float]:
    """The (left, right) wheel speeds in psi/s of behaviour ``b`` for one cycle."""
    s = float(b.S)
    if b.T == WANDER_ONE_WAY:
        if rng.random() * 100.0 < b.F:
            return _turn(s, b.A, b.D)
        return s, s
    if b.T == WANDER_BOTH_WAYS:
        if rng.random() * 100.0 < b.F:
            if rng.random() * 100.0 < b.Rf:
                return _turn(s, b.Ra, RIGHT)
            return _turn(s, b.A, LEFT)
        return s, s
    if b.T == TURN_FORWARDS:
        return _turn(s, b.A, b.D)
    if b.T == TURN_ON_SPOT:
        return (-s, s) if b.D == LEFT else (s, -s)
    if b.T == TURN_BACKWARDS:
        left, right = _turn(s, b.A, b.D)
        return -left, -right
    if b.T == TRACK_TARGET:
        if blob_side == BLOB_LEFT:
            return _turn(s, b.A, LEFT)
        if blob_side == BLOB_RIGHT:
            return _turn(s, b.A, RIGHT)
        return s, s
    raise ValueError(f"behaviour type {b.T} is not 1..6")
