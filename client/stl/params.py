"""The STL controller's parameters: ``defaults.toml`` beside this file, overridable by a file.

``defaults.toml`` is the one source of every value (and says which are the paper's and which are
chosen); the dataclasses here only name and type them. An override file uses the same sections
and keys and may give only some. An unknown section or key, a value of the wrong type or out of
its range is a :class:`ParamsError` whose message names ``file:line`` and the key.
"""

from __future__ import annotations

import dataclasses
import math
import re
import tomllib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

DEFAULTS_PATH = Path(__file__).with_name("defaults.toml")


class ParamsError(ValueError):
    """A bad parameter file: the message is one line naming file:line and the key."""


@dataclass(frozen=True)
class Fitness:
    rho: float


@dataclass(frozen=True)
class Behaviour:
    speed_min: int
    speed_max: int


@dataclass(frozen=True)
class Target:
    centre_band: float
    growth: float


@dataclass(frozen=True)
class Epuck:
    obstacle_ir: float
    collision_ir: float
    nearer_margin_ir: float
    stall_is_collision: bool


@dataclass(frozen=True)
class Pioneer:
    obstacle_m: float
    collision_m: float
    nearer_margin_m: float
    psi_rad: float
    wheel_radius_m: float
    epuck_wheel_radius_m: float
    epuck_axle_m: float
    zeta: float
    hull_relative: bool
    stall_is_collision: bool
    kinematics: str
    similarity_k: float
    similarity_tau: float


@dataclass(frozen=True)
class Weblobs:
    hue_min: int
    hue_max: int
    saturation_min: int
    value_min: int
    min_area_px: int


@dataclass(frozen=True)
class Reinforcement:
    obstacle_cleared: float
    obstacle_farther: float
    obstacle_nearer: float
    obstacle_unchanged: float
    collision_began: float
    target_kept: float
    target_lost: float
    target_found: float
    stall: float
    score_min: float
    score_max: float
    restore: float


@dataclass(frozen=True)
class Idiotypic:
    k1: float
    k2: float
    b: float
    k3: float
    c_min: float


@dataclass(frozen=True)
class Selection:
    tie_tolerance: float
    min_score: float
    keep_current: bool


@dataclass(frozen=True)
class Ltl:
    """The LTL phase's GA (tools/evolve.py): eq. (1)'s rho there, replacement, stopping."""

    rho: float
    initial_score: float
    replace_below: float
    unseen_penalty: float
    elite: int
    reevaluate_elite: bool
    converge_runs: int
    restart_generations: int
    max_generations: int
    time_limit_s: float
    stuck_s: float
    timeout_weight: float


@dataclass(frozen=True)
class Params:
    """Every constant of the STL controller and the LTL GA, by section (see defaults.toml)."""

    fitness: Fitness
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


_SECTION_TYPES = {
    "fitness": Fitness,
    "behaviour": Behaviour,
    "target": Target,
    "epuck": Epuck,
    "pioneer": Pioneer,
    "weblobs": Weblobs,
    "reinforcement": Reinforcement,
    "idiotypic": Idiotypic,
    "selection": Selection,
    "ltl": Ltl,
}


def _nonneg(x: float) -> bool:
    return x >= 0


def _pos(x: float) -> bool:
    return x > 0


def _percent_band(x: float) -> bool:
    return 0 < x <= 1


def _hue(x: float) -> bool:
    return 0 <= x <= 179


def _byte(x: float) -> bool:
    return 0 <= x <= 255


#: Range checks per key (what the value must be, and the test); keys not named are any number.
_CHECKS: dict[str, tuple[str, Callable[[float], bool]]] = {
    "fitness.rho": ("a number >= 0", _nonneg),
    "behaviour.speed_min": ("an integer > 0", _pos),
    "behaviour.speed_max": ("an integer > 0", _pos),
    "target.centre_band": ("a fraction in (0, 1]", _percent_band),
    "target.growth": ("a number >= 0", _nonneg),
    "epuck.obstacle_ir": ("a number > 0", _pos),
    "epuck.collision_ir": ("a number > 0", _pos),
    "epuck.nearer_margin_ir": ("a number >= 0", _nonneg),
    "pioneer.obstacle_m": ("a length > 0 (m)", _pos),
    "pioneer.collision_m": ("a length > 0 (m)", _pos),
    "pioneer.nearer_margin_m": ("a length >= 0 (m)", _nonneg),
    "pioneer.psi_rad": ("an angle > 0 (rad)", _pos),
    "pioneer.wheel_radius_m": ("a length > 0 (m)", _pos),
    "pioneer.epuck_wheel_radius_m": ("a length > 0 (m)", _pos),
    "pioneer.epuck_axle_m": ("a length > 0 (m)", _pos),
    "pioneer.zeta": ("a number > 0", _pos),
    "pioneer.kinematics": ('"paper" or "similar"', lambda x: x in ("paper", "similar")),
    "pioneer.similarity_k": ("a number > 0", _pos),
    "pioneer.similarity_tau": ("a number > 0", _pos),
    "weblobs.hue_min": ("an integer hue 0..179", _hue),
    "weblobs.hue_max": ("an integer hue 0..179", _hue),
    "weblobs.saturation_min": ("an integer 0..255", _byte),
    "weblobs.value_min": ("an integer 0..255", _byte),
    "weblobs.min_area_px": ("an integer >= 1", lambda x: x >= 1),
    "idiotypic.k1": ("a number >= 0", _nonneg),
    "idiotypic.k2": ("a number >= 0", _nonneg),
    "idiotypic.b": ("a number >= 0", _nonneg),
    "idiotypic.k3": ("a number in [0, 1)", lambda x: 0 <= x < 1),
    "idiotypic.c_min": ("a number > 0", _pos),
    "selection.tie_tolerance": ("a number >= 0", _nonneg),
    "selection.min_score": ("a score >= 0", _nonneg),
    "reinforcement.restore": ("a fraction in [0, 1]", lambda x: 0 <= x <= 1),
    "ltl.rho": ("a number >= 0", _nonneg),
    "ltl.unseen_penalty": ("a number <= 0", lambda x: x <= 0),
    "ltl.elite": ("an integer >= 0", _nonneg),
    "ltl.converge_runs": ("an integer >= 1", lambda x: x >= 1),
    "ltl.restart_generations": ("an integer >= 1", lambda x: x >= 1),
    "ltl.max_generations": ("an integer >= 1", lambda x: x >= 1),
    "ltl.time_limit_s": ("a time > 0 (s)", _pos),
    "ltl.stuck_s": ("a time >= 0 (s)", _nonneg),
    "ltl.timeout_weight": ("a number >= 0", _nonneg),
}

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
            check = _CHECKS.get(name)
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
