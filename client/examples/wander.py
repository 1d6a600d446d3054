"""A wandering robot: cruise with a slow random drift, veer off a wall beside it, and when the
way ahead is blocked stop and turn on the spot, always the same way, until it is clear (the
spirit of Stage's ``examples/ctrl/wander.cc``, on a sonar ``RangerProxy``). Random choices come
from ``--seed``.

Run: ``zenstage run client/examples/wander.py --robot r0 --seed 3``.

The sonar ring is read as Player numbers a Pioneer's (``docs/controllers.md``): the first half
is the front arc from left (+90 deg) to right (-90 deg), its middle half looks ahead, its outer
quarters sideways. The turn keeps its direction until the way ahead is clear by a margin
(``CLEAR_DISTANCE`` > ``AVOID_DISTANCE``): turning back and forth by the nearer side, as this
example once did, pinned the robot in a corner (seed 3 in S1: 748 collisions in 900 s; now 0
for every seed 1-10, ``tests/test_examples.py``). A stall, should one come, backs it off.
"""

from __future__ import annotations

import numpy as np
from zenstage.proxies import PlayerClient, Position2dProxy, RangerProxy

#: Chosen for a Pioneer (S1's 4 m rooms, doors about 1.2 m wide).
CRUISE_SPEED = 0.4  # m/s (Stage's stest)
CRUISE_DRIFT = 0.3  # rad/s, the largest random turn while cruising
NEW_TURN_EVERY = 20  # steps between new random turns
AVOID_DISTANCE = 0.6  # m: something this close ahead starts a turn on the spot
CLEAR_DISTANCE = 1.0  # m: ... which goes on until the way ahead is this clear
AVOID_TURN = 0.8  # rad/s
SIDE_DISTANCE = 0.35  # m: a wall this close beside the robot ...
SIDE_TURN = 0.5  # rad/s: ... turns it away this much more
BACK_SPEED = 0.1  # m/s: stalled, it backs off (if nothing is behind it) while turning
BACK_STEPS = 10
REAR_CLEAR = 0.3  # m


class Wander:
    """The policy alone: ranges (and the stall flag) in, (speed, turn rate) out."""

    def __init__(self, seed: int = 0) -> None:
        self.rng = np.random.default_rng(seed)
        self.turn = 0.0
        self.steps = 0
        self.spin = 0  # +1 turning left, -1 right, 0 cruising
        self.backing = 0

    def __call__(self, ranges, stalled: bool = False) -> tuple[float, float]:
        r = np.asarray(ranges, dtype=float)
        h = len(r) // 2 if len(r) >= 8 else len(r)
        front, rear = r[:h], r[h:]
        q = h // 4
        ahead = (front[q : h - q] if h - 2 * q > 0 else front).min(initial=np.inf)
        left = front[:q].min(initial=np.inf)
        right = front[h - q :].min(initial=np.inf)
        self.steps += 1
        if stalled and not self.backing:
            self.backing = BACK_STEPS
            self.spin = self.spin or (1 if left > right else -1)
        if self.backing:
            self.backing -= 1
            back = -BACK_SPEED if rear.min(initial=np.inf) > REAR_CLEAR else 0.0
            return back, self.spin * AVOID_TURN
        if self.spin and ahead <= CLEAR_DISTANCE:
            return 0.0, self.spin * AVOID_TURN
        self.spin = 0
        if ahead < AVOID_DISTANCE:  # turn towards the freer half of the front arc
            freer_left = front[: h // 2].min(initial=np.inf) > front[h // 2 :].min(initial=np.inf)
            self.spin = 1 if freer_left else -1
            return 0.0, self.spin * AVOID_TURN
        if self.steps % NEW_TURN_EVERY == 1:
            self.turn = float(self.rng.uniform(-CRUISE_DRIFT, CRUISE_DRIFT))
        w = self.turn - SIDE_TURN * (left < SIDE_DISTANCE) + SIDE_TURN * (right < SIDE_DISTANCE)
        return CRUISE_SPEED, w


def main(client: PlayerClient, args) -> int:
    pp = Position2dProxy(client, 0)
    sp = RangerProxy(client, 0)
    policy = Wander(args.seed)
    steps = 0
    while True:
        client.Read()
        if client.done or (args.steps and steps >= args.steps):
            break
        pp.SetSpeed(*policy(sp.GetRanges(), bool(pp.GetStall())))
        steps += 1
    ep = client.episode
    print(
        f"wander: {client.robot} at t = {client.time:.1f} s, pose ({pp.GetXPos():.2f}, "
        f"{pp.GetYPos():.2f}), episode {ep.get('status')}, collisions "
        f"{ep.get('collisions', {}).get(client.robot, 0)}"
    )
    return 0
