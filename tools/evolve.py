"""``zenstage evolve``: the LTL phase, a reinforcement-learning-assisted GA on the e-puck.

    zenstage evolve [--world worlds/training.world] [--populations 5] [--size 10]
                    [--mutation 0.05] [--seed N] [--out FILE] [--params FILE]
                    [--workers K | --scheduler tcp://HOST:8786]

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
4. a population stops when one of its robots has reached the goal in every world in each of
   its last ``[ltl] converge_runs`` evaluations, or after ``[ltl] max_generations``; an attempt
   that has not reached the goal within ``[ltl] restart_generations`` starts again from new
   random robots.

That robot (or, at the generation limit, the one with the longest such run, else the fittest)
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

import argparse
import dataclasses
import json
import math
import os
import shlex
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from ..client.stl import genome as genome_mod
from ..client.stl import params as params_mod
from ..client.stl.antigens import TARGET_UNSEEN
from ..client.stl.genome import FIELDS, Behaviour, BehaviourSet
from ..client.stl.network import RL, Network, relative_fitness
from .route import Route

WORLDS = Path(__file__).resolve().parents[1] / "worlds"
#: Every robot runs in both (chosen): the training world and its mirror image, whose route
#: runs the other way round, so a one-direction wall follower cannot win.
DEFAULT_WORLDS = ("worlds/training.world", "worlds/training-mirror.world")
CHECKPOINT_SUFFIX = ".checkpoint"
CHECKPOINT_VERSION = 2
#: Less than this (m) nearer the goal is not progress (a robot turning on the spot jitters).
PROGRESS_STEP_M = 0.02
#: Fitness as plotted and shown: FITNESS_SCALE_S / (t + rho c), so a 100 s clean run scores 10.
FITNESS_SCALE_S = 1000.0
#: The attributes a mutation may redraw (all but the antigen and the score).
GENES = FIELDS[1:-1]
#: Numeric attributes averaged when both parents' behaviours share T (D is categorical).
AVERAGED = ("S", "F", "A", "Rf", "Ra")
EXIT_USER_ERROR = 2
EXIT_INTERRUPTED = 130


class EvolveError(ValueError):
    """A bad option, world, parameter file or checkpoint: one line for the user."""


# -- robots --------------------------------------------------------------------------------
@dataclass
class Robot:
    """One individual: a behaviour set and, once evaluated, how its run went."""

    behaviours: list[Behaviour]
    task_time: float | None = None
    collisions: int | None = None
    status: str = ""
    replacements: int = 0
    progress: float = 0.0  # fraction of the route to the goal covered at best (1 at the goal)
    #: the mean selection time of its runs (one per training world), if it ran in several
    selection: float | None = None
    #: evaluations averaged into the figures above (an elite runs again each generation)
    evaluations: int = 0
    #: an elite carried into a new generation, waiting for its next evaluation
    due: bool = False
    #: its evaluations in a row, the latest included, that reached the goal in every world
    streak: int = 0

    @property
    def evaluated(self) -> bool:
        return self.task_time is not None and not self.due

    def absorb(self, res: dict) -> None:
        """Take an evaluation's result: its final behaviours, and the mean of its figures over
        every evaluation so far (a robot that keeps its place must keep being good)."""
        n = self.evaluations
        self.behaviours = [row_behaviour(r) for r in res["behaviours"]]

        def mean(old: float | None, new: float) -> float:
            return new if n == 0 or old is None else (old * n + new) / (n + 1)

        self.task_time = round(mean(self.task_time, res["task_time"]), 3)
        self.collisions = round(mean(self.collisions, res["collisions"]), 3)
        self.progress = round(mean(self.progress, res["progress"]), 4)
        self.selection = round(mean(self.selection, res["selection"]), 3)
        reached = res["status"] == "goal" and (n == 0 or self.status == "goal")
        self.status = "goal" if reached else (res["status"] if res["status"] != "goal" else "mixed")
        self.replacements += res["replacements"]
        self.evaluations = n + 1
        self.streak = self.streak + 1 if res["status"] == "goal" else 0
        self.due = False

    def selection_time(self) -> float:
        """The task time eq. (1) sees: t, or for a time-out t exp(w (1 - progress)) (chosen).

        A time-out scores the time limit [spec]; zenstage adds the part of the route it did
        not cover, so the GA can tell a robot four doors along from one that never left the
        first room. Any robot that reaches the goal beats any that does not. A robot evaluated
        in several worlds scores the mean of this over its runs (``selection``).
        """
        if self.selection is not None:
            return float(self.selection)
        w = params_mod.defaults().ltl.timeout_weight
        return run_selection_time(float(self.task_time), self.status, self.progress, w)

    def cost(self, rho: float) -> float:
        """t + rho c, eq. (1)'s denominator term (t the selection time): lower is fitter."""
        return self.selection_time() + rho * float(self.collisions)

    def to_json(self) -> dict:
        return {
            "behaviours": [behaviour_row(b) for b in self.behaviours],
            "task_time": self.task_time,
            "collisions": self.collisions,
            "status": self.status,
            "replacements": self.replacements,
            "progress": self.progress,
            "selection": self.selection,
            "evaluations": self.evaluations,
            "due": self.due,
            "streak": self.streak,
        }

    @classmethod
    def from_json(cls, d: dict) -> Robot:
        return cls(
            [row_behaviour(r) for r in d["behaviours"]],
            d["task_time"],
            d["collisions"],
            d["status"],
            d["replacements"],
            d["progress"],
            d["selection"],
            d["evaluations"],
            d["due"],
            d["streak"],
        )


