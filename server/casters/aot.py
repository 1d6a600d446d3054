"""The kernels compiled ahead of time (``numba.pycc``): loaded without numba at start-up.

``zenstage compile`` (``tools/kernels.py``, run by ``tools/setup.sh``) runs worlds under numba's
just-in-time compiler, reads each kernel's argument types off its dispatcher, and compiles
every kernel that was called from Python into one extension module, with a JSON file beside
it naming each kernel's export and argument types (:func:`build`). A world's first kernel call
then imports that module (about 1 ms) instead of numba (0.3 s) and its cached kernels' typing
registries (0.3-0.6 s). The module is found by a key over the simulation's sources, numpy's
version and the CPU (:func:`source_key`): edit a kernel and the old module is never loaded
(numba compiles instead until ``zenstage compile`` runs again).

A pycc function does not check what it is given (an int array where it expects floats is
read as floats), so a kernel's first call is checked against the argument types it was
compiled for (dtype, dimensions, C/F layout, tuple shapes; :func:`matches`), and on a mismatch
the kernel goes to numba for good. ``ZENSTAGE_AOT_CHECK=1`` checks every call (the tests do,
and count mismatches in :data:`MISMATCHES`); ``ZENSTAGE_AOT=0`` never loads the module.
"""

from __future__ import annotations

import hashlib
import importlib.machinery
import importlib.util
import json
import os
import platform
import sys
from collections.abc import Callable, Iterable
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

#: the sources compiled into the module: every file of these folders is in its key, but for
#: the two that only load kernels (this one and ``jit.py``)
SOURCE_DIRS = (Path(__file__).resolve().parent, Path(__file__).resolve().parents[1] / "sim")
LOADERS = ("aot.py", "jit.py")
#: kernels called with the wrong types since the module loaded (``ZENSTAGE_AOT_CHECK=1``)
MISMATCHES: list[str] = []

_state: dict[str, Any] = {}


def source_key() -> str:
    """16 hex digits over the simulation's sources, numpy's version, the Python and the CPU."""
    h = hashlib.sha256()
    for d in SOURCE_DIRS:
        for p in sorted(d.rglob("*.py")):
            if p.parent == SOURCE_DIRS[0] and p.name in LOADERS:
                continue
            h.update(p.relative_to(d.parent).as_posix().encode())
            h.update(p.read_bytes())
    h.update(f"{np.__version__} {sys.version} {platform.machine()} {_cpu_flags()}".encode())
    return h.hexdigest()[:16]


def _cpu_flags() -> str:
    """The CPU's feature flags (the module is compiled for this CPU), '' where unknown."""
    try:
        with open("/proc/cpuinfo", encoding="ascii", errors="replace") as f:
            for line in f:
                if line.startswith(("flags", "Features")):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor()


def directories() -> list[Path]:
    """Where modules are looked for, in order: ``$ZENSTAGE_KERNELS``, else the environment's
    ``share/zenstage/kernels``, then ``~/.cache/zenstage/kernels``."""
    if os.environ.get("ZENSTAGE_KERNELS"):
        return [Path(os.environ["ZENSTAGE_KERNELS"])]
    cache = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return [Path(sys.prefix) / "share" / "zenstage" / "kernels", cache / "zenstage" / "kernels"]


def module_name(key: str) -> str:
    """The extension module's name for a source key."""
    return f"zenstage_kernels_{key}"


def find(key: str | None = None) -> tuple[Path, Path] | None:
    """(extension, its JSON) built from these sources, or None."""
    name = module_name(key or source_key())
    for d in directories():
        for suffix in importlib.machinery.EXTENSION_SUFFIXES:
            so, meta = d / (name + suffix), d / (name + ".json")
            if so.is_file() and meta.is_file():
                return so, meta
    return None


def _load() -> tuple[ModuleType | None, dict]:
    """The module and its kernels' table, loaded once (None where there is none)."""
    if "module" in _state:
        return _state["module"], _state["table"]
    mod, table = None, {}
    if os.environ.get("ZENSTAGE_AOT", "1") != "0":
        found = find()
        if found is not None:
            so, meta = found
            try:  # an accelerator only: one that will not load leaves the kernels to numba
                spec = importlib.util.spec_from_file_location(so.name.split(".")[0], so)
                if spec is None or spec.loader is None:
                    raise ImportError(f"no loader for {so}")
                mod = importlib.util.module_from_spec(spec)
                spec.loader.exec_module(mod)
                table = json.loads(meta.read_text())["kernels"]
            except (ImportError, OSError, ValueError, KeyError, TypeError) as e:
                mod, table = None, {}
                _state["error"] = f"{so}: {type(e).__name__}: {e}"
    _state.update(module=mod, table=table)
    return mod, table


def load_error() -> str | None:
    """Why a module built for these sources did not load (None: it did, or there is none)."""
    _load()
    return _state.get("error")


def module_loaded() -> bool:
    """Whether the ahead-of-time module is loaded (a kernel looked for it and found it)."""
    return _state.get("module") is not None


def function(kernel: Any) -> Callable | None:
    """What runs ``kernel`` (a ``jit.Kernel``) from the module, its arguments checked (the
    first call, or every call with ``ZENSTAGE_AOT_CHECK=1``); None if the module lacks it."""
    mod, table = _load()
    entry = table.get(kernel.qualname)
    func = getattr(mod, entry["export"], None) if mod is not None and entry else None
    if func is None:
        return None
    return _Checked(kernel, func, entry["args"])


