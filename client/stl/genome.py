"""The genetic sequence file: the LTL phase's output and the STL phase's input (ais-spec sec. 2).

One behaviour set per robot of the LTL phase, each introduced by a header line
``set <index> <task_time_s> <collisions>`` and followed by its eight behaviour lines
``antigen T S F A D Rf Ra score`` (antigen 0..7 in file codes, each exactly once). ``#`` starts
a comment; blank lines are ignored. Any other line, a value out of its range, or a set missing
an antigen or having one twice is a :class:`GenomeError` naming ``file:line`` and what was
expected. The paper stores the task time and collisions "somewhere unnamed"; the header is
zenstage's choice.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import params as params_mod

#: Antigens per set (the paper's eight; file codes 0..7).
N_ANTIGENS = 8
#: Behaviour types (the paper's six).
TYPE_MIN, TYPE_MAX = 1, 6
#: Directions: 1 left, 2 right.
LEFT, RIGHT = 1, 2
#: Percent attributes F, A, Rf, Ra lie in 0..100 by definition.
PERCENT_MAX = 100

FIELDS = ("antigen", "T", "S", "F", "A", "D", "Rf", "Ra", "score")


class GenomeError(ValueError):
    """A malformed genetic sequence file; the message is ``file:line: what was expected``."""


@dataclass(frozen=True)
class Behaviour:
    """One antibody of one set: what to do for one antigen, and its final reinforcement score."""

    antigen: int
    T: int
    S: int
    F: int
    A: int
    D: int
    Rf: int
    Ra: int
    score: float

    def line(self) -> str:
        """The behaviour as a line of the file: nine integers, the score rounded (the paper's
        format; a file may give a score with decimals, which reads as written)."""
        score = int(math.floor(float(self.score) + 0.5))  # halves up, not to even
        return " ".join(str(v) for v in (*[getattr(self, f) for f in FIELDS[:-1]], score))


@dataclass(frozen=True)
class BehaviourSet:
    """The eight behaviours of one LTL robot, with its task time (s) and collisions."""

    index: int
    task_time: float
    collisions: int
    behaviours: tuple[Behaviour, ...]  # ordered by antigen 0..7


@dataclass(frozen=True)
class Genome:
    """The whole file: n behaviour sets."""

    sets: tuple[BehaviourSet, ...]
    path: str = ""

    @property
    def n(self) -> int:
        return len(self.sets)


def _int(tok: str, where: str, what: str) -> int:
    try:
        return int(tok)
    except ValueError:
        raise GenomeError(f"{where}: expected {what} as an integer, got {tok!r}") from None


def _number(tok: str, where: str, what: str) -> float:
    try:
        x = float(tok)
    except ValueError:
        raise GenomeError(f"{where}: expected {what} as a number, got {tok!r}") from None
    if x != x or x in (float("inf"), float("-inf")):
        raise GenomeError(f"{where}: expected {what} as a finite number, got {tok!r}")
    return x


def limits(p: params_mod.Params) -> dict[str, tuple[int | float, int | float]]:
    """The legal range of each field of a behaviour line (ais-spec sec. 3)."""
    return {
        "antigen": (0, N_ANTIGENS - 1),
        "T": (TYPE_MIN, TYPE_MAX),
        "S": (p.behaviour.speed_min, p.behaviour.speed_max),
        "F": (0, PERCENT_MAX),
        "A": (0, PERCENT_MAX),
        "D": (LEFT, RIGHT),
        "Rf": (0, PERCENT_MAX),
        "Ra": (0, PERCENT_MAX),
        "score": (p.reinforcement.score_min, p.reinforcement.score_max),
    }


def _behaviour(toks: list[str], where: str, limits: dict) -> Behaviour:
    if len(toks) != len(FIELDS):
        raise GenomeError(
            f"{where}: expected a behaviour line of {len(FIELDS)} numbers "
            f"({' '.join(FIELDS)}) or a header 'set <index> <task_time_s> <collisions>', "
            f"got {len(toks)} fields"
        )
    vals: dict[str, int | float] = {}
    for name, tok in zip(FIELDS, toks, strict=True):
        v = _number(tok, where, name) if name == "score" else _int(tok, where, name)
        lo, hi = limits[name]
        if not lo <= v <= hi:
            raise GenomeError(f"{where}: expected {name} in {lo:g}..{hi:g}, got {tok}")
        vals[name] = v
    return Behaviour(**vals)


def _close_set(header_line: int, index: int, seen: dict[int, int], where: str) -> None:
    missing = [a for a in range(N_ANTIGENS) if a not in seen]
    if missing:
        names = ", ".join(str(a) for a in missing)
        raise GenomeError(
            f"{where}: expected set {index} (line {header_line}) to have a behaviour for every "
            f"antigen 0-{N_ANTIGENS - 1}; missing {names}"
        )


def parse(text: str, path: str = "<genome>", p: params_mod.Params | None = None) -> Genome:
    """Parse the text of a genetic sequence file (``path`` is only for messages)."""
    lim = limits(p or params_mod.defaults())
    sets: list[BehaviourSet] = []
    current: dict | None = None

    def finish(where: str) -> None:
        if current is None:
            return
        _close_set(current["line"], current["index"], current["seen"], where)
        rows = tuple(current["rows"][a] for a in range(N_ANTIGENS))
        sets.append(BehaviourSet(current["index"], current["t"], current["c"], rows))

    last = 0
    for n, raw in enumerate(text.splitlines(), 1):
        last = n
        where = f"{path}:{n}"
        toks = raw.split("#", 1)[0].split()
        if not toks:
            continue
        if toks[0] == "set":
            finish(where)
            if len(toks) != 4:
                raise GenomeError(
                    f"{where}: expected 'set <index> <task_time_s> <collisions>', "
                    f"got {len(toks) - 1} values after 'set'"
                )
            index = _int(toks[1], where, "the set index")
            if index != len(sets):
                raise GenomeError(f"{where}: expected set index {len(sets)}, got {index}")
            t = _number(toks[2], where, "the task time (s)")
            c = _int(toks[3], where, "the collisions")
            if t < 0:
                raise GenomeError(f"{where}: expected a task time >= 0 s, got {toks[2]}")
            if c < 0:
                raise GenomeError(f"{where}: expected collisions >= 0, got {toks[3]}")
            if t == 0 and c == 0:
                raise GenomeError(
                    f"{where}: expected a task time or collisions above 0 (eq. (1) divides "
                    "by t + rho c)"
                )
            current = {"line": n, "index": index, "t": t, "c": c, "seen": {}, "rows": {}}
            continue
        if current is None:
            raise GenomeError(
                f"{where}: expected a header 'set <index> <task_time_s> <collisions>' "
                "before the first behaviour"
            )
        b = _behaviour(toks, where, lim)
        if b.antigen in current["seen"]:
            raise GenomeError(
                f"{where}: expected each antigen once per set; antigen {b.antigen} of set "
                f"{current['index']} is already on line {current['seen'][b.antigen]}"
            )
        current["seen"][b.antigen] = n
        current["rows"][b.antigen] = b
    finish(f"{path}:{last + 1}" if last else f"{path}:1")
    if not sets:
        raise GenomeError(f"{path}:{max(last, 1)}: expected at least one behaviour set, got none")
    return Genome(tuple(sets), path)


def read(path: str | Path, p: params_mod.Params | None = None) -> Genome:
    """Read a genetic sequence file (block 2 of the paper's loop)."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise GenomeError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise GenomeError(f"{path}: is a directory, expected a genetic sequence file") from None
    except UnicodeDecodeError:
        raise GenomeError(f"{path}:1: expected UTF-8 text") from None
    except OSError as e:
        raise GenomeError(f"{path}: cannot read ({e.strerror or e})") from None
    return parse(text, str(path), p)


def random_behaviour(
    antigen: int, rng: np.random.Generator, p: params_mod.Params | None = None, score: float = 50.0
) -> Behaviour:
    """A behaviour for ``antigen`` with every attribute drawn uniformly within its limits."""
    lim = limits(p or params_mod.defaults())
    draw = {f: int(rng.integers(lim[f][0], lim[f][1] + 1)) for f in FIELDS[1:-1]}
    return Behaviour(antigen=antigen, score=score, **draw)


def random_genome(
    rng: np.random.Generator, n: int = 5, p: params_mod.Params | None = None
) -> Genome:
    """``n`` sets of random legal behaviours (a synthetic genome for benchmarks and tests)."""
    sets = []
    for k in range(n):
        rows = tuple(
            random_behaviour(a, rng, p, float(rng.integers(20, 81))) for a in range(N_ANTIGENS)
        )
        sets.append(BehaviourSet(k, float(rng.integers(60, 300)), int(rng.integers(0, 10)), rows))
    return Genome(tuple(sets), "<random>")


def format_genome(sets: Sequence[BehaviourSet], comment: str = "") -> str:
    """The text of a genetic sequence file for ``sets`` (``comment`` lines go on top)."""
    out = [f"# {line}" if line else "#" for line in comment.splitlines()]
    out.append("# " + " ".join(FIELDS))
    for s in sets:
        t = int(s.task_time) if float(s.task_time).is_integer() else round(s.task_time, 3)
        out.append(f"set {s.index} {t} {s.collisions}")
        out.extend(b.line() for b in s.behaviours)
    return "\n".join(out) + "\n"


def write(path: str | Path, sets: Sequence[BehaviourSet], comment: str = "") -> None:
    """Write a genetic sequence file (what the LTL phase saves)."""
    Path(path).write_text(format_genome(sets, comment), encoding="utf-8")
