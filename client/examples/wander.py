"""A wandering robot: cruise, turn away from the nearer side when the front is blocked, and
now and then pick a new random turn (the spirit of Stage's ``examples/ctrl/wander.cc``, on a
sonar ``RangerProxy``). Random choices come from ``--seed``.

Run: ``zenstage run client/examples/wander.py --robot r0 --seed 3``.
"""

from __future__ import annotations

import numpy as np
from zenstage.proxies import PlayerClient, Position2dProxy, RangerProxy

#: Chosen for a Pioneer: cruise 0.4 m/s (Stage's stest), avoid within 0.6 m.
CRUISE_SPEED = 0.4  # m/s
AVOID_TURN = 0.8  # rad/s
AVOID_DISTANCE = 0.6  # m
NEW_TURN_EVERY = 20  # steps


class Wander:
    """The policy alone: ranges in, (speed, turn rate) out."""

    def __init__(self, seed: int = 0) -> None:
        self.rng = np.random.default_rng(seed)
        self.turn = 0.0
        self.steps = 0

    def __call__(self, ranges: np.ndarray) -> tuple[float, float]:
        n = len(ranges)
        front = ranges[: n // 2] if n >= 8 else ranges
        self.steps += 1
        if len(front) and front.min() < AVOID_DISTANCE:
            half = len(front) // 2
            left = front[:half].min(initial=np.inf)
            right = front[half:].min(initial=np.inf)
            return 0.05, (-AVOID_TURN if left < right else AVOID_TURN)
        if self.steps % NEW_TURN_EVERY == 1:
            self.turn = float(self.rng.uniform(-0.3, 0.3))
        return CRUISE_SPEED, self.turn


def main(client: PlayerClient, args) -> int:
    pp = Position2dProxy(client, 0)
    sp = RangerProxy(client, 0)
    policy = Wander(args.seed)
    steps = 0
    while True:
        client.Read()
        if client.done or (args.steps and steps >= args.steps):
            break
        pp.SetSpeed(*policy(sp.GetRanges()))
        steps += 1
    ep = client.episode
    print(
        f"wander: {client.robot} at t = {client.time:.1f} s, pose ({pp.GetXPos():.2f}, "
        f"{pp.GetYPos():.2f}), episode {ep.get('status')}, collisions "
        f"{ep.get('collisions', {}).get(client.robot, 0)}"
    )
    return 0
