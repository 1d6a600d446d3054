"""The STL controller's parameters: ``defaults.toml`` beside this file, overridable by a file.

``defaults.toml`` is the one source of every value (and says which are the paper's and which are
chosen); the dataclasses here declare each key once, with its type and the check its value must
pass (``key(...)``), and nothing else names them. An override file uses the same sections
and keys and may give only some. An unknown section or key, a value of the wrong type or out of
its range is a :class:`ParamsError` whose message names ``file:line`` and the key.
"""

from __future__ import annotations

import dataclasses
import math
import re
import tomllib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

DEFAULTS_PATH = Path(__file__).with_name("defaults.toml")


class ParamsError(ValueError):
    """A bad parameter file: the message is one line naming file:line and the key."""


def _nonneg(x: float) -> bool:
    return x >= 0


def _pos(x: float) -> bool:
    return x > 0


def _at_least_1(x: float) -> bool:
    return x >= 1


def key(what: str = "", test: Callable[[Any], bool] | None = None) -> Any:
    """A parameter's declaration: what its value must be (for the error) and the test; keys
    without a test take any value of their type. The value itself is defaults.toml's."""
    return field(metadata={"check": (what, test)} if test is not None else {})


NONNEG = ("a number >= 0", _nonneg)
POSITIVE = ("a number > 0", _pos)
LENGTH = ("a length > 0 (m)", _pos)


@dataclass(frozen=True)
class Fitness:
    rho: float = key(*NONNEG)


@dataclass(frozen=True)
class Genome:
    """How the STL reads the genome's set headers (the LTL writes genomes, never reads this)."""

    unfinished_weight: float = key(*NONNEG)


@dataclass(frozen=True)
class Behaviour:
    speed_min: int = key("an integer > 0", _pos)
    speed_max: int = key("an integer > 0", _pos)


@dataclass(frozen=True)
class Target:
    centre_band: float = key("a fraction in (0, 1]", lambda x: 0 < x <= 1)
    growth: float = key(*NONNEG)


@dataclass(frozen=True)
class Epuck:
    obstacle_ir: float = key(*POSITIVE)
    collision_ir: float = key(*POSITIVE)
    nearer_margin_ir: float = key(*NONNEG)
    stall_is_collision: bool = key()


@dataclass(frozen=True)
class Pioneer:
    obstacle_m: float = key(*LENGTH)
    collision_m: float = key(*LENGTH)
    nearer_margin_m: float = key("a length >= 0 (m)", _nonneg)
    psi_rad: float = key("an angle > 0 (rad)", _pos)
    wheel_radius_m: float = key(*LENGTH)
    epuck_wheel_radius_m: float = key(*LENGTH)
    epuck_axle_m: float = key(*LENGTH)
    zeta: float = key(*POSITIVE)
    hull_relative: bool = key()
    stall_is_collision: bool = key()
    sonar_sides: str = key('"paper" or "axle"', lambda x: x in ("paper", "axle"))
    kinematics: str = key('"paper" or "similar"', lambda x: x in ("paper", "similar"))
    similarity_k: float = key(*POSITIVE)
    similarity_tau: float = key(*POSITIVE)


@dataclass(frozen=True)
class Weblobs:
    hue_min: int = key("an integer hue 0..179", lambda x: 0 <= x <= 179)
    hue_max: int = key("an integer hue 0..179", lambda x: 0 <= x <= 179)
    saturation_min: int = key("an integer 0..255", lambda x: 0 <= x <= 255)
    value_min: int = key("an integer 0..255", lambda x: 0 <= x <= 255)
    min_area_px: int = key("an integer >= 1", _at_least_1)


@dataclass(frozen=True)
class Reinforcement:
    obstacle_cleared: float = key()
    obstacle_farther: float = key()
    obstacle_nearer: float = key()
    obstacle_unchanged: float = key()
    collision_began: float = key()
    target_kept: float = key()
    target_lost: float = key()
    target_found: float = key()
    target_unfound: float = key("a number <= 0", lambda x: x <= 0)
    stall: float = key()
    score_min: float = key()
    score_max: float = key()
    restore: float = key("a fraction in [0, 1]", lambda x: 0 <= x <= 1)


@dataclass(frozen=True)
class Idiotypic:
    k1: float = key(*NONNEG)
    k2: float = key(*NONNEG)
    b: float = key(*NONNEG)
    k3: float = key("a number in [0, 1)", lambda x: 0 <= x < 1)
    c_min: float = key(*POSITIVE)


