"""``zenstage bench stl``: the STL controller's own CPU time per cycle against a simulation step.

The controller must not be what limits a lockstep run (the LTL phase runs thousands of them),
so its CPU time per control cycle is compared with the CPU time of one ``World.step()`` of the
Pioneer in worlds/s1.world, measured side by side in the same process. Target: <= 10 %.

Controller time is the thread CPU time from the return of each ``PlayerClient.Read`` to the end
of the cycle (blocks 4-11 minus the wait for data: the sensor decoding, the antigen, the
reinforcement, the network, the behaviour and the Position2d command), over the in-process
transport. The genome is a seeded random one (timing does not depend on its quality); a
random genome also exercises every behaviour type.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from ... import worlds as worlds_pkg
from ...client.stl import genome as genome_mod
from ...client.stl import loop
from ...client.stl import params as params_mod
from ...client.stl.network import IDIOTYPIC, RL

WORLD = Path(worlds_pkg.__file__).resolve().parent / "s1.world"
#: Control cycles per mode and world steps timed (each ~0.3 ms of CPU: about a second in all).
CYCLES = 2000
STEPS = 2000
#: The target: the controller's CPU per cycle over one simulation step's CPU time.
TARGET_RATIO = 0.10
#: Forward and turn speed given to the robot while World.step() is timed (m/s, rad/s).
STEP_SPEED = (0.3, 0.2)


def _step_cpu(world_path: str, steps: int, seed: int) -> float:
    """Thread CPU seconds of one World.step() of the world, robots moving, sensors on."""
    from ...server.sim import world as world_mod

    w = world_mod.load(world_path, seed)
    for name in w.robots:
        w.set_speed(name, STEP_SPEED[0], 0.0, STEP_SPEED[1])
    t0 = time.thread_time()
    n = 0
    for _ in range(steps):
        if w.done:
            break
        w.step()
        n += 1
    return (time.thread_time() - t0) / max(n, 1)


def _controller_cpu(world_path: str, mode: str, cycles: int, seed: int) -> tuple[float, int]:
    """Thread CPU seconds per control cycle of the STL loop on the Pioneer, and the cycles."""
    from ...client.platforms.pioneer import PioneerRobot
    from ...proxies import PlayerClient
    from ...server.service.inprocess import InProcessTransport
    from ...server.sim import world as world_mod

    p = params_mod.defaults()
    g = genome_mod.random_genome(np.random.default_rng(seed), 5, p)
    w = world_mod.load(world_path, seed)
    client = PlayerClient(transport=InProcessTransport(w), robot="r0")
    try:
        out = loop.run(PioneerRobot(client, p), g, p, mode, seed, None, cycles, time_cpu=True)
    finally:
        client.close()
    return out.controller_cpu_s / max(out.cycles, 1), out.cycles


def bench_stl(
    cycles: int = CYCLES, steps: int = STEPS, seed: int = 1, world: str | None = None
) -> dict:
    """Controller CPU per cycle (idiotypic and RL-only) vs one S1 step's CPU, as a dict."""
    path = str(world or WORLD)
    step = _step_cpu(path, steps, seed)
    out: dict = {
        "world": Path(path).name,
        "platform": "pioneer",
        "step_cpu_s": step,
        "interval_sim_s": 0.1,
        "target_ratio": TARGET_RATIO,
        "modes": {},
    }
    for mode in (IDIOTYPIC, RL):
        per_cycle, n = _controller_cpu(path, mode, cycles, seed)
        out["modes"][mode] = {
            "cycles": n,
            "controller_cpu_per_cycle_s": per_cycle,
            "ratio_to_step": per_cycle / step if step > 0 else float("inf"),
        }
    worst = max(m["ratio_to_step"] for m in out["modes"].values())
    out["ratio_to_step"] = worst
    out["within_target"] = worst <= TARGET_RATIO
    return out
