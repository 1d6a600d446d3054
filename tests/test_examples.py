"""The Player-style examples of ``client/examples/`` do what the README says they do.

``zenstage run client/examples/wander.py --seed 3`` on the README's world (S1) once ended
pinned in a corner with 748 collisions in 900 s (seed 1: 846; 8 of seeds 1-10 pinned). Now
every seed 1-10 leaves the start room's corner and stays off the walls: 0 collisions in 900 s
for each (measured in-process, the same trajectory as over Zenoh).
"""

from __future__ import annotations

import argparse

import numpy as np
import pytest
from conftest import WORLDS
from zenstage.client.examples import wander
from zenstage.proxies import PlayerClient, Position2dProxy, RangerProxy
from zenstage.server.service.inprocess import InProcessTransport
from zenstage.server.sim import world as world_mod

#: Sim time each seed runs (s): the old example was pinned within the first 100 s.
WANDER_S = 300.0


def _wander(seed: int, seconds: float = WANDER_S) -> dict:
    """The example's loop (``wander.main``) in-process on S1; where it went and what it hit."""
    w = world_mod.load(str(WORLDS / "s1.world"), 0)
    c = PlayerClient(transport=InProcessTransport(w), robot="r0")
    try:
        pp, sp = Position2dProxy(c, 0), RangerProxy(c, 0)
        policy = wander.Wander(seed)
        c.Read()
        start = np.array([pp.GetXPos(), pp.GetYPos()])
        poses = []
        for _ in range(int(seconds / c.interval)):
            pp.SetSpeed(*policy(sp.GetRanges(), bool(pp.GetStall())))
            c.Read()
            poses.append((pp.GetXPos(), pp.GetYPos()))
            if c.done:
                break
        p = np.array(poses)
        last = p[-int(60 / c.interval) :]  # the last minute
        return {
            "collisions": c.episode["collisions"].get("r0", 0),
            "status": c.episode["status"],
            "farthest": float(np.hypot(*(p - start).T).max()),
            "last_minute": float(np.hypot(*(last.max(axis=0) - last.min(axis=0)))),
        }
    finally:
        c.close()


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 3, 4])  # three of the seeds that used to pin
def test_wander_reaches_open_space_and_does_not_pin(seed):
    r = _wander(seed)
    print(f"wander seed {seed}: {r}")
    assert r["collisions"] <= 2, r  # measured: 0 for each of seeds 1-10 over 900 s
    assert r["farthest"] > 4.0, r  # out of the start room (4 x 4 m), not circling its corner
    assert r["status"] == "goal" or r["last_minute"] > 1.0, r  # still moving at the end


def test_wander_turns_one_way_until_the_way_ahead_is_clear():
    w = wander.Wander(0)
    blocked = np.full(16, 5.0)
    blocked[2:6] = 0.4  # a wall ahead, the right half a little nearer: turn left
    blocked[5] = 0.3
    v, turn = w(blocked)
    assert v == 0.0 and turn > 0
    blocked[2:6] = 0.8  # not yet clear by the margin: the same way still
    assert w(blocked) == (0.0, turn)
    clear = np.full(16, 5.0)
    v, _ = w(clear)
    assert v == wander.CRUISE_SPEED


def test_wander_main_runs_a_few_steps_in_process(capsys):
    c = PlayerClient(transport=InProcessTransport(world_mod.load(str(WORLDS / "s1.world"))))
    try:
        assert wander.main(c, argparse.Namespace(seed=3, steps=20)) == 0
    finally:
        c.close()
    assert "wander: r0 at t = 2.0 s" in capsys.readouterr().out