@dataclass(frozen=True)
class Selection:
    tie_tolerance: float = key(*NONNEG)
    min_score: float = key("a score >= 0", _nonneg)
    keep_current: bool = key()


@dataclass(frozen=True)
class Ltl:
    """The LTL phase's GA (client/ltl/): eq. (1)'s rho there, replacement, stopping."""

    rho: float = key(*NONNEG)
    initial_score: float = key()
    replace_below: float = key()
    unseen_penalty: float = key("a number <= 0", lambda x: x <= 0)
    elite: int = key("an integer >= 0", _nonneg)
    reevaluate_elite: bool = key()
    elite_replaces: bool = key()
    converge_runs: int = key("an integer >= 1", _at_least_1)
    converge_failures: int = key("an integer >= -1", lambda x: isinstance(x, int) and x >= -1)
    restart_generations: int = key("an integer >= 1", _at_least_1)
    max_generations: int = key("an integer >= 1", _at_least_1)
    time_limit_s: float = key("a time > 0 (s)", _pos)
    stuck_s: float = key("a time >= 0 (s)", _nonneg)
    measure_runs: int = key("an integer >= 1", _at_least_1)
    timeout_weight: float = key(*NONNEG)


@dataclass(frozen=True)
class Params:
    """Every constant of the STL controller and the LTL GA, by section (see defaults.toml)."""

    fitness: Fitness
    genome: Genome
    behaviour: Behaviour
    target: Target
    epuck: Epuck
    pioneer: Pioneer
    weblobs: Weblobs
    reinforcement: Reinforcement
    idiotypic: Idiotypic
    selection: Selection
    ltl: Ltl

    def replace(self, section: str, **values: Any) -> Params:
        """A copy with some values of one section changed (for tests and tools)."""
        return dataclasses.replace(
            self, **{section: dataclasses.replace(getattr(self, section), **values)}
        )


#: section name -> its dataclass (from Params: the one list of sections)
_SECTION_TYPES: dict[str, type] = {
    f.name: globals()[f.type] if isinstance(f.type, str) else f.type
    for f in dataclasses.fields(Params)
}


def _check_of(section: str, name: str) -> tuple[str, Callable[[Any], bool]] | None:
    for f in dataclasses.fields(_SECTION_TYPES[section]):
        if f.name == name:
            return f.metadata.get("check")
    return None


#: Relations between keys: (message, test, the key the error points at).
_RELATIONS: list[tuple[str, Callable[[dict[str, dict[str, Any]]], bool], str]] = [
    (
        "speed_min must not exceed speed_max",
        lambda v: v["behaviour"]["speed_min"] <= v["behaviour"]["speed_max"],
        "behaviour.speed_min",
    ),
    (
        "collision_ir (tau2) must exceed obstacle_ir (tau1)",
        lambda v: v["epuck"]["collision_ir"] > v["epuck"]["obstacle_ir"],
        "epuck.collision_ir",
    ),
    (
        "collision_m (tau2) must be below obstacle_m (tau1)",
        lambda v: v["pioneer"]["collision_m"] < v["pioneer"]["obstacle_m"],
        "pioneer.collision_m",
    ),
    (
        "hue_min must not exceed hue_max",
        lambda v: v["weblobs"]["hue_min"] <= v["weblobs"]["hue_max"],
        "weblobs.hue_min",
    ),
    (
        "score_min must be below score_max",
        lambda v: v["reinforcement"]["score_min"] < v["reinforcement"]["score_max"],
        "reinforcement.score_min",
    ),
    (
        "c_min must not exceed 1 (the starting concentration of every antibody)",
        lambda v: v["idiotypic"]["c_min"] <= 1.0,
        "idiotypic.c_min",
    ),
    (
        "replace_below must lie in score_min..initial_score (a new behaviour starts there)",
        lambda v: (
            v["reinforcement"]["score_min"]
            <= v["ltl"]["replace_below"]
            <= v["ltl"]["initial_score"]
            <= v["reinforcement"]["score_max"]
        ),
        "ltl.replace_below",
    ),
]


#: The annotation (a string under ``from __future__ import annotations``) of a field -> its type.
_TYPES: dict[Any, type] = {int: int, "int": int, bool: bool, "bool": bool, str: str, "str": str}


