"""What a platform module hands the shared loop: platform-neutral sensor and blob records.

The platform modules (``client/platforms``) turn their own devices into these; the loop, the
antigens and the reinforcement read only these, which is how one loop drives both robots.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

#: Side of the robot an obstacle is on (the paper's antigen groups).
SIDE_RIGHT, SIDE_REAR, SIDE_LEFT = 0, 1, 2
#: How near the nearest obstacle is.
LEVEL_NONE, LEVEL_OBSTACLE, LEVEL_COLLISION = 0, 1, 2
#: Where the largest target blob is in the image.
BLOB_LEFT, BLOB_CENTRE, BLOB_RIGHT = 0, 1, 2


class Proximity(NamedTuple):
    """The nearest obstacle as the paper's rules read it from IR or sonar."""

    side: int  # SIDE_*
    level: int  # LEVEL_*
    nearness: float  # higher = closer, in the platform's own unit (IR raw, or -metres)


class Sensors(NamedTuple):
    """Block 4's result: one control cycle's sensor state (a NamedTuple: it is made 10 times a
    second, and the controller's time budget is a tenth of a simulation step)."""

    proximity: Proximity
    time: float  # sim time of the data (s)
    pose: tuple[float, float, float]  # (x m, y m, yaw rad)
    stalled: bool  # the robot's last move was refused (it is pushing against something)
    done: bool  # the episode has ended (goal or time out)
    raw: Sequence[float] = ()  # the IR values or sonar ranges


class BlobInfo(NamedTuple):
    """Block 5's result: is the target seen, where is its largest blob, how big (pixels)."""

    seen: bool
    side: int | None = None  # BLOB_* when seen
    area: float = 0.0


NO_BLOB = BlobInfo(False)


def blob_side(x: float, width: float, centre_band: float) -> int:
    """Left, centre or right of an image column ``x`` (pixels) in an image ``width`` wide.

    The middle ``centre_band`` of the width counts as centre (the spec's thirds by default).
    """
    lo = width * (1.0 - centre_band) / 2.0
    hi = width - lo
    if x < lo:
        return BLOB_LEFT
    if x >= hi:
        return BLOB_RIGHT
    return BLOB_CENTRE
