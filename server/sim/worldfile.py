"""Stage world-file syntax: text -> a tree of entities, every value tagged with file:line:col.

This module (the macros expanded into entities) and ``syntax.py`` (the lexer, the parser, where
includes are found) know only the syntax (Stage's ``libstage/worldfile.cc``): comments,
``include``, ``define NEW PARENT ( ... )`` macros with inheritance chains, nested entities,
tuples, quoted strings, indexed property names such as ``point[0]`` and the
``unit_length``/``unit_angle`` conversions. What the properties *mean* is decided by
``server/sim/world.py`` and ``server/sim/models/``,
which read them through the typed accessors of :class:`Entity`. Every read marks the property as
used; whatever is never read is reported as a warning, as Stage does
("property [x] is defined but not used").
"""

from __future__ import annotations

import os

from .entities import (  # noqa: F401  (re-exported: what the loaders import from here)
    MAX_LENGTH_M,
    UNIT_ANGLE_RAD,
    UNIT_LENGTH_M,
    Entity,
    Loc,
    Property,
    Value,
    Warning_,
    WorldFileError,
)
from .syntax import MAX_NESTING, STAGE_ENTITY_TYPES, Macro, Parser, RawEntity, find_file


# ------------------------------------------------------------------------------------------
# The loaded file
# ------------------------------------------------------------------------------------------
class WorldFile:
    """A parsed world file: ``world`` (entity 0, top-level properties) and its model tree."""

    def __init__(self, path: str | os.PathLike) -> None:
        path = os.fspath(path)  # a Path works as well as a str (and is sent as one)
        self.path = path
        self.files: list[str] = []
        self.macros: dict[str, Macro] = {}
        self.warnings: list[Warning_] = []
        self._warned: set[tuple[Loc, str]] = set()
        self.unit_length = 1.0
        self.unit_angle = UNIT_ANGLE_RAD["degrees"]
        raw = RawEntity("world", Loc(path, 1, 1), [], [])
        Parser(self).parse_file(path, (), raw)
        self.world = Entity("world", "world", ("world",), raw.loc, self)
        self._apply_props(self.world, raw.props)
        self._read_units()
        for rc in raw.children:
            self.world.children.append(self._instantiate(rc, self.world))

    def sources(self) -> list[str]:
        """Every file the world is made of: itself, its includes, then its bitmaps (found
        ones), in reading order; what a content hash of "this world" must cover."""
        out = list(self.files)
        for e in self.world.walk():
            p = e.props.get("bitmap")
            if p is not None and p.values and not p.values[0].is_number:
                found = find_file(str(p.values[0].value), p.loc.path)
                if found is not None and found not in out:
                    out.append(found)
        return out

    # -- warnings ------------------------------------------------------------------------
    def warn(self, loc: Loc, message: str) -> None:
        key = (loc, message)
        if key not in self._warned:
            self._warned.add(key)
            self.warnings.append(Warning_(loc, message))

    def report_unused(self) -> None:
        """Warn for every property nobody read (call after the world is built)."""
        for e in self.world.walk():
            for p in e.props.values():
                if not p.used:
                    self.warn(p.loc, f"property [{p.name}] is defined but not used")

    # -- building ------------------------------------------------------------------------
    def _read_units(self) -> None:
        w = self.world
        ul = w.read_string("unit_length", "m")
        if ul not in UNIT_LENGTH_M:
            raise WorldFileError(
                w.where("unit_length"), f'unit_length must be "m", "cm" or "mm", got "{ul}"'
            )
        ua = w.read_string("unit_angle", "degrees")
        if ua not in UNIT_ANGLE_RAD:
            raise WorldFileError(
                w.where("unit_angle"), f'unit_angle must be "degrees" or "radians", got "{ua}"'
            )
        self.unit_length = UNIT_LENGTH_M[ul]
        self.unit_angle = UNIT_ANGLE_RAD[ua]

    @staticmethod
    def _apply_props(e: Entity, props: list[Property]) -> None:
        for p in props:
            e.props[p.name] = Property(p.name, list(p.values), p.loc, p.tuple)

    def _chain(self, type_name: str) -> list[Macro]:
        """The macros from ``type_name`` down to its built-in type (derived first)."""
        out: list[Macro] = []
        t = type_name
        while t in self.macros:
            m = self.macros[t]
            out.append(m)
            t = m.parent
        return out

    def _instantiate(
        self, raw: RawEntity, parent: Entity, outer: tuple[str, ...] = (), depth: int = 0
    ) -> Entity:
        """Expand ``raw``; ``outer`` names the defines whose bodies ``raw`` comes from."""
        macros = self._chain(raw.type_name)
        for m in macros:
            if m.name in outer:
                via = f" (through '{raw.type_name}')" if raw.type_name != m.name else ""
                raise WorldFileError(raw.loc, f"define {m.name} contains itself{via}")
        if depth >= MAX_NESTING:
            raise WorldFileError(raw.loc, f"models nested more than {MAX_NESTING} deep")
        base = macros[-1].parent if macros else raw.type_name
        chain = (raw.type_name, *(m.parent for m in macros))
        kind = base
        if base not in STAGE_ENTITY_TYPES:
            self.warn(raw.loc, f"unknown model type '{base}'; loaded as a plain model (no device)")
            kind = "model"
        e = Entity(kind, raw.type_name, chain, raw.loc, self, parent)
        # ancestors first so that derived defines and the instance override them
        for m in reversed(macros):
            self._apply_props(e, m.body.props)
        self._apply_props(e, raw.props)
        for m in reversed(macros):
            for rc in m.body.children:
                e.children.append(self._instantiate(rc, e, (*outer, m.name), depth + 1))
        for rc in raw.children:
            e.children.append(self._instantiate(rc, e, outer, depth + 1))
        return e


def load(path: str) -> WorldFile:
    """Parse ``path`` (and its includes). Raises :class:`WorldFileError` on bad syntax."""
    return WorldFile(path)
