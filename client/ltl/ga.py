"""The LTL phase's genetic algorithm: robots, crossover, mutation, roulette (the populations
they live in: ``population.py``).

The transfer paper's sec. 3.2 and ais-spec sec. 4 (see ``evolve.py`` for the whole
procedure). Pure functions of their inputs and generators, so a seed gives the same evolution
on any number of workers.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ..stl import genome as genome_mod
from ..stl import params as params_mod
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
    #: per world (file name): its evaluations that did not reach the goal there
    fails: dict[str, int] = dataclasses.field(default_factory=dict)
    #: its evaluations that reached the goal in every world
    clean: int = 0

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
        self.clean += res["status"] == "goal"
        fails = dict(self.fails)  # a new dict: an elite's copies (dataclasses.replace) share it
        for run in res.get("runs", ()):
            fails[run["world"]] = fails.get(run["world"], 0) + (run["status"] != "goal")
        self.fails = fails
        self.due = False

    def most_fails(self) -> int:
        """Its failures in the world it failed in most often (0 if it never failed)."""
        return max(self.fails.values(), default=0)

    def certified(self, ltl: params_mod.Ltl) -> int:
        """How far its record goes to certifying it as a population's set (``[ltl]``
        converge_runs and converge_failures), 0 if not at all: with converge_failures < 0 its
        run of goals in every world (``streak``); else its evaluations, as long as it has not
        failed more than converge_failures times in any one world."""
        if ltl.converge_failures < 0:
            return self.streak
        if self.evaluations == 0 or self.most_fails() > ltl.converge_failures:
            return 0
        return self.evaluations

    def rank(self, ltl: params_mod.Ltl) -> tuple[int, int, int]:
        """Lower is a likelier set: with converge_failures < 0 the longer run of goals; else
        more evaluations at the goal in every world, then more evaluations, then fewer
        failures in its worst world. A robot two evaluations along that failed the open room
        twice is less likely to be certified than a newcomer at the goal everywhere; one at
        the goal everywhere once in two evaluations is more (a newcomer's one goal may be a
        lucky layout, and must not end a record that has shown more)."""
        if ltl.converge_failures < 0:
            return (-self.streak, 0, 0)
        return (-self.clean, -self.evaluations, self.most_fails())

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
            "fails": self.fails,
            "clean": self.clean,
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
            dict(d.get("fails", {})),  # a checkpoint from before per-world failures
            int(d.get("clean", 0)),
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
    behaviours: list[Behaviour],
    rate: float,
    rng: np.random.Generator,
    lim: dict,
    antigens: frozenset[int] | None = None,
) -> list[Behaviour]:
    """Each attribute of each behaviour redrawn within its limits with probability ``rate``;
    with ``antigens``, only the behaviours for those antigens (the others pass unchanged)."""
    out = []
    for b in behaviours:
        if antigens is not None and b.antigen not in antigens:
            out.append(b)
            continue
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
    robots: list[Robot],
    p: params_mod.Params,
    rate: float,
    rng: np.random.Generator,
    antigens: frozenset[int] | None = None,
) -> list[Robot]:
    """Elites unchanged, then children of roulette-wheel parent pairs, mutated (with
    ``antigens``, only those antigens' behaviours: see :data:`VARY`).

    The elites are the ``[ltl] elite`` fittest robots and, when another robot's record is
    on its way to certifying it (:meth:`Robot.certified`), the likeliest of those
    (:meth:`Robot.rank`): the champion. A newcomer's one lucky run can beat a champion's mean,
    but must not end its record before it has shown whether it is robust (the population
    converges on a long enough record).
    """
    rho = p.ltl.rho
    costs = [r.cost(rho) for r in robots]
    mu = relative_fitness([r.selection_time() for r in robots], [r.collisions for r in robots], rho)
    order = sorted(range(len(robots)), key=lambda k: (costs[k], k))
    keep = order[: min(p.ltl.elite, len(robots))]
    record = [r.certified(p.ltl) for r in robots]
    champions = sorted(
        (k for k in range(len(robots)) if record[k] > 0),
        key=lambda k: (*robots[k].rank(p.ltl), costs[k], k),
    )
    if champions and champions[0] not in keep and len(keep) < len(robots):
        keep.append(champions[0])
    out = [dataclasses.replace(robots[k], due=p.ltl.reevaluate_elite) for k in keep]
    lim = genome_mod.limits(p)
    while len(out) < len(robots):
        i = roulette(mu, rng)
        j = roulette(mu, rng, exclude=i)
        child = crossover(robots[i], robots[j], rng)
        out.append(Robot(mutate(child, rate, rng, lim, antigens)))
    return out


def fitness(robot: Robot, rho: float) -> float:
    """The fitness shown and plotted: FITNESS_SCALE_S / (t + rho c)."""
    return FITNESS_SCALE_S / robot.cost(rho)
