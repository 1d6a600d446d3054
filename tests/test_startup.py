"""What a command's start-up loads (issue 26: nothing a world does not use): ``zenstage sim``
in a fresh interpreter, on a world whose robots have no sensor and on Stage's simple.world.
Which modules are loaded, never how long they take (the timings are ``zenstage bench
startup``'s)."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest
from conftest import STAGE_WORLDS
from zenstage.tools.bench.sim import arena_world_text

#: Packages a start-up may do without, and what each costs it (2026-12-22, this machine).
HEAVY = (
    "numba",  # 0.2-0.3 s, and 0.3 s more for its first kernel
    "scipy.spatial",  # 0.2 s: no k-d tree any more (the broad phase grids the robots)
    "scipy.linalg",  # 0.2-0.3 s: numba's BLAS probe
    "cffi",  # 40 ms: numba's cffi support
    "pymunk",  # the narrow phase's oracle only (and polygons that are not convex)
    "zenoh",
    "msgspec",  # the wire: only commands that talk over Zenoh
    "tqdm",  # the progress line: only when one is drawn
    "rosbags",  # ROS 2's messages: only serve --ros2 and record --ros2
    "xxhash",
)


def _loaded_by_sim(world: str, *opts: str, aot: bool = True) -> set[str]:
    """The HEAVY modules loaded once ``zenstage sim world`` has run in a fresh interpreter,
    with the kernels compiled ahead of time (``zenstage compile``) or without them."""
    probe = (
        "import sys\nfrom zenstage.tools import cli\n"
        f"assert cli.main(['sim', {world!r}, '-q', '--no-progress', *{list(opts)!r}]) == 0\n"
        f"print(' '.join(m for m in {HEAVY!r} if m in sys.modules))"
    )
    env = {**os.environ, "ZENSTAGE_AOT": "1" if aot else "0"}
    r = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, timeout=300, env=env
    )
    assert r.returncode == 0, r.stderr
    return set(r.stdout.splitlines()[-1].split())


@pytest.fixture(scope="module")
def compiled() -> None:
    """The kernels compiled ahead of time for these sources (``tools/setup.sh`` does it)."""
    from zenstage.server.casters import aot

    assert aot.find() is not None, "no kernels compiled for these sources: run zenstage compile"


@pytest.mark.parametrize("aot", [True, False], ids=["compiled ahead", "numba"])
def test_a_world_without_sensors_loads_only_the_compiled_physics(tmp_path, aot, request):
    if aot:
        request.getfixturevalue("compiled")
    world = tmp_path / "bots.world"
    world.write_text(arena_world_text(3, seed=26, size=6.0))  # 3 robots: the pair broad phase
    opts = ("--steps", "20", "--speed", "0.4", "0.3")
    assert _loaded_by_sim(str(world), *opts, aot=aot) == (set() if aot else {"numba"})


@pytest.mark.parametrize("aot", [True, False], ids=["compiled ahead", "numba"])
def test_stages_simple_world_loads_none_of_numba_with_its_kernels_compiled(aot, request):
    """With the kernels compiled ahead of time nothing heavy loads; without them numba does,
    but not what numba could use (scipy's BLAS, cffi)."""
    world = STAGE_WORLDS / "simple.world"
    if not world.exists():
        pytest.skip(f"no {world}")
    if aot:
        request.getfixturevalue("compiled")
    opts = ("--steps", "2", "--speed", "0.2", "0.4")
    assert _loaded_by_sim(str(world), *opts, aot=aot) == (set() if aot else {"numba"})
