"""``zenstage demo``: a real server and a controller over Zenoh on a bundled world.

Starts ``zenstage serve worlds/s1.world`` as a subprocess, drives its Pioneer with the wander
controller from ``client/examples`` over Zenoh, prints the outcome and writes the robot's
trail over the world to ``demo-trail.png``. (The paper's immune-network controller replaces
the wander controller once it exists.)
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from ..client.examples.wander import Wander
from ..proxies import PlayerClient, Position2dProxy, RangerProxy
from ..server import world as world_mod
from . import procs, render

WORLDS = Path(__file__).resolve().parents[1] / "worlds"


def run(world: str, steps: int, seed: int, out: str) -> dict:
    with procs.server(world, "--seed", str(seed)) as (endpoint, _proc):
        client = PlayerClient(connect=endpoint, robot="r0")
        try:
            pp, sp = Position2dProxy(client), RangerProxy(client)
            policy = Wander(seed)
            trail = []
            t0 = time.perf_counter()
            n = 0
            while True:
                client.Read()
                trail.append((pp.GetXPos(), pp.GetYPos(), pp.GetYaw()))
                if client.done or n >= steps:
                    break
                pp.SetSpeed(*policy(sp.GetRanges()))
                n += 1
            wall = time.perf_counter() - t0
            episode = client.episode
            sim_time = client.time
        finally:
            client.close()
    w = world_mod.load(world, seed)
    w.set_pose("r0", *trail[-1])  # draw the robot where it ended
    picture(w, np.array(trail)[:, :2], out, f"wander in {w.name}: {episode['status']}")
    return {
        "world": world,
        "steps": n,
        "sim_time": sim_time,
        "wall_s": wall,
        "episode": episode,
        "picture": out,
    }


def picture(w: world_mod.World, trail: np.ndarray, out: str, title: str) -> None:
    import matplotlib.pyplot as plt

    box = w.bounds()
    fig, ax = render.figure_for(box)
    box = render.draw_world(ax, w, robots=True)
    render.draw_scale_bar(ax, box)
    ax.plot(trail[:, 0], trail[:, 1], color="tab:blue", lw=1.5, zorder=6, label="trail")
    ax.plot(*trail[0], "o", color="tab:green", zorder=7, label="start")
    ax.plot(*trail[-1], "s", color="tab:red", zorder=7, label="end")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)


def main(args: argparse.Namespace) -> int:
    world = args.world or str(WORLDS / "s1.world")
    res = run(world, args.steps, args.seed, args.output)
    ep = res["episode"]
    coll = sum(ep.get("collisions", {}).values())
    print(
        f"demo: {Path(world).name}: {ep['status']} after {res['sim_time']:.1f} s sim time "
        f"({res['steps']} steps in {res['wall_s']:.2f} s wall, over Zenoh), collisions {coll}"
    )
    print(f"demo: wrote {res['picture']}")
    return 0
