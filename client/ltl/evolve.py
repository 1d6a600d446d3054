"""The LTL phase's driver: a reinforcement-learning-assisted GA on the e-puck (``zenstage
evolve``, whose command is ``tools/evolve.py``).

The transfer paper's sec. 3.2 and ais-spec sec. 4. Each of ``--populations`` populations of
``--size`` robots evolves on its own (they never interbreed); a robot is one behaviour set, one
behaviour per antigen. A generation:

1. every new robot is evaluated: the real e-puck platform module and STL loop drive it through
   the in-process transport until it reaches the goal or ``[ltl] time_limit_s`` passes (a
   time-out scores that time). During the run the STL reinforcement scores each behaviour it
   uses, and one whose score falls below ``[ltl] replace_below`` is replaced at once by a random
   new behaviour (the "RL-assisted" part); the robot keeps what the run left it (behaviours and
   final scores);
2. eq. (1) with ``[ltl] rho`` (the paper's rho = 1) gives each robot's relative fitness mu;
3. the ``[ltl] elite`` fittest robots pass unchanged; every other child has two different
   parents drawn by roulette wheel on mu. For each antigen the child takes one parent's
   behaviour, or, when both parents' behaviours have the same type T, their average (numeric
   attributes and score averaged, D from either); then each attribute is set to a random legal
   value with probability ``--mutation``;
4. a population stops when one of its robots has run ``[ltl] converge_runs`` evaluations and
   failed in no world more than ``converge_failures`` times (-1: reached the goal in every
   world in each of its last converge_runs evaluations), or after ``[ltl] max_generations``;
   an attempt
   that has not reached the goal within ``[ltl] restart_generations`` starts again from new
   random robots.

That robot (or, at the generation limit, the one with the longest such record, else the fittest)
of each population becomes one set of the genetic sequence file, its header
holding the task time and collisions of that robot's evaluation. Evaluations fan out to local
processes (``--workers``, default all cores) or a Dask cluster (``--scheduler``). After each
generation the whole state (robots, generators, history) is checkpointed to ``OUT.checkpoint``;
the same command resumes from it and writes the same file as an uninterrupted run.
``OUT``'s ``.png`` sibling plots best and mean fitness per generation for each population.

Every random choice comes from ``--seed``: the GA of population p draws from its own generator,
and the evaluation of robot k of generation g of population p from a seed of its own, so the
result does not depend on the number of workers or the order in which evaluations finish.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

from ..stl import params as params_mod
from ..stl.genome import BehaviourSet
from .checkpoint import checkpoint_path, load_checkpoint, save_checkpoint
from .evaluation import evaluate, make_task
from .population import Population, Settings, close_generation, eval_seed, initial_populations

#: Every robot runs in all three (chosen): the training world and its mirror image, whose
#: route runs the other way round, so a one-direction wall follower cannot win; and the open
#: room, whose block among obstacles must be searched for (issue 23: the room chain never asks
#: for a search of open space, so no set had one).
DEFAULT_WORLDS = (
    "worlds/training.world",
    "worlds/training-mirror.world",
    "worlds/training-open.world",
)


class Executor(Protocol):
    """Where the evaluations run (``tools/jobs/executors.py`` makes one): ``imap`` maps a
    task function over tasks, yielding each result as it finishes."""

    def imap(self, fn: Callable[[dict], dict], tasks: list[dict]) -> Iterator[dict]: ...


# -- the GA driver --------------------------------------------------------------------------
@dataclass
class Result:
    sets: list[BehaviourSet]
    populations: list[Population]
    evaluations: int  # evaluations run by this invocation (not those before a resume)
    wall_s: float
    #: with ``--group``: per population, each world's goals in the final measurement
    measured: dict[int, dict[str, int]] | None = None


#: The generation index the final measurement's seeds come from (no evolution gets there, so
#: they are apart from every evaluation seed of the GA).
MEASURE_GENERATION = 1_000_000


def _tasks(s: Settings, pops: list[Population], p: params_mod.Params) -> list[dict]:
    """The evaluations the active populations' new robots need. A robot's first run may
    replace behaviours (the RL-assisted part); an elite's re-run, unless ``[ltl]
    elite_replaces``, runs its set as it is, so its goals certify the set the file stores.
    With ``--vary unseen`` no run replaces (chosen): the GA alone searches "target unseen",
    and a replacement would store a behaviour other than the one evaluated."""
    return [
        make_task(
            [q.index, k],
            s.worlds_of(q.index),
            s.params,
            eval_seed(s.seed, q.index, q.generation, k),
            r,
            replace=s.vary == "all" and (r.evaluations == 0 or p.ltl.elite_replaces),
        )
        for q in pops
        if not q.done
        for k, r in enumerate(q.robots)
        if not r.evaluated
    ]


def evolve(
    s: Settings,
    out: Path,
    executor: Executor,
    progress: Callable[[dict], None] | None = None,
) -> Result:
    """Run (or resume) the evolution to the end; checkpoints after each generation."""
    p = params_mod.load(s.params)
    ckpt = checkpoint_path(out)
    pops = load_checkpoint(ckpt, s) or initial_populations(s, p)
    t0 = time.perf_counter()
    n_eval = 0
    while not all(q.done for q in pops):
        tasks = _tasks(s, pops, p)
        for res in executor.imap(evaluate, tasks):
            qi, k = res["key"]
            pops[qi].robots[k].absorb(res)
            n_eval += 1
            if progress is not None:
                progress({"result": res, "populations": pops, "evaluations": n_eval})
        for q in pops:
            if not q.done:
                close_generation(q, s, p)
        save_checkpoint(ckpt, s, pops)
        if progress is not None:
            progress({"generation_done": True, "populations": pops, "evaluations": n_eval})
    if s.groups:
        sets, measured, n = _measured_sets(s, pops, p, executor, progress, n_eval)
        return Result(sets, pops, n, time.perf_counter() - t0, measured)
    sets = []
    for q in pops:
        best = q.chosen(p.ltl)
        sets.append(
            BehaviourSet(
                q.index,
                float(best.task_time),
                _rounded(best.collisions),
                tuple(best.behaviours),
            )
        )
    return Result(sets, pops, n_eval, time.perf_counter() - t0)


def _rounded(collisions: float) -> int:
    return int(math.floor(float(collisions) + 0.5))


def _measured_sets(
    s: Settings,
    pops: list[Population],
    p: params_mod.Params,
    executor: Executor,
    progress: Callable[[dict], None] | None,
    n_eval: int,
) -> tuple[list[BehaviourSet], dict[int, dict[str, int]], int]:
    """Specialists (``--group``) evolved in different worlds, so their figures do not compare:
    each population's set runs ``[ltl] measure_runs`` evaluations in every ``--world`` as it is
    (no replacement), and its t, c and scores in the file are the means of those (chosen).
    Eq. (1)'s mu and P = score mu then weigh sets measured in the same worlds."""
    m = p.ltl.measure_runs
    chosen = {q.index: q.chosen(p.ltl) for q in pops}
    tasks = [
        make_task(
            [i, k],
            s.worlds,
            s.params,
            eval_seed(s.seed, i, MEASURE_GENERATION, k),
            robot,
            replace=False,
        )
        for i, robot in chosen.items()
        for k in range(m)
    ]
    runs: dict[int, list[dict]] = {i: [] for i in chosen}
    for res in executor.imap(evaluate, tasks):
        runs[res["key"][0]].append(res)
        n_eval += 1
        if progress is not None:
            progress({"result": res, "populations": pops, "evaluations": n_eval})
    sets, measured = [], {}
    for i, robot in chosen.items():
        rs = sorted(runs[i], key=lambda r: r["key"][1])  # the same means in any finishing order
        scores = [
            sum(float(r["behaviours"][j][-1]) for r in rs) / m
            for j in range(len(rs[0]["behaviours"]))
        ]
        behaviours = tuple(
            dataclasses.replace(b, score=round(sc, 3))
            for b, sc in zip(robot.behaviours, scores, strict=True)
        )
        t = sum(r["task_time"] for r in rs) / m
        c = sum(r["collisions"] for r in rs) / m
        sets.append(BehaviourSet(i, round(t, 3), _rounded(c), behaviours))
        measured[i] = {
            Path(w).name: sum(
                run["status"] == "goal"
                for r in rs
                for run in r["runs"]
                if run["world"] == Path(w).name
            )
            for w in s.worlds
        }
    return sets, measured, n_eval
