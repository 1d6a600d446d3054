"""Player's ``examples/libplayerc++/sonarobstacleavoid.cc``, ported to RangerProxy.

The sonar ring of a Pioneer (Stage 4 serves sonars as ranger:0): turn away from the side with
the closer readings, stop going forward when the front sonar sees something within 0.5 m.
Run: ``zenstage run client/examples/sonarobstacleavoid.py --robot r0``.
"""

from __future__ import annotations

import math

from zenstage.proxies import (
    PLAYER_DATAMODE_PULL,
    PLAYER_MSGTYPE_DATA,
    PlayerClient,
    Position2dProxy,
    RangerProxy,
)

#: Player's example values.
TURN_RATE = math.radians(20)  # rad/s
CRUISE_SPEED = 0.100  # m/s
MIN_FRONT = 0.500  # m


def main(client: PlayerClient, args) -> int:
    # what nearly every Player controller does first: pull data, keep only the newest
    client.SetDataMode(PLAYER_DATAMODE_PULL)
    client.SetReplaceRule(True, PLAYER_MSGTYPE_DATA)
    pp = Position2dProxy(client, 0)
    sp = RangerProxy(client, 0)
    pp.SetMotorEnable(True)
    steps = 0
    while True:
        client.Read()
        if client.done or (args.steps and steps >= args.steps):
            break
        turnrate = -TURN_RATE if (sp[0] + sp[1]) < (sp[6] + sp[7]) else TURN_RATE
        speed = 0.0 if sp[3] < MIN_FRONT else CRUISE_SPEED
        pp.SetSpeed(speed, turnrate)
        steps += 1
    ep = client.episode
    print(
        f"sonarobstacleavoid: {client.robot} stopped at t = {client.time:.1f} s, "
        f"pose ({pp.GetXPos():.2f}, {pp.GetYPos():.2f}), episode {ep.get('status')}, "
        f"collisions {ep.get('collisions', {}).get(client.robot, 0)}"
    )
    return 0
