"""The LTL phase's populations: their state, how generation 0 is grown (random robots or an
evolved set's variants, ``--start``/``--vary``), and how a generation closes (converge,
restart, breed). The operators on robots are in ``ga.py``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..stl import genome as genome_mod
from ..stl import params as params_mod
from ..stl.antigens import TARGET_UNSEEN
from .ga import Robot, fitness, mutate, next_generation, random_robot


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

    def chosen(self, ltl: params_mod.Ltl) -> Robot:
        """The population's set: of the robots whose record certifies them
        (:meth:`Robot.certified` >= ``converge_runs``), else of those on their way there, the
        likeliest (:meth:`Robot.rank`), then the fittest; with neither, the fittest."""
        on_way = [r for r in self.robots if r.certified(ltl) > 0]
        done = [r for r in on_way if r.certified(ltl) >= ltl.converge_runs]
        pool = done or on_way or self.robots
        return min(pool, key=lambda r: (*(r.rank(ltl) if on_way else (0,) * 3), r.cost(ltl.rho)))


#: ``--vary``: which behaviours the GA's mutation redraws (chosen). "unseen", with ``--start``:
#: only "target unseen", so every robot keeps the room skills its start set was certified for
#: and the search is over the one behaviour issue 23's diagnosis names (the RL's replacements
#: during a robot's first run may still change any behaviour, as in every LTL run).
VARY: dict[str, frozenset[int] | None] = {"all": None, "unseen": frozenset({TARGET_UNSEEN})}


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
    #: which behaviours mutation redraws (``--vary``, a key of :data:`VARY`)
    vary: str = "all"
    #: specialists (``--group``): (populations, worlds) pairs; a population named in one
    #: evolves in that group's worlds alone, the others in all of ``worlds``
    groups: tuple[tuple[tuple[int, ...], tuple[str, ...]], ...] = ()

    def worlds_of(self, population: int) -> tuple[str, ...]:
        """The worlds population ``population`` evolves in."""
        for pops, worlds in self.groups:
            if population in pops:
                return worlds
        return self.worlds

    @property
    def varied(self) -> frozenset[int] | None:
        """The antigens whose behaviours mutate, or None: all of them."""
        return VARY[self.vary]

    def as_dict(self) -> dict:
        d = dict(self.__dict__)
        d["worlds"] = list(self.worlds)
        d["groups"] = [[list(pops), list(worlds)] for pops, worlds in self.groups]
        return d


def eval_seed(seed: int, population: int, generation: int, robot: int) -> int:
    """The seed of one evaluation, from the run's seed and where the robot stands."""
    ss = np.random.SeedSequence([seed, population, generation, robot])
    return int(ss.generate_state(1, np.uint32)[0])


def seeded_robots(
    start: genome_mod.BehaviourSet,
    size: int,
    rate: float,
    rng: np.random.Generator,
    p,
    antigens: frozenset[int] | None = None,
) -> list[Robot]:
    """Generation 0 grown from an evolved set (``--start``, chosen): the set as it is, and
    ``size - 1`` variants of it whose "target unseen" behaviour is drawn anew (score
    ``[ltl] initial_score``), each attribute of the others redrawn with probability ``rate``
    (with ``antigens`` = :data:`VARY` "unseen", the others stay as they are).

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
        robots.append(Robot([fresh, *mutate(own[1:], rate, rng, lim, antigens)]))
    return robots


def initial_populations(s: Settings, p: params_mod.Params) -> list[Population]:
    """Generation 0 of every population: random robots, or, with ``s.start``, population k
    grown from that file's set k (k modulo its number of sets)."""
    sets = genome_mod.read(s.start, p).sets if s.start else None
    pops = []
    for k in range(s.populations):
        rng = np.random.default_rng(np.random.SeedSequence([s.seed, k, 0x47A]))
        if sets:
            robots = seeded_robots(sets[k % len(sets)], s.size, s.mutation, rng, p, s.varied)
        else:
            robots = [random_robot(rng, p) for _ in range(s.size)]
        pops.append(Population(k, rng, robots))
    return pops


def close_generation(q: Population, s: Settings, p: params_mod.Params) -> None:
    """Record generation q.generation, decide whether q stops or restarts, else breed on.

    A population converges when one of its robots has ``[ltl] converge_runs`` evaluations
    and failed in no world more than ``converge_failures`` times (with converge_failures < 0:
    reached the goal in every world in each of its last converge_runs evaluations); an elite
    runs again every generation, so this takes that many generations of staying on top. That
    robot becomes its set. An
    attempt in which no robot has reached the goal in every world after
    ``[ltl] restart_generations`` generations starts again from new random robots, or with
    ``--start`` from new variants of its start set (drawn from the population's own generator,
    so the populations still never mix).
    ``[ltl] max_generations`` ends it in any case.
    """
    ltl = p.ltl
    rho = ltl.rho
    fits = [fitness(r, rho) for r in q.robots]
    best = q.fittest(rho)
    record = q.chosen(ltl).certified(ltl)
    q.found = q.found or any(r.status == "goal" for r in q.robots)
    q.history.append(
        {
            "generation": q.generation,
            "best": max(fits),
            "mean": float(np.mean(fits)),
            "best_t": best.task_time,
            "best_c": best.collisions,
            "best_streak": max(r.streak for r in q.robots),
            "best_record": record,
            "goals": sum(r.status == "goal" for r in q.robots),
            "restarts": q.restarts,
        }
    )
    if record >= ltl.converge_runs or q.generation + 1 >= ltl.max_generations:
        q.done = True
        return
    q.generation += 1
    if not q.found and q.generation - q.start >= ltl.restart_generations:
        if s.start:
            own = genome_mod.read(s.start, p).sets
            q.robots = seeded_robots(
                own[q.index % len(own)], s.size, s.mutation, q.rng, p, s.varied
            )
        else:
            q.robots = [random_robot(q.rng, p) for _ in q.robots]
        q.start, q.restarts = q.generation, q.restarts + 1
        return
    q.robots = next_generation(q.robots, p, s.mutation, q.rng, s.varied)