class _Checked:
    """A pycc function behind a check of its arguments' types (see the module's docstring)."""

    def __init__(self, kernel: Any, func: Callable, specs: list) -> None:
        self.kernel, self.func, self.specs = kernel, func, specs
        self.every = os.environ.get("ZENSTAGE_AOT_CHECK", "0") == "1"

    def __call__(self, *args: Any) -> Any:
        if len(args) == len(self.specs) and all(map(matches, args, self.specs)):
            if not self.every:
                self.kernel._compiled = self.func  # checked once: no check from now on
            return self.func(*args)
        MISMATCHES.append(self.kernel.qualname)
        self.kernel._compiled = f = self.kernel.dispatcher
        return f(*args)


def matches(value: Any, spec: Any) -> bool:
    """Whether ``value`` is of the type ``spec`` (:func:`type_spec`) says."""
    kind = spec[0]
    if kind == "array":
        _, dtype, ndim, layout = spec
        if not isinstance(value, np.ndarray) or value.ndim != ndim or value.dtype.name != dtype:
            return False
        return layout == "A" or value.flags[{"C": "C_CONTIGUOUS", "F": "F_CONTIGUOUS"}[layout]]
    if kind == "tuple":
        return (
            isinstance(value, tuple)
            and len(value) == len(spec[1])
            and all(map(matches, value, spec[1]))
        )
    if kind == "float":
        return isinstance(value, (float, int, np.floating, np.integer))
    if kind == "int":
        return isinstance(value, (int, np.integer))
    if kind == "bool":
        return isinstance(value, (bool, np.bool_))
    return False


def type_spec(t: Any) -> list:
    """numba type -> the plain spec :func:`matches` reads; ValueError for other types."""
    from numba.core import types

    if isinstance(t, types.Array):
        return ["array", str(np.dtype(str(t.dtype))), t.ndim, t.layout]
    if isinstance(t, types.BaseTuple):
        return ["tuple", [type_spec(x) for x in t.types]]
    if isinstance(t, types.Boolean):
        return ["bool"]
    if isinstance(t, types.Integer):
        return ["int"]
    if isinstance(t, types.Float):
        return ["float"]
    raise ValueError(f"no ahead-of-time type for {t}")


def merged(a: Any, b: Any) -> Any:
    """One numba type taking both ``a`` and ``b`` (arrays of another layout: layout 'A');
    ValueError where they differ otherwise."""
    from numba.core import types

    if a == b:
        return a
    arrays = isinstance(a, types.Array) and isinstance(b, types.Array)
    if arrays and (a.dtype, a.ndim) == (b.dtype, b.ndim):
        return a.copy(layout="A", readonly=a.mutable is False or b.mutable is False)
    tuples = isinstance(a, types.BaseTuple) and isinstance(b, types.BaseTuple)
    if tuples and len(a.types) == len(b.types):
        return types.Tuple([merged(x, y) for x, y in zip(a.types, b.types, strict=True)])
    raise ValueError(f"{a} and {b}")


def export_name(qualname: str) -> str:
    """A C name for a kernel: its module path under ``server`` and its name, ``__`` apart."""
    tail = qualname.split(".server.", 1)[-1]
    return tail.replace(".", "__")


def build(kernels: Iterable[Any], out: Path) -> tuple[Path, list[str]]:
    """Compile every kernel (``jit.Kernel``) numba has compiled for Python callers into the
    module for the current sources, in ``out``. Returns (extension, notes on kernels left to
    numba). numba is loaded by then; the kernels' dispatchers hold their argument types."""
    from numba.core.types import Literal
    from numba.pycc import CC

    key = source_key()
    name = module_name(key)
    cc = CC(name)
    cc.output_dir = str(out)
    cc.target_cpu = "host"  # as numba's JIT compiles: the same instructions, the same bits
    cc.verbose = False
    table, notes = {}, []
    for k in kernels:
        d = k._dispatcher
        if d is None or not d.signatures or k.options.get("inline") == "always":
            continue
        if any(isinstance(a, Literal) for sig in d.signatures for a in sig):
            continue  # a constant argument: called from compiled code only
        if k.options.get("parallel"):
            notes.append(f"{k.qualname}: parallel (numba's threads), left to numba")
            continue
        try:
            args = list(d.signatures[0])
            for sig in d.signatures[1:]:
                args = [merged(a, b) for a, b in zip(args, sig, strict=True)]
            d.compile(tuple(args))  # the merged types' return type
            sig = d.overloads[tuple(args)].signature
            specs = [type_spec(a) for a in args]
        except (ValueError, TypeError) as e:
            notes.append(f"{k.qualname}: {e}, left to numba")
            continue
        export = export_name(k.qualname)
        cc.export(export, sig)(k.py_func)
        table[k.qualname] = {"export": export, "args": specs}
    out.mkdir(parents=True, exist_ok=True)
    for old in out.glob("zenstage_kernels_*"):  # built for other sources: never loaded again
        old.unlink()
    cc.compile()
    meta = out / (name + ".json")
    meta.write_text(json.dumps({"key": key, "kernels": table}, indent=1) + "\n")
    for suffix in importlib.machinery.EXTENSION_SUFFIXES:
        if (out / (name + suffix)).is_file():
            return out / (name + suffix), notes
    raise RuntimeError(f"pycc wrote no module {name} in {out}")
