"""Block 7: score the previous cycle's behaviour from the change in the sensed state.

zenstage's reconstruction of the paper's reinforcement scheme (its ref. [15] is not reachable);
the rewards and penalties are the named values of ``[reinforcement]`` in defaults.toml:

- the previous antigen was an obstacle or collision: ``obstacle_cleared`` if no obstacle is
  sensed now, else ``collision_began`` if a collision antigen began, else ``obstacle_farther`` /
  ``obstacle_nearer`` if the nearest obstacle moved away / came closer (the platform judges
  "closer" from its own sensors, the paper's "slight changes to block 7");
- the previous antigen was target seen: ``target_lost`` if the target is no longer seen, else
  ``target_kept`` if its largest blob grew (by more than ``[target] growth``) or moved to centre;
- the previous antigen was target unseen: ``target_found`` if the target is seen now, else
  ``target_unfound`` (zenstage's, calibrated; the spec has no penalty for a search that finds
  nothing, so nothing turns the network from a search that circles);
- in every case ``stall`` as well if the wheels were driven but the robot did not move.
"""

from __future__ import annotations

from .antigens import TARGET_SEEN, is_collision, is_obstacle
from .params import Reinforcement
from .sensing import BLOB_CENTRE, BlobInfo


def reward(
    prev_antigen: int,
    antigen: int,
    prev_blob: BlobInfo,
    blob: BlobInfo,
    change: int,
    stalled: bool,
    driven: bool,
    table: Reinforcement,
    growth: float,
) -> float:
    """The reward of the previous behaviour; ``change`` is +1 nearer, -1 farther, 0 the same."""
    r = 0.0
    if is_obstacle(prev_antigen):
        if not is_obstacle(antigen):
            r += table.obstacle_cleared
        elif is_collision(antigen) and not is_collision(prev_antigen):
            r += table.collision_began
        elif change < 0:
            r += table.obstacle_farther
        elif change > 0:
            r += table.obstacle_nearer
        else:
            r += table.obstacle_unchanged
    elif prev_antigen == TARGET_SEEN:
        if not blob.seen:
            r += table.target_lost
        elif blob.area > prev_blob.area * (1.0 + growth) or (
            blob.side == BLOB_CENTRE and prev_blob.side != BLOB_CENTRE
        ):
            r += table.target_kept
    elif blob.seen:
        r += table.target_found
    else:
        r += table.target_unfound
    if stalled and driven:
        r += table.stall
    return r