def run_selection_time(t: float, status: str, progress: float, weight: float) -> float:
    """One run's selection time: t at the goal, else t exp(weight (1 - progress)).

    Roulette-wheel selection on eq. (1)'s mu = 1 / cost is only as sharp as the costs are
    spread: with t (2 - progress) every time-out cost 1 to 2 times the limit, and the GA could
    hardly tell a robot three doors along from one that never left the first room. With
    ``[ltl] timeout_weight`` w each tenth of the route covered divides the cost by e^(w / 10).
    """
    return t if status == "goal" else t * math.exp(weight * (1.0 - progress))


def behaviour_row(b: Behaviour) -> list:
    """A behaviour as a list of its file fields (JSON and pickling friendly)."""
    return [getattr(b, f) for f in FIELDS]


def row_behaviour(row: list) -> Behaviour:
    vals = dict(zip(FIELDS, row, strict=True))
    return Behaviour(**{k: (float(v) if k == "score" else int(v)) for k, v in vals.items()})


def random_robot(rng: np.random.Generator, p: params_mod.Params) -> Robot:
    """A robot of generation 0: each behaviour drawn uniformly within the limits."""
    return Robot(
        [
            genome_mod.random_behaviour(j, rng, p, p.ltl.initial_score)
            for j in range(genome_mod.N_ANTIGENS)
        ]
    )


def _mean_int(a: int, b: int) -> int:
    """The average of two integer attributes, halves rounded up (deterministic)."""
    return (a + b + 1) // 2


def crossover(a: Robot, b: Robot, rng: np.random.Generator) -> list[Behaviour]:
    """A child's behaviours from parents a and b (ais-spec sec. 4, chosen details)."""
    child = []
    for x, y in zip(a.behaviours, b.behaviours, strict=True):
        take_x = rng.random() < 0.5
        if x.T == y.T:
            vals = {f: _mean_int(getattr(x, f), getattr(y, f)) for f in AVERAGED}
            child.append(
                Behaviour(
                    antigen=x.antigen,
                    T=x.T,
                    D=x.D if take_x else y.D,
                    score=(x.score + y.score) / 2.0,
                    **vals,
                )
            )
        else:
            child.append(x if take_x else y)
    return child


def mutate(
    behaviours: list[Behaviour], rate: float, rng: np.random.Generator, lim: dict
) -> list[Behaviour]:
    """Each attribute of each behaviour redrawn within its limits with probability ``rate``."""
    out = []
    for b in behaviours:
        hit = rng.random(len(GENES)) < rate
        if hit.any():
            new = {
                g: int(rng.integers(lim[g][0], lim[g][1] + 1))
                for g, h in zip(GENES, hit, strict=True)
                if h
            }
            b = dataclasses.replace(b, **new)
        out.append(b)
    return out


def roulette(mu: np.ndarray, rng: np.random.Generator, exclude: int | None = None) -> int:
    """An index drawn with probability mu (``exclude`` left out, the rest renormalised)."""
    w = np.array(mu, dtype=float)
    if exclude is not None:
        w[exclude] = 0.0
    return int(rng.choice(len(w), p=w / w.sum()))


