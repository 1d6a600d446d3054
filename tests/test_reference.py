"""Refactors change nothing: today's simulation against digests made before them; and the
simulation does not follow the CPU numpy runs on.

``tests/data/reference/sim.json`` was made by ``make.py`` beside it on the code before the kind
registry, scene and sensing (issue 12), with the numpy ray caster; the compiled caster must
give the same (states bit for bit, readings as the wire carries them). numpy picks SIMD kernels
by the CPU (an AVX-512 machine gets others than an AVX2 one, whose transcendentals give other
last bits), so the digests are made again in a subprocess with every extension numpy dispatches
to switched off (``NPY_DISABLE_CPU_FEATURES``) and must come out the same; and no state code
calls a numpy function whose result depends on the CPU (``server/casters/trig.py``).
"""

from __future__ import annotations

import ast
import importlib.util
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

HERE = Path(__file__).resolve().parent / "data" / "reference"
ROOT = Path(__file__).resolve().parents[1]
#: the one world left out of the numpy caster's run under switched-off dispatch: 300 robots
#: there take the numpy caster 45 s (the compiled caster's run covers it)
SLOW_FOR_NUMPY = ("arena300",)

_RUNS: dict[str, dict[str, list[str]]] = {}


def _make():
    spec = importlib.util.spec_from_file_location("reference_make", HERE / "make.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _digests(caster: str, monkeypatch) -> dict[str, list[str]]:
    """This process's digests with ``caster`` (made once a session)."""
    if caster not in _RUNS:
        monkeypatch.setenv("ZENSTAGE_CASTER", caster)
        _RUNS[caster] = _make().digests()
    return _RUNS[caster]


#: the numpy caster's run is the slower: the fast tier checks the compiled caster's alone
@pytest.mark.parametrize("caster", ["compiled", pytest.param("numpy", marks=pytest.mark.slow)])
def test_the_simulation_is_what_it_was(caster, monkeypatch):
    want = json.loads((HERE / "sim.json").read_text())
    got = _digests(caster, monkeypatch)
    assert got.keys() == want.keys()
    for world in want:
        assert got[world] == want[world], f"{world} ({caster} caster) differs from the reference"


_CHILD = """
import importlib.util, json, sys
import numpy as np
spec = importlib.util.spec_from_file_location("reference_make", sys.argv[1])
mod = importlib.util.module_from_spec(spec)
spec.loader.exec_module(mod)
simd = np.show_config(mode="dicts")["SIMD Extensions"]
print(json.dumps({"found": simd.get("found", []), "digests": mod.digests(tuple(sys.argv[2:]))}))
"""


def simd_extensions() -> tuple[list[str], list[str]]:
    """numpy's dispatch targets on this CPU: (found, not found); the baseline is neither."""
    simd = np.show_config(mode="dicts")["SIMD Extensions"]
    return list(simd.get("found", [])), list(simd.get("not found", []))


@pytest.mark.parametrize("caster", ["compiled", pytest.param("numpy", marks=pytest.mark.slow)])
def test_the_simulation_does_not_follow_numpys_simd_dispatch(caster, monkeypatch):
    """The digests again in a subprocess with every extension numpy dispatches to off (on
    this CPU the widest it has, e.g. X86_V3: AVX2 and FMA; on an AVX-512 one X86_V4 too)."""
    found, not_found = simd_extensions()
    off = " ".join(found + not_found)
    skip = SLOW_FOR_NUMPY if caster == "numpy" else ()
    env = {**os.environ, "ZENSTAGE_CASTER": caster, "NPY_DISABLE_CPU_FEATURES": off}
    child = subprocess.run(
        [sys.executable, "-c", _CHILD, str(HERE / "make.py"), *skip],
        capture_output=True, text=True, timeout=600, env=env, cwd=ROOT,
    )  # fmt: skip
    assert child.returncode == 0, child.stderr[-2000:]
    got = json.loads(child.stdout.strip().splitlines()[-1])
    assert got["found"] == [], f"NPY_DISABLE_CPU_FEATURES={off!r} left {got['found']} on"
    print(f"numpy dispatch {found or 'baseline only'} against baseline, {caster} caster")
    want = {w: d for w, d in _digests(caster, monkeypatch).items() if w not in skip}
    assert got["digests"].keys() == want.keys()
    for world in want:
        assert got["digests"][world] == want[world], (
            f"{world} ({caster} caster) differs with numpy's SIMD extensions {off} off"
        )


#: numpy functions giving other last bits on other CPUs: SIMD kernels chosen per CPU (on top
#: of those ``numpy.lib.introspect.opt_func_info`` lists) or BLAS's (dot, matmul: its kernels
#: are chosen per CPU, each with its own order of additions)
CPU_DEPENDENT = {
    "sin", "cos", "tan", "arcsin", "arccos", "arctan", "arctan2", "sinh", "cosh", "tanh",
    "arcsinh", "arccosh", "arctanh", "exp", "exp2", "expm1", "log", "log2", "log10", "log1p",
    "logaddexp", "logaddexp2", "power", "float_power", "cbrt", "sinc",
    "dot", "vdot", "inner", "matmul", "tensordot", "einsum",
}  # fmt: skip
#: dispatched but exact (IEEE +, -, *, /, sqrt, comparisons and selections): any CPU's kernel
#: gives the same bits
EXACT = {
    "add", "subtract", "multiply", "divide", "true_divide", "sqrt", "absolute", "negative",
    "positive", "square", "reciprocal", "minimum", "maximum", "fmin", "fmax", "equal",
    "not_equal", "less", "less_equal", "greater", "greater_equal", "argmax", "argmin", "frexp",
    "ldexp", "floor", "ceil", "rint", "trunc", "isnan", "isinf", "isfinite", "signbit",
    "copysign", "nextafter", "spacing", "fabs", "sign", "clip", "floor_divide", "remainder",
    "fmod", "divmod", "modf", "conjugate", "logical_and", "logical_or", "logical_xor",
    "logical_not", "bitwise_and", "bitwise_or", "bitwise_xor", "invert", "left_shift",
    "right_shift", "gcd", "lcm", "heaviside",
}  # fmt: skip


def _dispatched() -> set[str]:
    """The float64 functions numpy has more than one CPU's kernel of, less the exact ones."""
    try:
        from numpy.lib.introspect import opt_func_info
    except ImportError:  # numpy < 2.1: the list above alone
        return set()
    out = set()
    for name, sigs in opt_func_info(signature="float64").items():
        if any(t["available"] != t["available"].split()[-1] for t in sigs.values()):
            out.add(name)
    return out - EXACT


def test_no_state_code_calls_a_cpu_dependent_numpy_function():
    """The simulation (server/sim, server/casters) calls none of numpy's functions whose
    results follow the CPU: trig is ``math``'s or ``server/casters/trig.py``'s."""
    banned = CPU_DEPENDENT | _dispatched()
    bad = []
    files = sorted((ROOT / "server" / "sim").rglob("*.py"))
    files += sorted((ROOT / "server" / "casters").glob("*.py"))
    for path in files:
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            f = node.func if isinstance(node, ast.Call) else None
            name = None
            if isinstance(f, ast.Attribute):
                base = f.value
                if isinstance(base, ast.Name) and base.id in ("np", "numpy"):
                    name = f"np.{f.attr}" if f.attr in banned else None
                elif isinstance(base, ast.Attribute) and base.attr == "linalg":
                    name = f"np.linalg.{f.attr}"  # LAPACK and BLAS
                elif f.attr in ("dot", "vdot", "matmul"):
                    name = f".{f.attr}"  # an array's own (BLAS)
            if isinstance(node, ast.BinOp) and isinstance(node.op, ast.MatMult):
                name = "@"
            if name:
                bad.append(f"{path.relative_to(ROOT)}:{node.lineno}: {name}")
    assert not bad, "CPU-dependent numpy calls in the simulation:\n" + "\n".join(bad)


def test_the_compiled_math_is_the_c_librarys():
    """numba without Intel's SVML (not installed with zenstage): a compiled ``math.cos`` is
    the C library's, as numpy's baseline and ``math`` are; with SVML numba would vectorise
    loops with SVML's own (``NUMBA_DISABLE_INTEL_SVML=1`` turns it off)."""
    from numba.core import config
    from zenstage.server.casters import trig

    assert not config.USING_SVML, "numba uses Intel SVML: set NUMBA_DISABLE_INTEL_SVML=1"
    x = np.random.default_rng(25).uniform(-8.0, 8.0, 20_000)
    c, s = trig.cos_sin(x)
    assert c.tolist() == [math.cos(v) for v in x.tolist()]
    assert s.tolist() == [math.sin(v) for v in x.tolist()]
    assert trig.wrap(x).tolist() == [math.atan2(math.sin(v), math.cos(v)) for v in x.tolist()]
    assert trig.arctan(x).tolist() == [math.atan(v) for v in x.tolist()]
    poses, d = np.c_[x[:100], x[100:200], x[200:300]], np.c_[x[300:400], x[400:500], x[500:600]]
    out = np.empty_like(poses)
    trig.advance(poses, d, out)
    ref = [
        (px + dx * math.cos(a) - dy * math.sin(a), py + dx * math.sin(a) + dy * math.cos(a),
         math.atan2(math.sin(a + da), math.cos(a + da)))
        for (px, py, a), (dx, dy, da) in zip(poses.tolist(), d.tolist(), strict=True)
    ]  # fmt: skip
    assert out.tolist() == [list(r) for r in ref]


def test_a_few_elements_in_python_are_the_compiled_trig(monkeypatch):
    """Until numba is loaded, a few elements go through Python's ``math`` (``trig.py``): the
    same bits as the compiled kernels, in any shape."""
    from zenstage.server.casters import jit, trig

    x = np.random.default_rng(26).uniform(-8.0, 8.0, (trig.PYTHON_MAX_ELEMENTS // 4, 4))
    monkeypatch.setattr(jit, "loaded", lambda: True)
    assert not trig._small(x.size)
    compiled = [*trig.cos_sin(x), trig.wrap(x), trig.arctan(x)]
    poses, d = x[:, :3].copy(), x[:, 1:].copy() * 0.1
    moved = np.empty_like(poses)
    trig.advance(poses, d, moved)
    monkeypatch.setattr(jit, "loaded", lambda: False)
    assert trig._small(x.size)
    python = [*trig.cos_sin(x), trig.wrap(x), trig.arctan(x)]
    assert [a.tolist() for a in python] == [a.tolist() for a in compiled]
    assert all(a.shape == x.shape for a in python)
    out = np.empty_like(poses)
    trig.advance(poses, d, out)
    assert out.tolist() == moved.tolist()
