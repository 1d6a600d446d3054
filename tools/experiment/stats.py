"""Statistics of the transfer experiment (Whitbrook et al., section 4 and Table 2).

Per world i: task time t (s) and collisions c of every run, the score of eq. (4)
phi = (t + sigma_i c) / 2 with sigma_i = mean t / mean c over all runs of the world, good and
bad runs, fails, and two-tailed t-tests of idiotypic against reinforcement-learning-only runs
(paired where the worlds are re-laid out per pair, S3), significant at 99%. zenstage's two
baselines (``single``: the fittest set alone; ``random``: a random set each cycle) are
summed up the same way, with sigma and the good/bad bar of the paper's two modes (so adding
them moves none of the paper's figures), and idiotypic is tested against each of them as
against rl.

Pure functions over numpy arrays and run records (dicts, one per line of ``runs.jsonl``); no
plotting and no printing here.

zenstage's choices where the paper gives no rule are marked [chosen]:

* sigma when mean c == 0: sigma = mean t, i.e. the mean collision count is taken as 1. Every c
  is then 0, so phi = t / 2 whatever sigma is; the value only keeps sigma finite and printable.
* bad runs: the k = ceil(10% of n) highest phis of the world (integer arithmetic, so 30 runs give
  3, not ceil(0.1 * 30) = 4 from float rounding), ties at the k-th value included. The paper's
  own B% add up to more than 10% of its 60 runs per world (S1: 1 + 9 = 10 runs, S2: 3 + 18 = 21,
  S3: 2 + 11 = 13), so its rule was probably not a count of runs; ``rule="range"`` offers the
  other reading, phi in the worst 10% of the world's phi range.
* t-tests: Student's (pooled variance, ``equal_var=True``) for unpaired data, as statistics
  packages defaulted to in the paper's era; nan for degenerate data (fewer than 2 values or
  pairs, zero variance), never a warning.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterable, Mapping, Sequence

import numpy as np
import scipy.stats

# MODES, the controller modes of the experiment: with idiotypic effects and reinforcement only
# [paper], then the baselines single and random [zenstage's].
from ...client.stl.network import IDIOTYPIC, MODES, RANDOM, RL, SINGLE

#: The paper's two modes: sigma and the good/bad bar are theirs; the baselines are measured
#: against them.
PAPER_MODES = (IDIOTYPIC, RL)
#: The modes idiotypic runs are tested against, the paper's first.
COMPARED = (RL, SINGLE, RANDOM)
#: Worlds whose idiotypic run k and rl run k share a layout and seed, so tests pair them [paper].
PAIRED_WORLDS = frozenset({"s3"})
#: Significance level of the paper's comparisons [paper].
SIGNIFICANCE_LEVEL = 0.99
#: Bad runs: the worst this many percent of a world's runs [paper]; an integer on purpose.
BAD_PERCENT = 10
#: Rules for bad runs: "count" (worst ceil(10% n) runs) or "range" (worst 10% of phi's range).
BAD_RULES = ("count", "range")
#: The outcome of a run that reached its goal; anything else (a timeout at 900 s) is a fail.
GOAL = "goal"

#: The paper's Table 2: per world and mode mean t (s), mean c, mean phi, G%, B%, F%; and per
#: world its "significance" columns for t, c, phi, in percent (read as 100 (1 - p)).
PAPER_TABLE2: dict[str, dict[str, dict[str, float]]] = {
    "s1": {
        "idiotypic": {"t": 176, "c": 2, "phi": 166, "G": 70, "B": 3, "F": 0},
        "rl": {"t": 336, "c": 4, "phi": 346, "G": 47, "B": 30, "F": 17},
        "significance": {"t": 100, "c": 96, "phi": 100},
    },
    "s2": {
        "idiotypic": {"t": 309, "c": 2, "phi": 287, "G": 27, "B": 10, "F": 0},
        "rl": {"t": 513, "c": 5, "phi": 535, "G": 13, "B": 60, "F": 17},
        "significance": {"t": 100, "c": 98, "phi": 100},
    },
    "s3": {
        "idiotypic": {"t": 160, "c": 2, "phi": 233, "G": 43, "B": 7, "F": 0},
        "rl": {"t": 395, "c": 1, "phi": 322, "G": 37, "B": 37, "F": 7},
        "significance": {"t": 100, "c": 56, "phi": 97},
    },
}
#: Runs per world and mode in the paper [paper].
PAPER_RUNS_PER_MODE = 30


def _array(x: Iterable[float]) -> np.ndarray:
    return np.asarray(list(x) if not isinstance(x, np.ndarray) else x, dtype=float).ravel()


def sigma(t: Iterable[float], c: Iterable[float]) -> float:
    """sigma_i = mean t / mean c over all runs (both modes) of one world, in s per collision.

    [chosen] If mean c == 0 (no collisions at all), sigma = mean t: phi is then t / 2 for any
    sigma, and this keeps sigma finite. Raises ValueError on no runs or a length mismatch.
    """
    t, c = _array(t), _array(c)
    if t.size == 0 or t.size != c.size:
        raise ValueError(f"sigma needs equally many t and c values, got {t.size} and {c.size}")
    mean_t, mean_c = float(t.mean()), float(c.mean())
    return mean_t if mean_c == 0 else mean_t / mean_c


def phi(t: Iterable[float], c: Iterable[float], sigma_i: float) -> np.ndarray:
    """Eq. (4): phi = (t + sigma_i c) / 2 per run, in s; lower is better."""
    t, c = _array(t), _array(c)
    if t.size != c.size:
        raise ValueError(f"phi needs equally many t and c values, got {t.size} and {c.size}")
    return (t + sigma_i * c) / 2.0


def bad_count(n: int) -> int:
    """How many of n runs are bad under the "count" rule: ceil(BAD_PERCENT n / 100), exactly."""
    return -(-n * BAD_PERCENT // 100)


def classify(
    phi_all: Iterable[float], rule: str = "count", reference: Iterable[bool] | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Good and bad masks over one world's runs (both modes together).

    ``reference`` (a mask; default all runs) says which runs set the mean and the cut: the
    paper's two modes, so the baselines are judged by the same bar without moving it.

    Good: phi below (better than) the world's mean phi. Bad, ``rule="count"`` [chosen]: phi at or
    above the k-th highest phi, k = ceil(10% of n), so ties at the cut are all bad. Bad,
    ``rule="range"``: phi >= max - 10% (max - min); no run is bad when every phi is equal.
    """
    p = _array(phi_all)
    ref = p if reference is None else p[np.asarray(reference, dtype=bool)]
    n = ref.size
    if n == 0:
        return np.zeros(p.size, bool), np.zeros(p.size, bool)
    good = p < ref.mean()
    if rule == "count":
        cut = np.sort(ref)[n - bad_count(n)]
        bad = p >= cut
    elif rule == "range":
        lo, hi = float(ref.min()), float(ref.max())
        bad = p >= hi - BAD_PERCENT / 100 * (hi - lo) if hi > lo else np.zeros(p.size, bool)
    else:
        raise ValueError(f"unknown bad-run rule {rule!r}; use one of {BAD_RULES}")
    return good, bad


