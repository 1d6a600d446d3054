"""The LTL phase's genetic algorithm: robots, crossover, mutation, roulette, populations.

The transfer paper's sec. 3.2 and ais-spec sec. 4 (see ``evolve.py`` for the whole
procedure). Pure functions of their inputs and generators, so a seed gives the same evolution
on any number of workers.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from ..stl import genome as genome_mod
from ..stl import params as params_mod
from ..stl.antigens import TARGET_UNSEEN
from ..stl.genome import FIELDS, Behaviour
from ..stl.network import relative_fitness

#: Fitness as plotted and shown: FITNESS_SCALE_S / (t + rho c), so a 100 s clean run scores 10.
FITNESS_SCALE_S = 1000.0
#: The attributes a mutation may redraw (all but the antigen and the score).
GENES = FIELDS[1:-1]
#: Numeric attributes averaged when both parents' behaviours share T (D is categorical).
AVERAGED = ("S", "F", "A", "Rf", "Ra")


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
        """Take an evaluation's result: the mean of its figures over every evaluation so far
        (a robot that keeps its place must keep being good), and the behaviours the run left.

        A robot's first run keeps what its run learned (the RL-assisted part). An elite's
        re-run keeps them only if it reached the goal in every world: a failed re-run's
        replacements were exploration, and must not undo the behaviours that made it an elite.
        """
        n = self.evaluations
        if n == 0 or res["status"] == "goal":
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
    #: a genetic sequence file whose sets start the populations (``--start``), or None: random
    start: str | None = None

    def as_dict(self) -> dict:
        d = dict(self.__dict__)
        d["worlds"] = list(self.worlds)
        return d


def eval_seed(seed: int, population: int, generation: int, robot: int) -> int:
    """The seed of one evaluation, from the run's seed and where the robot stands."""
    ss = np.random.SeedSequence([seed, population, generation, robot])
    return int(ss.generate_state(1, np.uint32)[0])


def seeded_robots(
    start: genome_mod.BehaviourSet, size: int, rate: float, rng: np.random.Generator, p
) -> list[Robot]:
    """Generation 0 grown from an evolved set (``--start``, chosen): the set as it is, and
    ``size - 1`` variants of it whose "target unseen" behaviour is drawn anew (score
    ``[ltl] initial_score``), each attribute of the others redrawn with probability ``rate``.

    Issue 23's diagnosis: the rooms' sets answer "target unseen" with a tight circle, which in
    a room soon meets a wall or a marker and in the open room meets nothing; their other
    behaviours (obstacles, the target in view) serve in both. So the search starts where the
    fault is, while the room skills the set was certified for stay in every robot.
    """
    lim = genome_mod.limits(p)
    own = list(start.behaviours)
    robots = [Robot(own)]
    for _ in range(size - 1):
        fresh = genome_mod.random_behaviour(TARGET_UNSEEN, rng, p, p.ltl.initial_score)
        robots.append(Robot([fresh, *mutate(own[1:], rate, rng, lim)]))
    return robots


def initial_populations(s: Settings, p: params_mod.Params) -> list[Population]:
    """Generation 0 of every population: random robots, or, with ``s.start``, population k
    grown from that file's set k (k modulo its number of sets)."""
    sets = genome_mod.read(s.start, p).sets if s.start else None
    pops = []
    for k in range(s.populations):
        rng = np.random.default_rng(np.random.SeedSequence([s.seed, k, 0x47A]))
        if sets:
            robots = seeded_robots(sets[k % len(sets)], s.size, s.mutation, rng, p)
        else:
            robots = [random_robot(rng, p) for _ in range(s.size)]
        pops.append(Population(k, rng, robots))
    return pops


def close_generation(q: Population, s: Settings, p: params_mod.Params) -> None:
    """Record generation q.generation, decide whether q stops or restarts, else breed on.

    A population converges when one of its robots has reached the goal in every world in each
    of its last ``[ltl] converge_runs`` evaluations (an elite runs again every generation, so
    this takes that many generations of staying on top); that robot becomes its set. An
    attempt in which no robot has reached the goal in every world after
    ``[ltl] restart_generations`` generations starts again from new random robots (drawn from
    the population's own generator, so the populations still never mix).
    ``[ltl] max_generations`` ends it in any case.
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