def next_generation(
    robots: list[Robot], p: params_mod.Params, rate: float, rng: np.random.Generator
) -> list[Robot]:
    """Elites unchanged, then children of roulette-wheel parent pairs, mutated.

    The elites are the ``[ltl] elite`` fittest robots and, when another robot has a run of
    goals in every world going (``streak``), the one with the longest such run: the champion.
    A newcomer's one lucky run can beat a champion's mean, but must not end its run before it
    has shown whether it is robust (the population converges on a long enough run).
    """
    rho = p.ltl.rho
    costs = [r.cost(rho) for r in robots]
    mu = relative_fitness([r.selection_time() for r in robots], [r.collisions for r in robots], rho)
    order = sorted(range(len(robots)), key=lambda k: (costs[k], k))
    keep = order[: min(p.ltl.elite, len(robots))]
    streaks = sorted(
        (k for k in range(len(robots)) if robots[k].streak > 0),
        key=lambda k: (-robots[k].streak, costs[k], k),
    )
    if streaks and streaks[0] not in keep and len(keep) < len(robots):
        keep.append(streaks[0])
    out = [dataclasses.replace(robots[k], due=p.ltl.reevaluate_elite) for k in keep]
    lim = genome_mod.limits(p)
    while len(out) < len(robots):
        i = roulette(mu, rng)
        j = roulette(mu, rng, exclude=i)
        out.append(Robot(mutate(crossover(robots[i], robots[j], rng), rate, rng, lim)))
    return out


def fitness(robot: Robot, rho: float) -> float:
    """The fitness shown and plotted: FITNESS_SCALE_S / (t + rho c)."""
    return FITNESS_SCALE_S / robot.cost(rho)


# -- evaluation (runs in a worker process) --------------------------------------------------
_CACHE: dict[tuple[str, str], tuple[Any, float, params_mod.Params, Route]] = {}


def _world_and_params(world: str, params: str | None):
    key = (world, params or "")
    if key not in _CACHE:
        from ..server import world as world_mod

        w = world_mod.load(world, 0)
        _CACHE[key] = (w, w.quit_time, params_mod.load(params), Route(w))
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