def failed(outcomes: Iterable[str]) -> np.ndarray:
    """Fail mask: every run whose outcome is not "goal" (the 900 s timeout)."""
    return np.array([o != GOAL for o in outcomes], dtype=bool)


def ttest(a: Iterable[float], b: Iterable[float], paired: bool) -> tuple[float, float]:
    """Two-tailed t-test of a against b: (t statistic, p value); t < 0 when a is lower.

    Paired: scipy.stats.ttest_rel on a[k] - b[k]. Unpaired: Student's ttest_ind with pooled
    variance (equal_var=True) [chosen]. Degenerate inputs (fewer than 2 pairs, fewer than 3
    values in all, non-finite values, zero variance) give (nan, nan) without warnings.
    """
    a, b = _array(a), _array(b)
    nan = (math.nan, math.nan)
    if not (np.isfinite(a).all() and np.isfinite(b).all()):
        return nan
    if paired:
        if a.size != b.size:
            raise ValueError(f"a paired t-test needs equal lengths, got {a.size} and {b.size}")
        d = a - b
        if d.size < 2 or np.all(d == d[0]):
            return nan
    else:
        if a.size < 1 or b.size < 1 or a.size + b.size < 3:
            return nan
        if np.all(a == a[0]) and np.all(b == b[0]):
            return nan
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        if paired:
            res = scipy.stats.ttest_rel(a, b)
            return float(res.statistic), float(res.pvalue)
        res = scipy.stats.ttest_ind(a, b, equal_var=True)
        return float(res.statistic), float(res.pvalue)


def significant(p: float, level: float = SIGNIFICANCE_LEVEL) -> bool:
    """p < 1 - level (0.01 at 99%); nan is never significant."""
    alpha = round(1.0 - level, 12)  # 1 - 0.99 is 0.010000000000000009 in floats
    return bool(p < alpha) if not math.isnan(p) else False


def confidence(p: float) -> float:
    """The paper's significance column: 100 (1 - p), in percent (nan stays nan)."""
    return 100.0 * (1.0 - p)


