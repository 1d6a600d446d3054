"""``zenstage demo``: the paper's controller, over Zenoh, on a bundled world.

Starts ``zenstage serve worlds/s1.world`` as a subprocess, runs the STL controller's Pioneer
(idiotypic) with the evolved e-puck genome ``genomes/epuck-evolved.txt`` against it over Zenoh,
prints the outcome, task time and collisions, writes the robot's trail over the world to
``demo-trail.png`` and stops the server.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from ..client.platforms.base import PlatformError
from ..client.stl import genome as genome_mod
from ..client.stl import run as stl_run
from ..client.stl.loop import PoseTrail
from ..client.stl.network import MODES
from ..proxies import PlayerClient, PlayerError
from ..server import render
from ..server.sim import world as world_mod
from ..server.sim.worldfile import WorldFileError
from .common import EXIT_RUN_ERROR, EXIT_USER_ERROR, GENOME, WORLDS
from .jobs import procs


def run(
    world: str,
    genome: str,
    mode: str,
    steps: int,
    seed: int,
    out: str,
    robot: str = "r0",
    record: str | None = None,
) -> dict:
    """Serve ``world`` in a subprocess, run the STL Pioneer against it, draw the trail;
    ``record``: also a Rerun recording (.rrd) of the world and the controller's mind."""
    trail = PoseTrail()
    with procs.server(world, "--seed", str(seed)) as (endpoint, _proc):
        trace, stop_view = trail, None
        if record:
            from .viewing.view import record_world_and_mind

            trace, stop_view = record_world_and_mind(endpoint, record, robot, trail)
        client = PlayerClient(connect=endpoint, robot=robot)
        try:
            t0 = time.perf_counter()
            outcome = stl_run.run(
                genome, "pioneer", mode, client=client, seed=seed, max_cycles=steps, trace=trace
            )
            wall = time.perf_counter() - t0
        finally:
            client.close()
            if stop_view is not None:
                stop_view()
    w = world_mod.load(world, seed)
    poses = np.array(trail.poses) if trail.poses else np.array([w.poses[0]])
    w.set_pose(robot, *poses[-1])  # draw the robot where it ended
    title = (
        f"STL Pioneer ({mode}) in {w.name}: {outcome.status} at {outcome.task_time:.1f} s, "
        f"{outcome.collisions} collisions"
    )
    picture(w, poses[:, :2], out, title)
    return {"world": world, "outcome": outcome, "wall_s": wall, "picture": out}


def picture(w: world_mod.World, trail: np.ndarray, out: str, title: str) -> None:
    import matplotlib.pyplot as plt

    box = w.bounds()
    fig, ax = render.figure_for(box)
    box = render.draw_world(ax, w, robots=True)
    render.draw_scale_bar(ax, box)
    render.draw_trail(ax, trail)
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)


def _fail(msg: str, code: int = EXIT_USER_ERROR) -> int:
    print(f"zenstage demo: {msg}", file=sys.stderr, flush=True)
    return code


def main(args: argparse.Namespace) -> int:
    world = args.world or str(WORLDS / "s1.world")
    genome = args.genome or str(GENOME)
    if args.mode not in MODES:
        return _fail(f"--mode must be one of {', '.join(MODES)}, got {args.mode!r}")
    if not Path(world).is_file():
        return _fail(f"--world {world}: no such world file")
    try:
        genome_mod.read(genome)
        w = world_mod.load(world, args.seed)
    except (genome_mod.GenomeError, WorldFileError) as e:
        return _fail(str(e))
    if len(w.robots) != 1 or not w.blobfinders:
        return _fail(
            f"--world {world}: the demo drives one Pioneer with a blobfinder "
            f"(this world has {len(w.robots)} robots, {len(w.blobfinders)} blobfinders)"
        )
    try:
        res = run(
            world, genome, args.mode, args.steps, args.seed, args.output,
            record=getattr(args, "record", None),
        )  # fmt: skip
    except (genome_mod.GenomeError, procs.ServerStartError, PlatformError) as e:
        return _fail(str(e))
    except PlayerError as e:
        return _fail(str(e), EXIT_RUN_ERROR)
    o = res["outcome"]
    print(
        f"demo: {Path(world).name}: {o.status} at {o.task_time:.1f} s sim time, "
        f"{o.collisions} collisions ({o.platform} {o.robot}, {o.mode}, genome "
        f"{Path(genome).name}, {o.cycles} cycles in {res['wall_s']:.1f} s wall, over Zenoh)"
    )
    print(f"demo: wrote {res['picture']}")
    if getattr(args, "record", None):
        print(f"demo: wrote {args.record} (rerun {args.record} opens it)")
    return 0