def evaluate(task: dict) -> dict:
    """Run one robot in each of its worlds (in-process) and return its outcome and behaviours.

    ``task``: worlds (files), params (a file or None), seed, behaviours (rows of file fields),
    robot (name in the worlds) and key (returned unchanged). Pure function of ``task``: each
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
        run = _evaluate_in(world, task.get("params"), seed, behaviours, task.get("robot", "r0"))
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
    world: str, params: str | None, seed: int, behaviours: list[Behaviour], name: str
) -> dict:
    """One run of the robot with ``behaviours`` in ``world``: its figures and final behaviours."""
    from ..client.platforms.epuck import EpuckRobot
    from ..client.stl import loop
    from ..proxies import PlayerClient
    from ..server.inprocess import InProcessTransport

    w, quit_time, p, route = _world_and_params(world, params)
    limit = p.ltl.time_limit_s
    w.quit_time = min(quit_time, limit) if quit_time > 0 else limit
    w.reset(seed)
    g = genome_mod.Genome((BehaviourSet(0, 1.0, 0, tuple(behaviours)),), "<ltl>")
    replaced = [0]
    initial, below = p.ltl.initial_score, p.ltl.replace_below
    unseen_penalty = p.ltl.unseen_penalty

    def replace_poor(net: Network, i: int, j: int, reward: float, rng: np.random.Generator) -> None:
        if j == TARGET_UNSEEN and reward == 0.0:
            net.reinforce(i, j, unseen_penalty)  # still nothing in sight
        if net.scores[i][j] < below:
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
    progress = 1.0 if out.status == "goal" else max(0.0, 1.0 - min(bot.nearest, start) / start)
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


# -- executors ------------------------------------------------------------------------------
class Executor:
    """Maps ``evaluate`` over tasks, yielding results as they finish."""

    workers = 1

    def imap(self, fn: Callable[[dict], dict], tasks: list[dict]) -> Iterator[dict]:
        for t in tasks:
            yield fn(t)

    def close(self) -> None:
        pass


class LocalExecutor(Executor):
    """A pool of spawned local processes (spawn: safe beside threads such as Zenoh's)."""

    def __init__(self, workers: int) -> None:
        import concurrent.futures as cf
        import multiprocessing as mp

        self.workers = workers
        self.pool = cf.ProcessPoolExecutor(workers, mp_context=mp.get_context("spawn"))

    def imap(self, fn, tasks):
        import concurrent.futures as cf

        futures = [self.pool.submit(fn, t) for t in tasks]
        try:
            for f in cf.as_completed(futures):
                yield f.result()
        finally:
            for f in futures:
                f.cancel()

    def close(self) -> None:
        self.pool.shutdown(wait=True, cancel_futures=True)


class DaskExecutor(Executor):
    """Evaluations on a Dask cluster (``pip install zenstage[dask]``)."""

    def __init__(self, address: str) -> None:
        try:
            from distributed import Client
        except ImportError:
            raise EvolveError(
                "--scheduler needs Dask: pip install 'dask[distributed]' (zenstage[dask])"
            ) from None
        try:
            self.client = Client(address, timeout=10)
        except (OSError, TimeoutError) as e:
            raise EvolveError(f"--scheduler {address}: cannot reach the scheduler ({e})") from None
        self.workers = max(1, sum(self.client.nthreads().values()))

    def imap(self, fn, tasks):
        from distributed import as_completed

        futures = [self.client.submit(fn, t, pure=False) for t in tasks]
        try:
            for f in as_completed(futures):
                yield f.result()
        finally:
            for f in futures:
                f.cancel()

    def close(self) -> None:
        self.client.close()


def make_executor(workers: int | None, scheduler: str | None) -> Executor:
    """Dask if a scheduler is given, else ``workers`` local processes (1: this process)."""
    if scheduler:
        return DaskExecutor(scheduler)
    n = workers or cpu_count()
    return LocalExecutor(n) if n > 1 else Executor()


def cpu_count() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


# -- the evolution's state ------------------------------------------------------------------
@dataclass
class Population:
    """One population that never interbreeds with the others."""

    index: int
    rng: np.random.Generator
    robots: list[Robot]
    generation: int = 0
    #: the generation the current attempt began (a restart begins a new one)
    start: int = 0
    #: a robot of the current attempt has reached the goal in every world
    found: bool = False
    restarts: int = 0
    done: bool = False
    history: list[dict] = field(default_factory=list)  # per generation: best, mean fitness

    def to_json(self) -> dict:
        return {
            "index": self.index,
            "rng": self.rng.bit_generator.state,
            "robots": [r.to_json() for r in self.robots],
            "generation": self.generation,
            "start": self.start,
            "found": self.found,
            "restarts": self.restarts,
            "done": self.done,
            "history": self.history,
        }

    @classmethod
    def from_json(cls, d: dict) -> Population:
        rng = np.random.default_rng()
        rng.bit_generator.state = d["rng"]
        return cls(
            d["index"],
            rng,
            [Robot.from_json(r) for r in d["robots"]],
            d["generation"],
            d["start"],
            d["found"],
            d["restarts"],
            d["done"],
            d["history"],
        )

    def fittest(self, rho: float) -> Robot:
        return min(self.robots, key=lambda r: r.cost(rho))

    def chosen(self, rho: float) -> Robot:
        """The population's set: the robot with the longest run of goals in every world (an
        elite that keeps reaching the goal), the fittest of those; else the fittest."""
        top = max(r.streak for r in self.robots)
        return min((r for r in self.robots if r.streak == top), key=lambda r: r.cost(rho))


@dataclass(frozen=True)
class Settings:
    """What determines the result (and so goes into the checkpoint and the file header)."""

    worlds: tuple[str, ...]
    populations: int
    size: int
    mutation: float
    seed: int
    params: str | None

    def as_dict(self) -> dict:
        d = dict(self.__dict__)
        d["worlds"] = list(self.worlds)
        return d


def eval_seed(seed: int, population: int, generation: int, robot: int) -> int:
    """The seed of one evaluation, from the run's seed and where the robot stands."""
    ss = np.random.SeedSequence([seed, population, generation, robot])
    return int(ss.generate_state(1, np.uint32)[0])


def initial_populations(s: Settings, p: params_mod.Params) -> list[Population]:
    pops = []
    for k in range(s.populations):
        rng = np.random.default_rng(np.random.SeedSequence([s.seed, k, 0x47A]))
        pops.append(Population(k, rng, [random_robot(rng, p) for _ in range(s.size)]))
    return pops


def save_checkpoint(path: Path, s: Settings, pops: list[Population]) -> None:
    """The whole state, written atomically (a crash mid-write leaves the previous one)."""
    data = {
        "version": CHECKPOINT_VERSION,
        "settings": s.as_dict(),
        "populations": [q.to_json() for q in pops],
    }
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", encoding="utf-8") as f:
        json.dump(data, f)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def load_checkpoint(path: Path, s: Settings) -> list[Population] | None:
    """The populations saved at ``path`` for these settings, or None if there is none."""
    if not path.exists():
        return None
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        if data.get("version") != CHECKPOINT_VERSION:
            raise EvolveError(
                f"{path}: checkpoint version {data.get('version')}, expected "
                f"{CHECKPOINT_VERSION}; delete it to start again"
            )
        saved = data["settings"]
        if saved != s.as_dict():
            diff = ", ".join(
                f"{k} {saved.get(k)!r} (now {v!r})"
                for k, v in s.as_dict().items()
                if saved.get(k) != v
            )
            raise EvolveError(
                f"{path}: checkpoint of another evolution ({diff}); delete it or use its options"
            )
        return [Population.from_json(q) for q in data["populations"]]
    except (json.JSONDecodeError, KeyError, TypeError, ValueError) as e:
        if isinstance(e, EvolveError):
            raise
        raise EvolveError(f"{path}: not a readable checkpoint ({e}); delete it") from None


# -- the GA driver --------------------------------------------------------------------------
@dataclass
class Result:
    sets: list[BehaviourSet]
    populations: list[Population]
    evaluations: int  # evaluations run by this invocation (not those before a resume)
    wall_s: float


def make_task(
    key: list, worlds: tuple[str, ...], params: str | None, seed: int, robot: Robot
) -> dict:
    """What :func:`evaluate` takes: plain data, so it pickles to any worker."""
    return {
        "key": key,
        "worlds": list(worlds),
        "params": params,
        "seed": seed,
        "behaviours": [behaviour_row(b) for b in robot.behaviours],
    }


def _tasks(s: Settings, pops: list[Population]) -> list[dict]:
    """The evaluations the active populations' new robots need."""
    return [
        make_task([q.index, k], s.worlds, s.params, eval_seed(s.seed, q.index, q.generation, k), r)
        for q in pops
        if not q.done
        for k, r in enumerate(q.robots)
        if not r.evaluated
    ]


def _close_generation(q: Population, s: Settings, p: params_mod.Params) -> None:
    """Record generation q.generation, decide whether q stops or restarts, else breed on.

    A population converges when one of its robots has reached the goal in every world in each
    of its last ``[ltl] converge_runs`` evaluations (an elite runs again every generation, so
    this takes that many generations of staying on top); that robot becomes its set. An attempt in which no robot has
    reached the goal in every world after ``[ltl] restart_generations`` generations starts
    again from new random robots (drawn from the population's own generator, so the
    populations still never mix). ``[ltl] max_generations`` ends it in any case.
    """
    rho = p.ltl.rho
    fits = [fitness(r, rho) for r in q.robots]
    best = q.fittest(rho)
    q.found = q.found or any(r.status == "goal" for r in q.robots)
    q.history.append(
        {
            "generation": q.generation,
            "best": max(fits),
            "mean": float(np.mean(fits)),
            "best_t": best.task_time,
            "best_c": best.collisions,
            "best_streak": max(r.streak for r in q.robots),
            "goals": sum(r.status == "goal" for r in q.robots),
            "restarts": q.restarts,
        }
    )
    ltl = p.ltl
    if q.chosen(rho).streak >= ltl.converge_runs or q.generation + 1 >= ltl.max_generations:
        q.done = True
        return
    q.generation += 1
    if not q.found and q.generation - q.start >= ltl.restart_generations:
        q.robots = [random_robot(q.rng, p) for _ in q.robots]
        q.start, q.restarts = q.generation, q.restarts + 1
        return
    q.robots = next_generation(q.robots, p, s.mutation, q.rng)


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
        tasks = _tasks(s, pops)
        for res in executor.imap(evaluate, tasks):
            qi, k = res["key"]
            pops[qi].robots[k].absorb(res)
            n_eval += 1
            if progress is not None:
                progress({"result": res, "populations": pops, "evaluations": n_eval})
        for q in pops:
            if not q.done:
                _close_generation(q, s, p)
        save_checkpoint(ckpt, s, pops)
        if progress is not None:
            progress({"generation_done": True, "populations": pops, "evaluations": n_eval})
    sets = []
    for q in pops:
        best = q.chosen(p.ltl.rho)
        sets.append(
            BehaviourSet(
                q.index,
                float(best.task_time),
                int(math.floor(float(best.collisions) + 0.5)),
                tuple(best.behaviours),
            )
        )
    return Result(sets, pops, n_eval, time.perf_counter() - t0)


def checkpoint_path(out: Path) -> Path:
    return out.with_name(out.name + CHECKPOINT_SUFFIX)


def command_line(s: Settings, out: Path) -> str:
    """The canonical command that reproduces the file (the options that shape the result)."""
    args = [
        "zenstage",
        "evolve",
        "--world",
        *s.worlds,
        "--populations",
        str(s.populations),
        "--size",
        str(s.size),
        "--mutation",
        str(s.mutation),
        "--seed",
        str(s.seed),
        "--out",
        str(out),
    ]
    if s.params:
        args += ["--params", s.params]
    return shlex.join(args)


def version() -> str:
    try:
        return metadata.version("zenstage")
    except metadata.PackageNotFoundError:  # pragma: no cover - run from a bare checkout
        return "unknown"


def header(s: Settings, out: Path, res: Result, p: params_mod.Params) -> str:
    lines = [
        "zenstage genetic sequence file: the LTL phase's evolved e-puck behaviours",
        f"command: {command_line(s, out)}",
        f"zenstage {version()}",
        f"{s.populations} populations x {s.size} robots, mutation {s.mutation}, rho "
        f"{p.ltl.rho} (eq. (1)); one set per population: its fittest robot",
    ]
    for q in res.populations:
        h = q.history[-1]
        lines.append(
            f"population {q.index}: {q.generation + 1} generations ({q.restarts} restarts), "
            f"best fitness {h['best']:.3f} ({FITNESS_SCALE_S:g} / (t + rho c)), "
            f"{h['goals']}/{s.size} robots reached the goal in the last; its set did in its "
            f"last {h['best_streak']} evaluations in a row"
        )
    return "\n".join(lines)


def plot(res: Result, path: Path, title: str) -> None:
    """Best and mean fitness per generation, one colour per population."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4.5))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for q in res.populations:
        c = colours[q.index % len(colours)]
        g = [h["generation"] for h in q.history]
        ax.plot(g, [h["best"] for h in q.history], "-o", color=c, ms=3, label=f"pop {q.index} best")
        ax.plot(
            g, [h["mean"] for h in q.history], "--", color=c, alpha=0.7, label=f"pop {q.index} mean"
        )
    ax.set_yscale("log")
    ax.set_xlabel("generation")
    ax.set_ylabel(f"fitness {FITNESS_SCALE_S:g} s / (t + ρc)")
    ax.set_title(title, fontsize=8, wrap=True)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7, ncol=2, loc="upper left")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


# -- command line ---------------------------------------------------------------------------
def _bar(s: Settings, p: params_mod.Params):
    from tqdm import tqdm

    total = s.populations * s.size * p.ltl.max_generations
    return tqdm(total=total, unit="eval", file=sys.stderr, dynamic_ncols=True, mininterval=0.5)


def _progress(bar, s: Settings, p: params_mod.Params) -> Callable[[dict], None]:
    rho = p.ltl.rho
    t0 = time.perf_counter()

    def update(ev: dict) -> None:
        pops = ev["populations"]
        if "result" in ev:
            bar.update(1)
        active = [q for q in pops if not q.done]
        # the bar's total: done, plus at most what the active populations have left
        kept = 0 if p.ltl.reevaluate_elite else min(p.ltl.elite, s.size)
        bred = s.size - kept  # evaluations a later generation needs
        bar.total = bar.n + sum(
            sum(not r.evaluated for r in q.robots)
            + (p.ltl.max_generations - q.generation - 1) * bred
            for q in active
        )
        shown = active or pops
        fits = [fitness(r, rho) for q in shown for r in q.robots if r.evaluated]
        rate = ev["evaluations"] / max(time.perf_counter() - t0, 1e-9)
        gens = sorted({q.generation for q in shown})
        bar.set_description(
            f"pops {len(active)}/{len(pops)} gen {gens[0]}"
            + (f"-{gens[-1]}" if len(gens) > 1 else ""),
            refresh=False,
        )
        if fits:
            bar.set_postfix(
                best=f"{max(fits):.2f}",
                mean=f"{np.mean(fits):.2f}",
                evals_s=f"{rate:.1f}",
                refresh=False,
            )

    return update


def resolve_world(path: str) -> str:
    """The world file: as given, else the bundled world of that name."""
    p = Path(path)
    if p.exists():
        return str(p)
    bundled = WORLDS / p.name
    if not p.is_absolute() and bundled.exists():
        return str(bundled)
    raise EvolveError(f"{path}: no such world file")


def settings_from(args: argparse.Namespace) -> Settings:
    if args.populations < 1:
        raise EvolveError(f"--populations must be >= 1, got {args.populations}")
    if args.size < 2:
        raise EvolveError(f"--size must be >= 2 (two different parents), got {args.size}")
    if not 0.0 <= args.mutation <= 1.0:
        raise EvolveError(f"--mutation must be a probability in 0..1, got {args.mutation}")
    if args.workers is not None and args.workers < 1:
        raise EvolveError(f"--workers must be >= 1, got {args.workers}")
    worlds = tuple(resolve_world(w) for w in (args.world or DEFAULT_WORLDS))
    return Settings(worlds, args.populations, args.size, args.mutation, args.seed, args.params)


def _check_world(world: str) -> None:
    """Load the world once here, so a bad file is one line now, not a worker's traceback."""
    from ..server import world as world_mod
    from ..server.worldfile import WorldFileError

    try:
        w = world_mod.load(world, 0)
    except WorldFileError as e:
        raise EvolveError(str(e)) from None
    names = [m.name for m in w.positions]
    if "r0" not in names:
        raise EvolveError(f"{world}: no robot named r0 (has: {', '.join(names) or 'none'})")


def main(args: argparse.Namespace) -> int:
    """The ``zenstage evolve`` entry (arguments from tools/cli.py)."""
    try:
        s = settings_from(args)
        p = params_mod.load(s.params)
        for world in s.worlds:
            _check_world(world)
        out = Path(args.out)
        if not out.parent.exists():
            raise EvolveError(f"--out {out}: no such directory {out.parent}")
        ckpt = checkpoint_path(out)
        resumed = load_checkpoint(ckpt, s) is not None  # refuse another evolution's now
        executor = make_executor(args.workers, args.scheduler)
    except (EvolveError, params_mod.ParamsError) as e:
        print(f"zenstage evolve: {e}", file=sys.stderr)
        return EXIT_USER_ERROR
    if resumed:
        print(f"zenstage evolve: resuming from {ckpt}", file=sys.stderr)
    bar = _bar(s, p)
    try:
        res = evolve(s, out, executor, _progress(bar, s, p))
    except EvolveError as e:
        bar.close()
        print(f"zenstage evolve: {e}", file=sys.stderr)
        return EXIT_USER_ERROR
    except KeyboardInterrupt:
        bar.close()
        print(
            f"zenstage evolve: interrupted; the same command resumes from {ckpt}",
            file=sys.stderr,
        )
        return EXIT_INTERRUPTED
    finally:
        executor.close()
    bar.close()
    genome_mod.write(out, res.sets, header(s, out, res, p))
    png = out.with_suffix(".png")
    plot(res, png, "best (solid) and mean (dashed) fitness per generation\n" + command_line(s, out))
    ckpt.unlink(missing_ok=True)
    for q, st in zip(res.populations, res.sets, strict=True):
        print(
            f"evolve: population {q.index}: best t {st.task_time:g} s, {st.collisions} "
            f"collisions after {q.generation + 1} generations"
        )
    print(
        f"evolve: {res.evaluations} evaluations in {res.wall_s:.1f} s "
        f"({res.evaluations / max(res.wall_s, 1e-9):.1f}/s on {executor.workers} workers); "
        f"wrote {out} and {png}"
    )
    return 0