def _pairs(
    rs: Sequence[Mapping], world: str, a: str = IDIOTYPIC, b: str = RL
) -> list[tuple[int, int]]:
    """Indices (mode a, mode b) into ``rs`` of the runs sharing a run index, in run order."""
    by_mode: dict[str, dict[int, int]] = {m: {} for m in MODES}
    for i, r in enumerate(rs):
        runs = by_mode[r["mode"]]
        if int(r["run"]) in runs:
            raise ValueError(f"world {world}: two {r['mode']} records with run {r['run']}")
        runs[int(r["run"])] = i
    out = []
    for k in sorted(by_mode[a].keys() & by_mode[b].keys()):
        i, j = by_mode[a][k], by_mode[b][k]
        if rs[i].get("seed") != rs[j].get("seed"):
            raise ValueError(
                f"world {world} run {k}: paired runs have seeds {rs[i].get('seed')} and "
                f"{rs[j].get('seed')}"
            )
        out.append((i, j))
    return out


def world_summary(
    records: Iterable[Mapping],
    world: str,
    paired: bool | None = None,
    bad_rule: str = "count",
) -> dict:
    """Table 2's numbers for one world from its run records.

    Returns {"world", "n", "sigma", "paired", "n_pairs", "idiotypic": {...}, "rl": {...},
    "single": {...}, "random": {...}, "p": {"t", "c", "phi"}, "t_stat": {"t", "c", "phi"},
    "tests": {mode: {"n_pairs", "p", "t_stat"}}}; per mode "n" and the means "t" (s), "c",
    "phi" (s) and "G", "B", "F" in percent of that mode's runs. sigma, the mean phi (good)
    and the worst-10% cut (bad) come from the idiotypic and rl runs (PAPER_MODES; all runs if
    there are none), so the baselines are judged by the paper's bar without moving it.
    "tests" holds idiotypic against each mode of COMPARED; "p", "t_stat" and "n_pairs" are
    those against rl (the paper's). ``paired`` defaults to world in PAIRED_WORLDS; a paired
    test uses the run indices present in both modes ("n_pairs" of them) and raises ValueError
    if a pair's seeds differ. A mode with no runs gets n = 0 and nan means (and nan tests).
    """
    rs = [r for r in records if r["world"] == world]
    if not rs:
        raise ValueError(f"no run records for world {world!r}")
    unknown = {r["mode"] for r in rs} - set(MODES)
    if unknown:
        raise ValueError(f"world {world}: unknown modes {sorted(unknown)}; expected {MODES}")
    if paired is None:
        paired = world in PAIRED_WORLDS
    t = np.array([float(r["t"]) for r in rs])
    c = np.array([float(r["c"]) for r in rs])
    mode = np.array([r["mode"] for r in rs])
    # sigma and the good/bad bar come from the paper's two modes (all runs if it has none), so
    # adding the baselines leaves the paper's columns as they were
    ref = np.isin(mode, PAPER_MODES)
    if not ref.any():
        ref = np.ones(len(rs), bool)
    s = sigma(t[ref], c[ref])
    ph = phi(t, c, s)
    good, bad = classify(ph, bad_rule, ref)
    fail = failed(r["outcome"] for r in rs)
    values = {"t": t, "c": c, "phi": ph}
    out: dict = {"world": world, "n": len(rs), "sigma": s, "paired": paired}
    for m in MODES:
        sel = mode == m
        n = int(sel.sum())

        def mean(x: np.ndarray, sel: np.ndarray = sel, n: int = n) -> float:
            return float(x[sel].mean()) if n else math.nan

        out[m] = {
            "n": n,
            **{k: mean(v) for k, v in values.items()},
            "G": 100 * mean(good),
            "B": 100 * mean(bad),
            "F": 100 * mean(fail),
        }
    out["tests"] = {}
    for other in COMPARED:
        if paired:
            pairs = _pairs(rs, world, IDIOTYPIC, other)
            ia = np.array([i for i, _ in pairs], dtype=int)
            ib = np.array([j for _, j in pairs], dtype=int)
            n_pairs: int | None = len(pairs)
            tests = {k: ttest(v[ia], v[ib], paired=True) for k, v in values.items()}
        else:
            n_pairs = None
            a, b = mode == IDIOTYPIC, mode == other
            tests = {k: ttest(v[a], v[b], paired=False) for k, v in values.items()}
        out["tests"][other] = {
            "n_pairs": n_pairs,
            "t_stat": {k: ts for k, (ts, _) in tests.items()},
            "p": {k: p for k, (_, p) in tests.items()},
        }
    vs_rl = out["tests"][RL]
    out["n_pairs"], out["t_stat"], out["p"] = vs_rl["n_pairs"], vs_rl["t_stat"], vs_rl["p"]
    return out
