"""One LTL evaluation: a robot runs the real e-puck platform and STL loop in each world.

Runs in a worker process (local or Dask); a pure function of its task (plain data), so any
worker gives the same answer. See ``evolve.py`` for how the results are used.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np

from ..stl import genome as genome_mod
from ..stl import params as params_mod
from ..stl.antigens import TARGET_UNSEEN
from ..stl.genome import Behaviour, BehaviourSet
from ..stl.network import RL, Network
from .ga import Robot, behaviour_row, row_behaviour, run_selection_time
from .route import Route

#: Less than this (m) nearer the goal is not progress (a robot turning on the spot jitters).
PROGRESS_STEP_M = 0.02


_CACHE: dict[tuple[str, str], tuple[Any, float, params_mod.Params, Route]] = {}


def ltl_params(params: str | None) -> params_mod.Params:
    """The parameters an evaluation runs under: ``params`` over the defaults, with the STL's
    ``[reinforcement] target_unfound`` at 0. The LTL's own cost of a search that finds nothing
    is ``[ltl] unseen_penalty``; target_unfound is calibrated on the Pioneer for the STL
    (issue 23), after the genome is made, and must not change the evolution that made it."""
    return params_mod.load(params).replace("reinforcement", target_unfound=0.0)


def _world_and_params(world: str, params: str | None):
    key = (world, params or "")
    if key not in _CACHE:
        from ...server.sim import world as world_mod

        w = world_mod.load(world, 0)
        _CACHE[key] = (w, w.quit_time, ltl_params(params), Route(w))
    return _CACHE[key]


def _traced(base: type, world: Any, route: Route, slot: int, stuck_s: float) -> Any:
    """``base`` (a platform class) that notes the robot's least distance to the goal, and
    ends the run early (as a time-out) once that has not shrunk for ``stuck_s`` seconds."""

    class Traced(base):
        nearest = math.inf
        since = 0.0  # sim time of the last progress
        stuck = False

        def ReadSensors(self):
            s = super().ReadSensors()
            x, y = world.poses[slot, :2]
            d = route.remaining(float(x), float(y))
            if d < self.nearest - PROGRESS_STEP_M:
                self.nearest, self.since = d, s.time
            elif stuck_s > 0 and s.time - self.since > stuck_s and not s.done:
                self.stuck = True
                return s._replace(done=True)
            return s

    return Traced


def route_progress(start: float, nearest: float) -> float:
    """The fraction of the route from ``start`` (m to the goal) that a robot whose least
    distance was ``nearest`` covered. A start at the goal zone's edge (the route's 0, within
    its two-cell reach, where the open room's re-placement can put a robot) has no route to
    cover: 0."""
    if start <= 0.0:
        return 0.0
    return max(0.0, 1.0 - min(nearest, start) / start)


def evaluate(task: dict) -> dict:
    """Run one robot in each of its worlds (in-process) and return its outcome and behaviours.

    ``task``: worlds (files), params (a file or None), seed, behaviours (rows of file fields),
    robot (name in the worlds), replace (False: no behaviour is replaced, the set runs as it
    is; default True) and key (returned unchanged). Pure function of ``task``: each
    world is reset from the seed, the controller's generator is seeded from it too. The robot
    runs the worlds one after the other (in the given order for an even seed, reversed for an
    odd one) and carries what a run leaves (replaced behaviours, scores) into the next.
    """
    worlds = list(task["worlds"])
    seed = int(task["seed"])
    weight = _world_and_params(worlds[0], task.get("params"))[2].ltl.timeout_weight
    if seed % 2:
        worlds.reverse()
    behaviours = [row_behaviour(r) for r in task["behaviours"]]
    runs = []
    for world in worlds:
        run = _evaluate_in(
            world,
            task.get("params"),
            seed,
            behaviours,
            task.get("robot", "r0"),
            bool(task.get("replace", True)),
        )
        behaviours = run.pop("final")
        runs.append(run)
    k = len(runs)
    statuses = [r["status"] for r in runs]
    return {
        "key": task["key"],
        "behaviours": [behaviour_row(b) for b in behaviours],
        "task_time": round(sum(r["task_time"] for r in runs) / k, 3),
        "collisions": round(sum(r["collisions"] for r in runs) / k, 3),
        "status": "goal"
        if all(st == "goal" for st in statuses)
        else next(st for st in statuses if st != "goal"),
        "replacements": sum(r["replacements"] for r in runs),
        "progress": round(sum(r["progress"] for r in runs) / k, 4),
        "selection": round(
            sum(
                run_selection_time(r["task_time"], r["status"], r["progress"], weight) for r in runs
            )
            / k,
            3,
        ),
        "runs": runs,
    }


def _evaluate_in(
    world: str,
    params: str | None,
    seed: int,
    behaviours: list[Behaviour],
    name: str,
    replace: bool = True,
) -> dict:
    """One run of the robot with ``behaviours`` in ``world``: its figures and final behaviours.
    Without ``replace`` a behaviour whose score falls below ``[ltl] replace_below`` stays."""
    from ...proxies import PlayerClient
    from ...server.service.inprocess import InProcessTransport
    from ..platforms.epuck import EpuckRobot
    from ..stl import loop

    w, quit_time, p, route = _world_and_params(world, params)
    limit = p.ltl.time_limit_s
    w.quit_time = min(quit_time, limit) if quit_time > 0 else limit
    w.reset(seed)
    if w.place_boxes:  # re-placed from the seed: the route runs round this layout
        route = Route(w)
    g = genome_mod.Genome((BehaviourSet(0, 1.0, 0, tuple(behaviours)),), "<ltl>")
    replaced = [0]
    initial, below = p.ltl.initial_score, p.ltl.replace_below
    unseen_penalty = p.ltl.unseen_penalty

    def replace_poor(net: Network, i: int, j: int, reward: float, rng: np.random.Generator) -> None:
        if j == TARGET_UNSEEN and reward == 0.0:
            net.reinforce(i, j, unseen_penalty)  # still nothing in sight
        if replace and net.scores[i][j] < below:
            net.replace(i, j, genome_mod.random_behaviour(j, rng, p, initial))
            replaced[0] += 1

    slot = next(m.slot for m in w.positions if m.name == name)
    start = route.remaining(*map(float, w.poses[slot, :2]))
    client = PlayerClient(transport=InProcessTransport(w), robot=name)
    try:
        bot = _traced(EpuckRobot, w, route, slot, p.ltl.stuck_s)(client, p)
        out = loop.run(bot, g, p, RL, seed, after_reinforce=replace_poor)
    finally:
        client.close()
    progress = 1.0 if out.status == "goal" else route_progress(start, bot.nearest)
    net = out.network
    final = [
        dataclasses.replace(b, score=round(net.scores[0][j], 3))
        for j, b in enumerate(net.behaviours[0])
    ]
    t = out.task_time if out.status == "goal" else limit
    return {
        "world": Path(world).name,
        "task_time": round(float(t), 3),
        "collisions": int(out.collisions),
        "status": "stuck" if bot.stuck else out.status,
        "replacements": replaced[0],
        "progress": round(progress, 4),
        "final": final,
    }


def make_task(
    key: list,
    worlds: tuple[str, ...],
    params: str | None,
    seed: int,
    robot: Robot,
    replace: bool = True,
) -> dict:
    """What :func:`evaluate` takes: plain data, so it pickles to any worker."""
    return {
        "key": key,
        "worlds": list(worlds),
        "params": params,
        "seed": seed,
        "behaviours": [behaviour_row(b) for b in robot.behaviours],
        "replace": replace,
    }