def _key_lines(text: str) -> dict[str, int]:
    """Line number (1-based) of every ``[section]`` and ``section.key`` in a TOML text."""
    lines: dict[str, int] = {}
    section = ""
    for n, raw in enumerate(text.splitlines(), 1):
        line = raw.strip()
        m = re.match(r"\[\s*([A-Za-z0-9_\-]+)\s*\]", line)
        if m:
            section = m.group(1)
            lines.setdefault(section, n)
            continue
        m = re.match(r"([A-Za-z0-9_\-]+)\s*=", line)
        if m:
            lines.setdefault(f"{section}.{m.group(1)}" if section else m.group(1), n)
    return lines


def _parse(path: Path) -> tuple[dict[str, Any], dict[str, int]]:
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as e:
        raise ParamsError(f"{path}: cannot read ({e.strerror or e})") from None
    except UnicodeDecodeError:
        raise ParamsError(f"{path}: not UTF-8 text") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        msg = str(e)
        m = re.search(r"\(at line (\d+), column \d+\)", msg)
        where = f"{path}:{m.group(1)}" if m else str(path)
        reason = re.sub(r" \(at line .*\)", "", msg)
        raise ParamsError(f"{where}: not valid TOML ({reason})") from None
    return data, _key_lines(text)


def _typed(value: Any, want: type, key: str, where: str) -> float | int | bool | str:
    if want is bool:
        if not isinstance(value, bool):
            raise ParamsError(f"{where}: {key} must be true or false, got {value!r}")
        return value
    if want is str:
        if not isinstance(value, str):
            raise ParamsError(f"{where}: {key} must be a string, got {value!r}")
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        kind = "an integer" if want is int else "a number"
        raise ParamsError(f"{where}: {key} must be {kind}, got {value!r}")
    if want is int:
        if isinstance(value, float):
            raise ParamsError(f"{where}: {key} must be an integer, got {value!r}")
        return int(value)
    if not math.isfinite(value):
        raise ParamsError(f"{where}: {key} must be a finite number, got {value!r}")
    return float(value)


def _overlay(
    values: dict[str, dict[str, Any]], data: dict[str, Any], path: Path, lines: dict[str, int]
) -> dict[str, str]:
    """Write the file's values over ``values``; returns where each key came from."""
    origin: dict[str, str] = {}
    for section, body in data.items():
        where = f"{path}:{lines.get(section, 1)}"
        if section not in _SECTION_TYPES:
            known = ", ".join(_SECTION_TYPES)
            raise ParamsError(f'{where}: unknown section "[{section}]" (known: {known})')
        if not isinstance(body, dict):
            raise ParamsError(f'{where}: "{section}" must be a [section] of keys')
        fields = {f.name: f.type for f in dataclasses.fields(_SECTION_TYPES[section])}
        for key, value in body.items():
            name = f"{section}.{key}"
            kwhere = f"{path}:{lines.get(name, lines.get(section, 1))}"
            if key not in fields:
                raise ParamsError(
                    f'{kwhere}: unknown parameter "{name}" (known in [{section}]: '
                    f"{', '.join(fields)})"
                )
            want = _TYPES.get(fields[key], float)
            v = _typed(value, want, name, kwhere)
            check = _check_of(section, key)
            if check is not None and not check[1](v):
                raise ParamsError(f"{kwhere}: {name} must be {check[0]}, got {value!r}")
            values[section][key] = v
            origin[name] = kwhere
    return origin


def load(path: str | Path | None = None) -> Params:
    """The defaults, with the values of the TOML file ``path`` (if given) written over them."""
    data, lines = _parse(DEFAULTS_PATH)
    values: dict[str, dict[str, Any]] = {s: {} for s in _SECTION_TYPES}
    origin = _overlay(values, data, DEFAULTS_PATH, lines)
    for section, cls in _SECTION_TYPES.items():
        for f in dataclasses.fields(cls):
            if f.name not in values[section]:
                raise ParamsError(f"{DEFAULTS_PATH}: {section}.{f.name} has no default")
    if path is not None:
        p = Path(path)
        data, lines = _parse(p)
        origin.update(_overlay(values, data, p, lines))
    for message, test, key in _RELATIONS:
        if not test(values):
            raise ParamsError(f"{origin.get(key, DEFAULTS_PATH)}: {key}: {message}")
    return Params(**{s: cls(**values[s]) for s, cls in _SECTION_TYPES.items()})


def defaults() -> Params:
    """The defaults alone (cached: they never change while a process runs)."""
    global _DEFAULTS
    if _DEFAULTS is None:
        _DEFAULTS = load()
    return _DEFAULTS


_DEFAULTS: Params | None = None
