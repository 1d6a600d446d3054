"""Stage world-file syntax: text -> a tree of entities, every value tagged with file:line:col.

This module knows only the syntax (Stage's ``libstage/worldfile.cc``): comments, ``include``,
``define NEW PARENT ( ... )`` macros with inheritance chains, nested entities, tuples, quoted
strings, indexed property names such as ``point[0]`` and the ``unit_length``/``unit_angle``
conversions. What the properties *mean* is decided by ``server/world.py`` and ``server/models/``,
which read them through the typed accessors of :class:`Entity`. Every read marks the property as
used; whatever is never read is reported as a warning, as Stage does
("property [x] is defined but not used").
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass
from typing import NamedTuple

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

#: Model types that Stage registers (libstage/typetable.cc) plus the entity kinds World::Load
#: handles itself. A ``define`` must derive from one of these or from an earlier ``define``.
STAGE_MODEL_TYPES = (
    "model",
    "actuator",
    "blinkenlight",
    "blobfinder",
    "bumper",
    "camera",
    "fiducial",
    "gripper",
    "lightindicator",
    "position",
    "ranger",
)
STAGE_ENTITY_TYPES = (*STAGE_MODEL_TYPES, "block", "sensor", "window")

#: Deepest nesting of entities accepted (keeps malformed files from exhausting the stack).
MAX_NESTING = 100

# ------------------------------------------------------------------------------------------
# Lexer
# ------------------------------------------------------------------------------------------
_TOKEN = re.compile(
    r"""
    (?P<ws>[ \t\r\f\v]+)
  | (?P<nl>\n)
  | (?P<comment>\#[^\n]*)
  | (?P<string>"[^"\n]*")
  | (?P<badstring>"[^"\n]*)
  | (?P<number>[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?(?![\w.]))
  | (?P<badnumber>[+-]?\.?\d[\w.]*)
  | (?P<word>[A-Za-z_][A-Za-z0-9_.\-]*(?:\[\d+\])?)
  | (?P<punct>[()\[\]])
    """,
    re.VERBOSE,
)


class Token(NamedTuple):
    kind: str  # string | number | word | ( | ) | [ | ] | eof
    text: str
    loc: Loc


def tokenize(text: str, path: str) -> list[Token]:
    """Split a world file into tokens; an unexpected character is a WorldFileError."""
    toks: list[Token] = []
    line, line_start, pos = 1, 0, 0
    n = len(text)
    match = _TOKEN.match
    while pos < n:
        m = match(text, pos)
        if m is None:
            loc = Loc(path, line, pos - line_start + 1)
            raise WorldFileError(loc, f"unexpected character {text[pos]!r}")
        kind = m.lastgroup
        if kind == "ws" or kind == "comment":  # most matches: nothing to keep
            pos = m.end()
            continue
        if kind == "nl":
            line += 1
            pos = line_start = m.end()
            continue
        loc = Loc(path, line, pos - line_start + 1)
        s = m.group()
        if kind == "badstring":
            raise WorldFileError(loc, 'unterminated string (expected a closing ")')
        elif kind == "string":
            toks.append(Token("string", s[1:-1], loc))
        elif kind == "badnumber":
            raise WorldFileError(loc, f"malformed number '{s}'")
        elif kind == "number":
            if not math.isfinite(float(s)):
                raise WorldFileError(loc, f"number {s} is out of range")
            toks.append(Token("number", s, loc))
        elif kind == "word":
            toks.append(Token("word", s, loc))
        elif kind == "punct":
            toks.append(Token(s, s, loc))
        pos = m.end()
    toks.append(Token("eof", "", Loc(path, line, pos - line_start + 1)))
    return toks


# ------------------------------------------------------------------------------------------
# Parser: tokens -> raw statements; macros are kept raw and expanded when instantiated.
# ------------------------------------------------------------------------------------------
@dataclass
class _RawEntity:
    type_name: str
    loc: Loc
    props: list[Property]
    children: list[_RawEntity]


@dataclass
class _Macro:
    name: str
    parent: str
    loc: Loc
    body: _RawEntity


class _Parser:
    def __init__(self, wf: WorldFile) -> None:
        self.wf = wf
        self.depth = 0

    def parse_file(self, path: str, stack: tuple[str, ...], top: _RawEntity) -> None:
        real = os.path.realpath(path)
        try:
            with open(path, encoding="utf-8", errors="replace") as f:
                text = f.read()
        except OSError as e:
            raise WorldFileError(None, f"{path}: cannot read world file: {e.strerror}") from None
        self.wf.files.append(path)
        toks = tokenize(text, path)
        i = 0
        while toks[i].kind != "eof":
            t = toks[i]
            if t.kind == "word" and t.text == "include":
                i = self._include(toks, i, path, stack + (real,), top)
            elif t.kind == "word" and t.text == "define":
                i = self._define(toks, i)
            elif t.kind == "word":
                i = self._statement(toks, i, top)
            else:
                raise WorldFileError(t.loc, self._expected("a property name or a model type", t))

    @staticmethod
    def _expected(what: str, t: Token) -> str:
        got = "end of file" if t.kind == "eof" else f"'{t.text}'"
        if t.kind == "string":
            got = f'"{t.text}"'
        return f"expected {what}, got {got}"

    def _include(self, toks, i, path, stack, top) -> int:
        t = toks[i + 1]
        if t.kind != "string":
            raise WorldFileError(t.loc, self._expected('a "file name" after include', t))
        inc = find_file(t.text, path)
        if inc is None:
            raise WorldFileError(
                t.loc,
                f'cannot open include file "{t.text}" (looked for {looked_for(t.text, path)})',
            )
        real = os.path.realpath(inc)
        if real in stack:
            chain = " -> ".join(os.path.basename(s) for s in (*stack, real))
            raise WorldFileError(t.loc, f'include cycle: "{t.text}" ({chain})')
        self.parse_file(inc, stack, top)
        return i + 2

    def _define(self, toks, i) -> int:
        name = toks[i + 1]
        if name.kind != "word":
            raise WorldFileError(name.loc, self._expected("a new type name after define", name))
        parent = toks[i + 2]
        if parent.kind != "word":
            raise WorldFileError(parent.loc, self._expected("a parent type after define", parent))
        if parent.text not in STAGE_ENTITY_TYPES and parent.text not in self.wf.macros:
            raise WorldFileError(
                parent.loc,
                f"unknown parent type '{parent.text}' in define {name.text} "
                f"(expected a Stage model type or an earlier define)",
            )
        if name.text in STAGE_ENTITY_TYPES:
            raise WorldFileError(name.loc, f"cannot redefine built-in type '{name.text}'")
        t = parent.text
        while t in self.wf.macros:
            if t == name.text:
                raise WorldFileError(
                    parent.loc, f"define {name.text} derives from itself (through '{parent.text}')"
                )
            t = self.wf.macros[t].parent
        op = toks[i + 3]
        if op.kind != "(":
            raise WorldFileError(op.loc, self._expected(f"'(' after define {name.text}", op))
        body = _RawEntity(parent.text, name.loc, [], [])
        j = self._body(toks, i + 4, body)
        old = self.wf.macros.get(name.text)
        if old is not None and old.loc != name.loc:
            self.wf.warn(name.loc, f"define {name.text} replaces the one at {old.loc.file_line}")
        self.wf.macros[name.text] = _Macro(name.text, parent.text, name.loc, body)
        return j

    def _value(self, toks, i, name: Token) -> tuple[list[Value], bool, int]:
        t = toks[i]
        if t.kind == "number":
            return [Value(float(t.text), t.loc, t.text)], False, i + 1
        if t.kind == "string":
            return [Value(t.text, t.loc)], False, i + 1
        if t.kind == "[":
            vals: list[Value] = []
            j = i + 1
            while True:
                u = toks[j]
                if u.kind == "]":
                    return vals, True, j + 1
                if u.kind in ("eof", ")"):
                    raise WorldFileError(
                        u.loc,
                        self._expected(f"']' to close tuple '{name.text}' opened at {t.loc}", u),
                    )
                if u.kind == "number":
                    vals.append(Value(float(u.text), u.loc, u.text))
                elif u.kind == "string":
                    vals.append(Value(u.text, u.loc))
                else:
                    raise WorldFileError(
                        u.loc,
                        self._expected(f"a number, a \"string\" or ']' in tuple '{name.text}'", u),
                    )
                j += 1
        raise WorldFileError(
            t.loc, self._expected(f"a number, a \"string\" or a [tuple] after '{name.text}'", t)
        )

    def _statement(self, toks, i, into: _RawEntity) -> int:
        """``word ( body )`` (a child entity) or ``word value`` (a property)."""
        name = toks[i]
        nxt = toks[i + 1]
        if nxt.kind == "(":
            if name.text in ("include", "define"):
                raise WorldFileError(name.loc, f"'{name.text}' is only allowed at the top level")
            if self.depth >= MAX_NESTING:
                raise WorldFileError(name.loc, f"models nested more than {MAX_NESTING} deep")
            child = _RawEntity(name.text, name.loc, [], [])
            self.depth += 1
            j = self._body(toks, i + 2, child)
            self.depth -= 1
            into.children.append(child)
            return j
        known = name.text in STAGE_ENTITY_TYPES or name.text in self.wf.macros
        if known and nxt.kind not in ("number", "string", "["):
            raise WorldFileError(nxt.loc, self._expected(f"'(' after '{name.text}'", nxt))
        vals, is_tuple, j = self._value(toks, i + 1, name)
        into.props.append(Property(name.text, vals, name.loc, is_tuple))
        return j

    def _body(self, toks, i, into: _RawEntity) -> int:
        while True:
            t = toks[i]
            if t.kind == ")":
                return i + 1
            if t.kind == "eof":
                raise WorldFileError(
                    t.loc, f"expected ')' to close '{into.type_name}' opened at {into.loc}"
                )
            if t.kind != "word":
                raise WorldFileError(t.loc, self._expected("a property name, a model or ')'", t))
            if t.text in ("include", "define"):
                raise WorldFileError(t.loc, f"'{t.text}' is only allowed at the top level")
            i = self._statement(toks, i, into)


# ------------------------------------------------------------------------------------------
# The loaded file
# ------------------------------------------------------------------------------------------
class WorldFile:
    """A parsed world file: ``world`` (entity 0, top-level properties) and its model tree."""

    def __init__(self, path: str | os.PathLike) -> None:
        path = os.fspath(path)  # a Path works as well as a str (and is sent as one)
        self.path = path
        self.files: list[str] = []
        self.macros: dict[str, _Macro] = {}
        self.warnings: list[Warning_] = []
        self._warned: set[tuple[Loc, str]] = set()
        self.unit_length = 1.0
        self.unit_angle = UNIT_ANGLE_RAD["degrees"]
        raw = _RawEntity("world", Loc(path, 1, 1), [], [])
        _Parser(self).parse_file(path, (), raw)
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

    def _chain(self, type_name: str) -> list[_Macro]:
        """The macros from ``type_name`` down to its built-in type (derived first)."""
        out: list[_Macro] = []
        t = type_name
        while t in self.macros:
            m = self.macros[t]
            out.append(m)
            t = m.parent
        return out

    def _instantiate(
        self, raw: _RawEntity, parent: Entity, outer: tuple[str, ...] = (), depth: int = 0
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


def search_dirs(relative_to: str) -> list[str]:
    """Where a file named in ``relative_to`` is looked for, in order (Stage's FileManager):
    beside that file, then each directory of the ``STAGEPATH`` environment variable."""
    dirs = [os.path.dirname(relative_to) or "."]
    dirs += [d for d in os.environ.get("STAGEPATH", "").split(os.pathsep) if d]
    return dirs


def looked_for(name: str, relative_to: str) -> str:
    """Where :func:`find_file` looked, for a message."""
    if os.path.isabs(name):
        return name
    return ", ".join(os.path.join(d, name) for d in search_dirs(relative_to))


def find_file(name: str, relative_to: str) -> str | None:
    """The file ``name`` (an include, a bitmap) refers to, or None if there is none."""
    if os.path.isabs(name):
        return name if os.path.isfile(name) else None
    for d in search_dirs(relative_to):
        p = os.path.join(d, name)
        if os.path.isfile(p):
            return p
    return None


def load(path: str) -> WorldFile:
    """Parse ``path`` (and its includes). Raises :class:`WorldFileError` on bad syntax."""
    return WorldFile(path)
