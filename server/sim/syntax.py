"""Stage world-file syntax (Stage's ``libstage/worldfile.cc``): the lexer, the parser and where
included files are found. Text -> raw statements whose every value keeps its file:line:col;
``worldfile.py`` expands the macros into entities.
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass
from typing import NamedTuple, Protocol

from .entities import Loc, Property, Value, WorldFileError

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
class RawEntity:
    type_name: str
    loc: Loc
    props: list[Property]
    children: list[RawEntity]


@dataclass
class Macro:
    name: str
    parent: str
    loc: Loc
    body: RawEntity


class Parsed(Protocol):
    """What the parser fills in as it reads (``worldfile.WorldFile`` is one): the files read,
    the macros defined, the warnings."""

    files: list[str]
    macros: dict[str, Macro]

    def warn(self, loc: Loc, message: str) -> None: ...


class Parser:
    def __init__(self, wf: Parsed) -> None:
        self.wf = wf
        self.depth = 0

    def parse_file(self, path: str, stack: tuple[str, ...], top: RawEntity) -> None:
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
        body = RawEntity(parent.text, name.loc, [], [])
        j = self._body(toks, i + 4, body)
        old = self.wf.macros.get(name.text)
        if old is not None and old.loc != name.loc:
            self.wf.warn(name.loc, f"define {name.text} replaces the one at {old.loc.file_line}")
        self.wf.macros[name.text] = Macro(name.text, parent.text, name.loc, body)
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

    def _statement(self, toks, i, into: RawEntity) -> int:
        """``word ( body )`` (a child entity) or ``word value`` (a property)."""
        name = toks[i]
        nxt = toks[i + 1]
        if nxt.kind == "(":
            if name.text in ("include", "define"):
                raise WorldFileError(name.loc, f"'{name.text}' is only allowed at the top level")
            if self.depth >= MAX_NESTING:
                raise WorldFileError(name.loc, f"models nested more than {MAX_NESTING} deep")
            child = RawEntity(name.text, name.loc, [], [])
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

    def _body(self, toks, i, into: RawEntity) -> int:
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
