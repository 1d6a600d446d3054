"""The idiotypic network (ais-spec sec. 5, 6): fitness eq. (1), matrices P and I, concentrations.

Antibodies are the n behaviour sets of the genome; antigen j is matched by each set's behaviour
for j. Built once (block 3) from the genome:

- mu_i = 1 / ((t_i + rho c_i) sum_k 1 / (t_k + rho c_k)), eq. (1) with rho = 8 [paper]; for
  a set that never reached the goal in the LTL phase (its header's t is ``[ltl]
  time_limit_s``) t_i is read as t_i e^w, w = ``[genome] unfinished_weight`` (chosen; 0 is the
  paper's t; :func:`eq1_times`);
- P_ij = score_ij mu_i (the paratope) [paper], changed every cycle by reinforcement;
- I_ij = 1 where P_ij is the minimum of column j, else 0 (the idiotope) [paper], fixed. With
  tied minima the first set gets the 1 (zenstage's reading of "the element").

Selection without the network (RL only) runs argmax_i P_ij [paper]. Candidates within
``[selection] tie_tolerance`` of the best count as ties and are broken at random by the robot's
generator (zenstage's choice): when every antibody has failed for an antigen their scores have
all clipped to about 0, and a fixed order, or the idiotypic terms' tiny differences, would
retry the same failed antibody for ever. With it (Farmer-style,
zenstage's reconstruction; constants k1, k2, b, k3, c_min in defaults.toml):

1. S_i = P_ij; the round-1 winner w = argmax_i S_i c_i (:meth:`Network.match`);
2. stimulation st_i = sum_k P_ik I_wk (i's paratope recognises w's idiotope), suppression
   su_i = sum_k P_wk I_ik (w's paratope recognises i's idiotope);
3. S'_i = S_i + (c_w / n) (k1 st_i - k2 su_i);
4. c_i <- max(c_min, c_i + b (S'_i - mean S') c_i - k3 c_i), rescaled so that sum c = n;
5. the executed antibody is argmax_i S'_i c_i (with the new concentrations).

Two baselines say what the network adds (issue 23; zenstage's, not the paper's). Both keep
block 8 (reinforcement scores the executed behaviour and updates P as in RL only) and leave the
concentrations at 1.0:

- ``single``: the fittest set alone, never switching: the set with the highest mu_i of eq. (1)
  (the lowest t + rho c of its header, t as :func:`eq1_times` reads it; ties: the lowest
  index) runs for every antigen (:attr:`Network.fittest`);
- ``random``: for antigen j one of the antibodies that may run (:meth:`Network.eligible`, the
  same ``[selection] min_score`` gate as RL only; all n sets by default) drawn uniformly by the
  robot's seeded generator each cycle (:meth:`Network.select_random`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .antigens import N_ANTIGENS
from .genome import Behaviour, Genome
from .params import Idiotypic, Params

RL = "rl"
IDIOTYPIC = "idiotypic"
#: the fittest set alone for the whole run (a baseline)
SINGLE = "single"
#: a uniformly random eligible set each cycle (a baseline)
RANDOM = "random"
MODES = (IDIOTYPIC, RL, SINGLE, RANDOM)


def relative_fitness(
    task_times: np.ndarray | list[float], collisions: np.ndarray | list[float], rho: float
) -> np.ndarray:
    """Eq. (1): mu_i = 1 / ((t_i + rho c_i) sum_k (t_k + rho c_k)^-1); the mu sum to 1."""
    cost = np.asarray(task_times, dtype=float) + rho * np.asarray(collisions, dtype=float)
    if np.any(cost <= 0):
        raise ValueError("eq. (1) needs t + rho c > 0 for every set")
    inverse = 1.0 / cost
    return inverse / inverse.sum()


def eq1_times(task_times: list[float], params: Params) -> list[float]:
    """The t of eq. (1) for each set: its header's task time, or t e^w for a set whose task time
    is the LTL's time limit (it never reached the goal; w = ``[genome] unfinished_weight``).

    The paper's five sets all reached the goal, so its eq. (1) never met a time-out. The LTL
    ranks a time-out by t e^(w (1 - progress)) (``[ltl] timeout_weight``); the header keeps no
    progress, so a set that never finished is costed as one that covered none of the route.
    """
    w, limit = params.genome.unfinished_weight, params.ltl.time_limit_s
    return [t * math.exp(w) if t >= limit else t for t in task_times]


def argmax(
    values: list[float],
    rng: np.random.Generator | None = None,
    tolerance: float = 0.0,
    allowed: list[int] | None = None,
    current: int = -1,
) -> int:
    """Index of the largest value; values within ``tolerance`` of it are ties.

    Only indices in ``allowed`` (all if None or empty) compete. Among ties ``current`` (the
    antibody now running) stays if it is one; otherwise ``rng`` draws one, or without ``rng``
    the first wins. Plain Python: the network is tiny (n x 8), and numpy's per-call cost would
    dominate the controller's time.
    """
    idx = allowed or range(len(values))
    top = max([values[i] for i in idx]) - tolerance
    ties = [i for i in idx if values[i] >= top]
    if len(ties) == 1 or current in ties:
        return ties[0] if len(ties) == 1 else current
    if rng is None:
        return ties[0]
    return ties[int(rng.random() * len(ties))]


def idiotope(P: np.ndarray) -> np.ndarray:
    """I: 1.0 at the (first) minimum of each column of P, 0.0 elsewhere."""
    idio = np.zeros_like(P, dtype=float)
    idio[np.argmin(P, axis=0), np.arange(P.shape[1])] = 1.0
    return idio


class Match(NamedTuple):
    """Steps 1-3 of one idiotypic cycle (block 9): what the choice is made from."""

    strength: list[float]  # S_i
    winner: int  # round-1 w
    stimulation: list[float]  # st_i
    suppression: list[float]  # su_i
    adjusted: list[float]  # S'_i


class Network:
    """P, I, the scores behind P and the antibody concentrations of one robot.

    ``scores``, ``P``, ``I`` and ``c`` are plain lists (rows = antibodies): the controller runs
    every 100 ms on matrices of 5 x 8, where Python arithmetic is several times faster than
    numpy's call overhead. ``matrices()`` gives numpy copies.
    """

    def __init__(self, genome: Genome, params: Params) -> None:
        self.n = genome.n
        times = eq1_times([s.task_time for s in genome.sets], params)
        collisions = [s.collisions for s in genome.sets]
        rho = params.fitness.rho
        mu = relative_fitness(times, collisions, rho)
        #: the set with the highest mu (lowest t + rho c; ties: the lowest index), ``single``'s
        cost = [t + rho * c for t, c in zip(times, collisions, strict=True)]
        self.fittest: int = min(range(self.n), key=cost.__getitem__)
        scores = np.array([[b.score for b in s.behaviours] for s in genome.sets], dtype=float)
        P = scores * mu[:, None]
        idio = idiotope(P)
        self.mu: list[float] = mu.tolist()
        self.scores: list[list[float]] = scores.tolist()
        self.P: list[list[float]] = P.tolist()
        self.I: list[list[float]] = idio.tolist()
        #: the antigens (columns) of each antibody's idiotope, where I_ik = 1
        self.idiotope_columns = [[k for k in range(N_ANTIGENS) if row[k]] for row in self.I]
        #: the antibody whose idiotope holds column j (the minimum of column j)
        self.column_holder = np.argmin(P, axis=0).tolist()
        #: link[a][b] = sum_k P_bk I_ak: b's paratope against a's idiotope, so that for the
        #: winner w, st_i = link[w][i] and su_i = link[i][w]. Kept up to date by reinforce.
        self.link = [
            [sum([row[k] for k in cols]) for row in self.P] for cols in self.idiotope_columns
        ]
        self.behaviours = [list(s.behaviours) for s in genome.sets]
        #: the scores each behaviour started with (the genome's; a replacement's own)
        self.initial: list[list[float]] = [list(row) for row in self.scores]
        self.score_min = params.reinforcement.score_min
        self.score_max = params.reinforcement.score_max
        self.restore = params.reinforcement.restore
        self.k: Idiotypic = params.idiotypic
        self.tie = params.selection.tie_tolerance
        self.min_score = params.selection.min_score
        self.keep = params.selection.keep_current
        self.c = [1.0] * self.n  # the spec's start: 1.0 each, summing to n

    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Numpy copies of P, I and the concentrations."""
        return np.array(self.P), np.array(self.I), np.array(self.c)

    # -- block 8 --------------------------------------------------------------------------
    def reinforce(self, i: int, j: int, reward: float) -> None:
        """Add ``reward`` to score_ij (clipped to the score range) and update P_ij.

        Once every antibody's score for antigen j is below ``[selection] min_score`` (all have
        failed here), each is restored to ``[reinforcement] restore`` times the score it
        started with (0: never), so the network tries them again in the genome's order.
        """
        self._set_score(i, j, min(self.score_max, max(self.score_min, self.scores[i][j] + reward)))
        if self.restore > 0 and all(row[j] < self.min_score for row in self.scores):
            for k in range(self.n):
                self._set_score(k, j, self.restore * self.initial[k][j])

    def eligible(self, j: int) -> list[int]:
        """The antibodies that may run for antigen j: score_ij >= min_score (all if none is)."""
        floor = self.min_score
        return [i for i, row in enumerate(self.scores) if row[j] >= floor] or list(range(self.n))

    def replace(self, i: int, j: int, behaviour: Behaviour) -> None:
        """Antibody i's behaviour for antigen j becomes ``behaviour``, scored its own score.

        The LTL's RL-assisted GA does this to a behaviour whose score has fallen too low; I
        stays as built (the paper fixes it for the run).
        """
        if behaviour.antigen != j:
            raise ValueError(f"a behaviour for antigen {behaviour.antigen} cannot match {j}")
        self.behaviours[i][j] = behaviour
        self.initial[i][j] = float(behaviour.score)
        self._set_score(i, j, float(behaviour.score))

    def _set_score(self, i: int, j: int, s: float) -> None:
        self.scores[i][j] = s
        row = self.P[i]
        row[j] = s * self.mu[i]
        a = self.column_holder[j]
        self.link[a][i] = sum([row[k] for k in self.idiotope_columns[a]])

    # -- block 9 --------------------------------------------------------------------------
    def select_rl(self, j: int, rng: np.random.Generator | None = None, current: int = -1) -> int:
        """RL only: the eligible antibody with the highest P for antigen j."""
        cur = current if self.keep else -1
        return argmax([row[j] for row in self.P], rng, self.tie, self.eligible(j), cur)

    def select_random(self, j: int, rng: np.random.Generator) -> int:
        """The ``random`` baseline: one eligible antibody for antigen j, uniformly from ``rng``."""
        allowed = self.eligible(j)
        return allowed[int(rng.integers(len(allowed)))]

    def match(self, j: int, rng: np.random.Generator | None = None) -> Match:
        """Steps 1-3 for antigen j: S, the round-1 winner w (among the eligible antibodies),
        stimulation st_i = link[w][i], suppression su_i = link[i][w] and S'."""
        c, link = self.c, self.link
        S = [row[j] for row in self.P]
        w = argmax([s * ci for s, ci in zip(S, c, strict=True)], rng, self.tie, self.eligible(j))
        st = link[w]
        su = [row[w] for row in link]
        f = c[w] / self.n
        k1, k2 = f * self.k.k1, f * self.k.k2
        adjusted = [S[i] + k1 * st[i] - k2 * su[i] for i in range(self.n)]
        return Match(S, w, list(st), su, adjusted)

    # -- block 10 -------------------------------------------------------------------------
    def update_concentrations(self, adjusted: list[float]) -> None:
        """Step 4: grow antibodies matched above the mean, decay all, floor, rescale to n."""
        mean = sum(adjusted) / len(adjusted)
        b, keep, floor = self.k.b, 1.0 - self.k.k3, self.k.c_min
        # c_i + b (S'_i - mean) c_i - k3 c_i, floored
        c = [
            max(floor, ci * (keep + b * (a - mean))) for ci, a in zip(self.c, adjusted, strict=True)
        ]
        scale = self.n / sum(c)
        self.c = [ci * scale for ci in c]

    def choose(
        self,
        adjusted: list[float],
        j: int,
        rng: np.random.Generator | None = None,
        current: int = -1,
    ) -> int:
        """Step 5: the antibody to execute, argmax S'_i c_i over the eligible antibodies."""
        cur = current if self.keep else -1
        values = [a * ci for a, ci in zip(adjusted, self.c, strict=True)]
        return argmax(values, rng, self.tie, self.eligible(j), cur)
