"""The layout's rules, read from the source (README, "How the code is laid out").

Every import of the package (lazy ones inside functions included) is an edge from one module to
another; the rules are about those edges: which folder may import which, no import circle, no
private name taken from another module, no module over 400 lines. Two checks run a fresh
interpreter: what importing the Zenoh device server loads, and what ``zenstage --help`` loads.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from functools import cache
from pathlib import Path

import pytest
from conftest import ROOT

PACKAGE = ("client", "proxies", "server", "tools", "worlds")
MAX_LINES = 400
#: The wire contract: what the server may import from proxies/.
WIRE = {"zenstage.proxies", "zenstage.proxies.wire", "zenstage.proxies.transport",
        "zenstage.proxies.zconfig"}  # fmt: skip
#: The controllers: they talk to a robot through the client library only, never the simulator.
CONTROLLERS = ("zenstage.client.stl", "zenstage.client.platforms", "zenstage.client.examples",
               "zenstage.client.exitcodes", "zenstage.client.weblobs")  # fmt: skip


def _name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return "zenstage." + ".".join(parts)


@cache
def modules() -> dict[str, Path]:
    return {_name(p): p for d in PACKAGE for p in sorted((ROOT / d).rglob("*.py"))}


@cache
def imports() -> dict[str, list[tuple[int, str, list[str]]]]:
    """Module -> [(line, imported module, names taken from it)], relative imports resolved; a
    ``from PKG import mod`` counts as an import of ``PKG.mod``."""
    mods = modules()
    out = {}
    for m, p in mods.items():
        found = []
        for node in ast.walk(ast.parse(p.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom):
                if node.level:
                    base = m.split(".") if p.name == "__init__.py" else m.split(".")[:-1]
                    base = base[: len(base) - (node.level - 1)]
                    target = ".".join(base + ([node.module] if node.module else []))
                else:
                    target = node.module or ""
                if not target.startswith("zenstage"):
                    continue
                names = [a.name for a in node.names]
                subs = [f"{target}.{n}" for n in names if f"{target}.{n}" in mods]
                if len(subs) < len(names):
                    found.append(
                        (node.lineno, target, [n for n in names if f"{target}.{n}" not in mods])
                    )
                found += [(node.lineno, s, []) for s in subs]
            elif isinstance(node, ast.Import):
                found += [
                    (node.lineno, a.name, []) for a in node.names if a.name.startswith("zenstage")
                ]
        out[m] = found
    return out


def _under(module: str, *prefixes: str) -> bool:
    return any(module == p or module.startswith(p + ".") for p in prefixes)


def _edges(src: tuple[str, ...], dst: tuple[str, ...]) -> list[str]:
    return [
        f"{modules()[m].relative_to(ROOT)}:{line}: imports {t}"
        for m, found in imports().items()
        if _under(m, *src)
        for line, t, _ in found
        if _under(t, *dst)
    ]


def test_client_imports_nothing_from_tools():
    assert _edges(("zenstage.client",), ("zenstage.tools",)) == []


def test_the_controllers_never_import_the_simulator():
    assert _edges(CONTROLLERS, ("zenstage.server",)) == []


def test_the_client_library_imports_only_itself():
    assert (
        _edges(("zenstage.proxies",), ("zenstage.client", "zenstage.server", "zenstage.tools"))
        == []
    )


def test_the_server_imports_only_the_wire_contract():
    assert _edges(("zenstage.server",), ("zenstage.client", "zenstage.tools")) == []
    beyond = [
        e for e in _edges(("zenstage.server",), ("zenstage.proxies",)) if e.split()[-1] not in WIRE
    ]
    assert beyond == []


def test_the_simulation_and_the_casters_stand_apart_from_the_device_server():
    assert (
        _edges(("zenstage.server.sim", "zenstage.server.casters"), ("zenstage.server.service",))
        == []
    )
    assert (
        _edges(("zenstage.server.casters",), ("zenstage.server.sim", "zenstage.server.render"))
        == []
    )


def test_the_simulation_imports_neither_zenoh_nor_msgpack():
    bad = []
    for m, p in modules().items():
        if not _under(m, "zenstage.server.sim", "zenstage.server.casters"):
            continue
        for node in ast.walk(ast.parse(p.read_text(encoding="utf-8"))):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else []
            if isinstance(node, ast.ImportFrom) and not node.level:
                names = [node.module or ""]
            bad += [f"{m}: {n}" for n in names if n.split(".")[0] in ("zenoh", "msgpack")]
    assert bad == []


def test_no_import_circle():
    graph = {
        m: {t for _, t, _ in found if t in modules() and t != m} for m, found in imports().items()
    }
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    circles = []

    def visit(v: str) -> None:  # Tarjan's strongly connected components
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                circles.append(sorted(comp))

    for v in graph:
        if v not in index:
            visit(v)
    assert circles == []


def test_no_private_name_across_modules():
    bad = []
    for m, found in imports().items():
        for line, t, names in found:
            bad += [
                f"{m}:{line}: {t}.{n}"
                for n in names
                if n.startswith("_") and not n.startswith("__")
            ]
            if t.rsplit(".", 1)[-1].startswith("_"):
                bad.append(f"{m}:{line}: {t}")
    for m, p in modules().items():
        tree = ast.parse(p.read_text(encoding="utf-8"))
        aliases = {
            a.asname or a.name
            for node in ast.walk(tree)
            if isinstance(node, ast.ImportFrom)
            and (node.level or (node.module or "").startswith("zenstage"))
            for a in node.names
        }
        bad += [
            f"{m}:{node.lineno}: {node.value.id}.{node.attr}"
            for node in ast.walk(tree)
            if isinstance(node, ast.Attribute)
            and isinstance(node.value, ast.Name)
            and node.value.id in aliases
            and node.attr.startswith("_")
            and not node.attr.startswith("__")
            and node.attr != "_replace"  # a named tuple's public API
        ]
    assert bad == []


def test_no_module_over_400_lines():
    long = {
        str(p.relative_to(ROOT)): n
        for p in modules().values()
        if (n := len(p.read_text(encoding="utf-8").splitlines())) > MAX_LINES
    }
    assert long == {}


def _fresh(code: str) -> list[str]:
    """The zenstage and heavy modules a fresh interpreter has loaded after ``code``."""
    probe = (
        f"import sys\n{code}\n"
        "print('\\n'.join(m for m in sys.modules if m.startswith('zenstage') or m in "
        "('matplotlib', 'rerun', 'gymnasium', 'distributed', 'pymunk', 'numba', 'zenoh')))"
    )
    r = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    return r.stdout.split()


def test_the_device_server_loads_no_client_and_no_tools():
    loaded = _fresh("import zenstage.server.service.zenoh_service")
    assert "zenstage.server.service.zenoh_service" in loaded
    assert [m for m in loaded if _under(m, "zenstage.client", "zenstage.tools")] == []
    assert "zenstage.proxies.client" not in loaded


def test_the_command_line_loads_no_command_before_it_runs():
    loaded = _fresh("import zenstage.tools.cli; zenstage.tools.cli.build_parser()")
    assert [m for m in loaded if not m.startswith("zenstage")] == []
    code = [m for m in loaded if _under(m, "zenstage.client", "zenstage.tools")]
    assert all(
        m.endswith((".commands", ".cli", ".common", ".exitcodes")) or m.count(".") < 3 for m in code
    ), code


def test_the_client_library_names_load_from_their_modules():
    import importlib

    import zenstage.proxies as proxies

    names = set(proxies.__all__) - set(proxies._constants)
    assert names == set(proxies._HOMES)
    for name, home in proxies._HOMES.items():
        assert getattr(proxies, name) is getattr(
            importlib.import_module(f"zenstage.proxies.{home}"), name
        )


def test_the_old_gym_id_still_works():
    gym = pytest.importorskip("gymnasium")
    import zenstage.tools.gymenv  # noqa: F401

    assert gym.spec("zenstage/Navigate-v0").entry_point == "zenstage.client.gym.envs:NavigateEnv"
