"""``zenstage compile``: the simulation's kernels compiled ahead of time (``casters/aot.py``).

The kernels' argument types are read off numba's dispatchers after stepping the bundled
worlds (every robot driven, every sensor computed): the e-puck's and the Pioneer's worlds,
the calibration and test-suite samples, the cave (many robots, lasers, the parallel cast), and
arenas of 1 to 1,000 robots as the benchmarks make them.
Those types are what the simulation passes wherever it runs, and a call with other types is
caught by the first-call check and compiled by numba instead (``aot.py``).
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from .common import UserError

#: the worlds stepped to learn the kernels' argument types (under the bundled worlds folder)
TYPE_WORLDS = ("*.world", "calibration/*.world", "bench/*.world", "suite/arena-00.world",
               "suite/maze-00.world")  # fmt: skip
#: Chosen: steps per world (each kernel runs in the first; some only once robots move or meet)
TYPE_STEPS = 20
#: every robot's command while the types are learnt (m/s, rad/s)
TYPE_SPEED = (0.3, 0.5)


def learn_types() -> int:
    """Step the bundled worlds under numba's JIT so each kernel's dispatcher holds the types it
    was called with; returns the worlds stepped."""
    os.environ["ZENSTAGE_AOT"] = "0"  # the JIT's dispatchers, not a module built before
    from ..server.sim import world as world_mod
    from ..worlds import __file__ as worlds_init
    from .bench.sim import arena_world_text, sonar_body

    root = Path(worlds_init).parent
    paths = sorted({p for pattern in TYPE_WORLDS for p in root.glob(pattern)})
    with tempfile.TemporaryDirectory() as tmp:  # arenas as the benchmarks make them
        for name, text in {
            "arena-1": arena_world_text(1, seed=1),
            "arena-30": arena_world_text(30, seed=30, size=8.0),
            "arena-1000": arena_world_text(1000, seed=1000),
            "arena-30-sonar": arena_world_text(30, seed=31, size=12.0, body=sonar_body()),
        }.items():
            (Path(tmp) / f"{name}.world").write_text(text)
            paths.append(Path(tmp) / f"{name}.world")
        for p in paths:
            _step(world_mod.load(str(p), seed=1))
    return len(paths)


def _step(w) -> None:
    """TYPE_STEPS steps of world ``w`` with every robot driven and every image drawn."""
    w.quit_time = 0.0
    for name in w.robots:
        w.set_speed(name, TYPE_SPEED[0], 0.0, TYPE_SPEED[1])
    for m in w.cameras:  # images are drawn when asked for
        w.image(m)
    for _ in range(TYPE_STEPS):
        w.step()
    for m in w.cameras:
        w.image(m)


def compile_kernels(out: Path | None, report: Callable[[str], None] = print) -> Path:
    """Learn the kernels' types, compile them into ``out`` (default: the first writable of
    ``aot.directories()``), and return the module's path."""
    from ..server.casters import aot, jit

    t0 = time.perf_counter()
    dirs = [out] if out is not None else aot.directories()
    target = next((d for d in dirs if _writable(d)), None)
    if target is None:
        raise UserError(f"no writable directory for the kernels: {', '.join(map(str, dirs))}")
    try:
        import numba.pycc  # noqa: F401 - pending deprecation since numba 0.57, still there in 0.68
    except ImportError as e:
        raise UserError(f"numba.pycc is not available ({e}): numba compiles the kernels") from None
    n = learn_types()
    so, notes = aot.build(jit.KERNELS, target)
    for line in notes:
        report(f"  {line}")
    report(f"kernels compiled ahead of time: {so} ({n} worlds, {time.perf_counter() - t0:.0f} s)")
    return so


def _writable(d: Path) -> bool:
    try:
        d.mkdir(parents=True, exist_ok=True)
    except OSError:
        return False
    return os.access(d, os.W_OK)


def cmd_compile(args: argparse.Namespace) -> int:
    from ..server.casters import aot

    found = aot.find()  # a hash over the simulation's sources: once
    if args.check:
        error = aot.load_error() if found else None
        if error:
            print(f"kernels: {error} (numba compiles them; zenstage compile --force)")
            return 1
        print(f"kernels: {found[0] if found else 'not compiled for these sources'}")
        return 0 if found else 1
    if not args.force and args.output is None and found is not None:
        print(f"kernels: up to date ({found[0]})")
        return 0
    compile_kernels(args.output)
    return 0


def add_compile(command: Callable[..., argparse.ArgumentParser]) -> None:
    c = command(
        "compile",
        "compile the simulation's kernels ahead of time (numba.pycc): worlds then start "
        "without loading numba",
    )
    c.add_argument("-o", "--output", type=Path, help="directory (default: the environment's "
                   "share/zenstage/kernels, else ~/.cache/zenstage/kernels)")  # fmt: skip
    c.add_argument("--force", action="store_true", help="compile even if up to date")
    c.add_argument("--check", action="store_true", help="only say whether they are up to date")
    c.set_defaults(func=cmd_compile)
