"""A wandering robot: cruise, turn away from the nearer side when the front is blocked, and
now and then pick a new random turn (the spirit of Stage's ``examples/ctrl/wander.cc``, on a
sonar or IR ``RangerProxy``). Random choices come from ``--seed``.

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


def main(client: PlayerClient, args) -> int:
    rng = np.random.default_rng(args.seed)
    pp = Position2dProxy(client, 0)
    sp = RangerProxy(client, 0)
    n = sp.GetElementCount() or 1
    turn, steps = 0.0, 0
    while True:
        client.Read()
        if client.done or (args.steps and steps >= args.steps):
            break
        r = sp.GetRanges()
        front = r[: n // 2] if n >= 8 else r
        if len(front) and front.min() < AVOID_DISTANCE:
            half = len(front) // 2
            left, right = front[:half].min(initial=np.inf), front[half:].min(initial=np.inf)
            pp.SetSpeed(0.05, -AVOID_TURN if left < right else AVOID_TURN)
        else:
            if steps % NEW_TURN_EVERY == 0:
                turn = float(rng.uniform(-0.3, 0.3))
            pp.SetSpeed(CRUISE_SPEED, turn)
        steps += 1
    ep = client.episode
    print(
        f"wander: {client.robot} at t = {client.time:.1f} s, pose ({pp.GetXPos():.2f}, "
        f"{pp.GetYPos():.2f}), episode {ep.get('status')}, collisions "
        f"{ep.get('collisions', {}).get(client.robot, 0)}"
    )
    return 0
