"""The idiotypic network (ais-spec sec. 5, 6): fitness eq. (1), matrices P and I, concentrations.

Antibodies are the n behaviour sets of the genome; antigen j is matched by each set's behaviour
for j. Built once (block 3) from the genome:

- mu_i = 1 / ((t_i + rho c_i) sum_k 1 / (t_k + rho c_k)), eq. (1) with rho = 8 [paper];
- P_ij = score_ij mu_i (the paratope) [paper], changed every cycle by reinforcement;
- I_ij = 1 where P_ij is the minimum of column j, else 0 (the idiotope) [paper], fixed. With
  tied minima the first set gets the 1 (zenstage's reading of "the element").

Selection without the network (RL only) runs argmax_i P_ij [paper]. Candidates within
``[selection] tie_tolerance`` of the best count as ties and are broken at random by the robot's
generator (zenstage's choice): when every antibody has failed for an antigen their scores have
all clipped to about 0, and a fixed order, or the idiotypic terms' tiny differences, would
retry the same failed antibody for ever. With it (Farmer-style,
zenstage's reconstruction; constants k1, k2, b, k3, c_min in defaults.toml):

1. S_i = P_ij; the round-1 winner w = argmax_i S_i c_i;
2. stimulation st_i = sum_k P_ik I_wk (i's paratope recognises w's idiotope), suppression
   su_i = sum_k P_wk I_ik (w's paratope recognises i's idiotope);
3. S'_i = S_i + (c_w / n) (k1 st_i - k2 su_i);
4. c_i <- max(c_min, c_i + b (S'_i - mean S') c_i - k3 c_i), rescaled so that sum c = n;
5. the executed antibody is argmax_i S'_i c_i (with the new concentrations).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .antigens import N_ANTIGENS
from .genome import Genome
from .params import Idiotypic, Params

RL = "rl"
IDIOTYPIC = "idiotypic"
MODES = (IDIOTYPIC, RL)


def relative_fitness(
    task_times: np.ndarray | list[float], collisions: np.ndarray | list[float], rho: float
) -> np.ndarray:
    """Eq. (1): mu_i = 1 / ((t_i + rho c_i) sum_k (t_k + rho c_k)^-1); the mu sum to 1."""
    cost = np.asarray(task_times, dtype=float) + rho * np.asarray(collisions, dtype=float)
    if np.any(cost <= 0):
        raise ValueError("eq. (1) needs t + rho c > 0 for every set")
    inverse = 1.0 / cost
    return inverse / inverse.sum()


def argmax(
    values: np.ndarray, rng: np.random.Generator | None = None, tolerance: float = 0.0
) -> int:
    """Index of the largest value; values within ``tolerance`` of it are ties for ``rng``.

    Without ``rng`` the first of the ties wins.
    """
    top = np.flatnonzero(values >= values.max() - tolerance)
    if len(top) == 1 or rng is None:
        return int(top[0])
    return int(top[rng.integers(len(top))])


def idiotope(P: np.ndarray) -> np.ndarray:
    """I: 1.0 at the (first) minimum of each column of P, 0.0 elsewhere."""
    idio = np.zeros_like(P, dtype=float)
    idio[np.argmin(P, axis=0), np.arange(P.shape[1])] = 1.0
    return idio


@dataclass(frozen=True)
class Match:
    """Blocks 9-10 of one idiotypic cycle, kept for logs and tests."""

    strength: np.ndarray  # S_i
    winner: int  # round-1 w
    stimulation: np.ndarray  # st_i
    suppression: np.ndarray  # su_i
    adjusted: np.ndarray  # S'_i
    chosen: int  # argmax S'_i c_i after the concentration update


class Network:
    """P, I, the scores behind P and the antibody concentrations of one robot."""

    def __init__(self, genome: Genome, params: Params) -> None:
        self.n = genome.n
        self.mu = relative_fitness(
            [s.task_time for s in genome.sets],
            [s.collisions for s in genome.sets],
            params.fitness.rho,
        )
        self.scores = np.array(
            [[b.score for b in s.behaviours] for s in genome.sets], dtype=float
        ).reshape(self.n, N_ANTIGENS)
        self.P = self.scores * self.mu[:, None]
        self.I = idiotope(self.P)
        self.behaviours = [s.behaviours for s in genome.sets]
        self.score_min = params.reinforcement.score_min
        self.score_max = params.reinforcement.score_max
        self.k: Idiotypic = params.idiotypic
        self.tie = params.selection.tie_tolerance
        self.c = np.full(self.n, float(self.k.c_init))
        self.c *= self.n / self.c.sum()

    # -- block 8 --------------------------------------------------------------------------
    def reinforce(self, i: int, j: int, reward: float) -> None:
        """Add ``reward`` to score_ij (clipped to the score range) and update P_ij."""
        s = min(self.score_max, max(self.score_min, self.scores[i, j] + reward))
        self.scores[i, j] = s
        self.P[i, j] = s * self.mu[i]

    # -- block 9 --------------------------------------------------------------------------
    def select_rl(self, j: int, rng: np.random.Generator | None = None) -> int:
        """RL only: the antibody with the highest P for antigen j."""
        return argmax(self.P[:, j], rng, self.tie)

    def match(
        self, j: int, rng: np.random.Generator | None = None
    ) -> tuple[np.ndarray, int, np.ndarray, np.ndarray, np.ndarray]:
        """Steps 1-3: S, the round-1 winner w, stimulation, suppression and S'."""
        S = self.P[:, j].copy()
        w = argmax(S * self.c, rng, self.tie)
        st = self.P @ self.I[w]
        su = self.I @ self.P[w]
        adjusted = S + (self.c[w] / self.n) * (self.k.k1 * st - self.k.k2 * su)
        return S, w, st, su, adjusted

    # -- block 10 -------------------------------------------------------------------------
    def update_concentrations(self, adjusted: np.ndarray) -> None:
        """Step 4: grow antibodies matched above the mean, decay all, floor, rescale to n."""
        c = self.c
        c = c + self.k.b * (adjusted - adjusted.mean()) * c - self.k.k3 * c
        c = np.maximum(self.k.c_min, c)
        self.c = c * (self.n / c.sum())

    def choose(self, adjusted: np.ndarray, rng: np.random.Generator | None = None) -> int:
        """Step 5: the antibody to execute, argmax S'_i c_i."""
        return argmax(adjusted * self.c, rng, self.tie)

    def select_idiotypic(self, j: int, rng: np.random.Generator | None = None) -> Match:
        """Steps 1-5 for antigen j: the match, the concentration update and the choice."""
        S, w, st, su, adjusted = self.match(j, rng)
        self.update_concentrations(adjusted)
        chosen = self.choose(adjusted, rng)
        return Match(S, w, st, su, adjusted, chosen)
