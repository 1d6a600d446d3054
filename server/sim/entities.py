"""World-file entities: the values a parsed world file holds and their typed readers.

``server/sim/worldfile.py`` turns text into :class:`Entity` trees; what a property *means* is read
through an entity's accessors (``read_length``, ``read_tuple`` ...), which convert units, check
types and mark the property used. Every value keeps its file:line:col, so any error names it
(:class:`WorldFileError`).
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import NamedTuple, Protocol

#: Chosen: no world is wider than 10 km; larger lengths are typos (and would make the
#: ray-casting grid and the physics' distance grid meaningless).
MAX_LENGTH_M = 1e4
UNIT_LENGTH_M = {"m": 1.0, "cm": 0.01, "mm": 0.001}
UNIT_ANGLE_RAD = {"degrees": math.pi / 180.0, "radians": 1.0}


class Loc(NamedTuple):
    """A position in a world file (1-based line and column). A named tuple, not a frozen
    dataclass: a world file makes one per token, and these are five times cheaper to make."""

    path: str
    line: int
    col: int

    def __str__(self) -> str:
        return f"{self.path}:{self.line}:{self.col}"

    @property
    def file_line(self) -> str:
        return f"{self.path}:{self.line}"


class WorldFileError(Exception):
    """A world file that cannot be loaded. ``str()`` is the one-line message users see."""

    def __init__(self, loc: Loc | None, message: str) -> None:
        self.loc = loc
        self.message = message
        super().__init__(f"{loc}: {message}" if loc else message)


class Value(NamedTuple):
    """One scalar of a property: a float or a string, and where it was written."""

    value: float | str
    loc: Loc
    #: The token as written; Stage's ``ReadString`` returns it for an unquoted number.
    text: str = ""

    @property
    def is_number(self) -> bool:
        return isinstance(self.value, float)


class Units(Protocol):
    """What an entity reads from its world file (``worldfile.WorldFile`` is one): the units its
    lengths and angles are written in, and where a warning goes."""

    unit_length: float
    unit_angle: float

    def warn(self, loc: Loc, message: str) -> None: ...


@dataclass
class Property:
    """``name value`` or ``name [v0 v1 ...]``; ``tuple`` tells which form was written."""

    name: str
    values: list[Value]
    loc: Loc
    tuple: bool
    used: bool = False


@dataclass
class Entity:
    """One ``type ( ... )`` of the file after macro expansion.

    ``kind`` is the built-in Stage type the chain of defines ends in (``position`` for a
    ``pioneer2dx``), ``declared`` the name as written and ``chain`` every name from the written
    one down to the built-in type. Properties of the macros come first and are overridden by
    those written later, as Stage's textual macro expansion does.
    """

    kind: str
    declared: str
    chain: tuple[str, ...]
    loc: Loc
    wf: Units
    parent: Entity | None = None
    props: dict[str, Property] = field(default_factory=dict)
    children: list[Entity] = field(default_factory=list)

    # -- lookup ---------------------------------------------------------------------------
    def has(self, name: str) -> bool:
        return name in self.props

    def prop(self, name: str) -> Property | None:
        p = self.props.get(name)
        if p is not None:
            p.used = True
        return p

    def touch(self, *names: str) -> None:
        """Mark properties as read without using them (Stage GUI settings zenstage ignores)."""
        for n in names:
            if n in self.props:
                self.props[n].used = True

    def where(self, name: str) -> Loc:
        p = self.props.get(name)
        return p.loc if p else self.loc

    # -- typed reads (defaults are in SI units: metres, radians) --------------------------
    def _number(self, v: Value, name: str) -> float:
        if not v.is_number:
            raise WorldFileError(v.loc, f"expected a number for '{name}', got \"{v.value}\"")
        return float(v.value)

    def _scalar(self, name: str) -> Value | None:
        p = self.prop(name)
        if p is None:
            return None
        if len(p.values) != 1:
            raise WorldFileError(p.loc, f"expected a single value for '{name}', got a tuple")
        return p.values[0]

    def read_float(self, name: str, default: float) -> float:
        v = self._scalar(name)
        return default if v is None else self._number(v, name)

    def read_int(self, name: str, default: int) -> int:
        v = self._scalar(name)
        if v is None:
            return default
        x = self._number(v, name)
        if x != int(x):
            raise WorldFileError(v.loc, f"expected an integer for '{name}', got {x:g}")
        return int(x)

    def read_bool(self, name: str, default: bool) -> bool:
        return self.read_float(name, 1.0 if default else 0.0) != 0.0

    def read_length(self, name: str, default: float) -> float:
        x = self.read_float(name, default / self.wf.unit_length) * self.wf.unit_length
        return self._length_ok(x, name, self.where(name))

    @staticmethod
    def _length_ok(x: float, name: str, loc: Loc) -> float:
        if abs(x) > MAX_LENGTH_M:
            raise WorldFileError(
                loc, f"length {x:g} m in '{name}' is out of range (at most {MAX_LENGTH_M:g} m)"
            )
        return x

    def read_angle(self, name: str, default: float) -> float:
        return self.read_float(name, default / self.wf.unit_angle) * self.wf.unit_angle

    def read_string(self, name: str, default: str) -> str:
        v = self._scalar(name)
        if v is None:
            return default
        if v.is_number:  # Stage reads the token's text: ``name 1`` names the model "1"
            return v.text or f"{v.value:g}"
        return str(v.value)

    def read_tuple(self, name: str, fmt: str, default: tuple) -> tuple:
        """Read a tuple; ``fmt`` gives each element's kind: ``f`` number, ``l`` length,
        ``a`` angle, ``s`` string. Missing trailing elements keep their defaults, and values
        beyond those used are ignored with a warning, as Stage reads the first ones only (its
        ``irobot.inc`` gives ``size`` four values)."""
        p = self.prop(name)
        if p is None:
            return tuple(default)
        values = p.values
        if len(values) > len(fmt):
            self.wf.warn(
                values[len(fmt)].loc,
                f"'{name}' has {len(values)} values; only the first {len(fmt)} are used",
            )
            values = values[: len(fmt)]
        out = list(default)
        for i, v in enumerate(values):
            k = fmt[i]
            if k == "s":
                if v.is_number:
                    raise WorldFileError(
                        v.loc, f"expected a \"quoted string\" in '{name}', got {v.value:g}"
                    )
                out[i] = str(v.value)
                continue
            x = self._number(v, name)
            if k == "l":
                x = self._length_ok(x * self.wf.unit_length, name, v.loc)
            elif k == "a":
                x *= self.wf.unit_angle
            out[i] = x
        return tuple(out)

    def read_strings(self, name: str) -> list[str]:
        p = self.prop(name)
        if p is None:
            return []
        for v in p.values:
            if v.is_number:
                raise WorldFileError(
                    v.loc, f"expected \"quoted strings\" in '{name}', got {v.value:g}"
                )
        return [str(v.value) for v in p.values]

    def read_numbers(self, name: str) -> list[float]:
        p = self.prop(name)
        if p is None:
            return []
        return [self._number(v, name) for v in p.values]

    def walk(self) -> Iterator[Entity]:
        yield self
        for c in self.children:
            yield from c.walk()


@dataclass
class Warning_:
    loc: Loc
    message: str

    def __str__(self) -> str:
        return f"{self.loc.file_line}: warning: {self.message}"
