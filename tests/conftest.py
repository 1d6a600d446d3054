"""Shared test helpers: where things are, writing world files, running the real CLI."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

# The Ctrl-C tests need SIGINT to interrupt, here and in the commands they start. A suite
# started in the background by a non-interactive shell (`nohup bash tools/test.sh &`) inherits
# SIGINT ignored, and an ignored signal stays ignored across exec: Python's handler brings back
# the default in this process, and exec resets a handled signal to the default in every child.
signal.signal(signal.SIGINT, signal.default_int_handler)
# Every call of a kernel compiled ahead of time is checked against the types it was compiled
# for, here and in every command the tests start (``server/casters/aot.py``); a mismatch runs
# numba's instead and is counted.
os.environ.setdefault("ZENSTAGE_AOT_CHECK", "1")

ROOT = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("ZENSTAGE_SHARED", ROOT.parent / "shared"))
STAGE_WORLDS = SHARED / "stage-worlds"
WORLDS = ROOT / "worlds"
ZENSTAGE = [sys.executable, "-m", "zenstage.tools.cli"]


def run_cli(
    *args: str, timeout: float = 120, cwd: Path | None = None
) -> subprocess.CompletedProcess:
    """Run ``zenstage ARGS`` as a real subprocess; never hangs past ``timeout``."""
    return subprocess.run(
        [*ZENSTAGE, *args], capture_output=True, text=True, timeout=timeout, cwd=cwd
    )


@pytest.fixture
def write_world(tmp_path: Path):
    """Write world-file text to tmp_path/NAME and return its path."""

    def _write(text: str, name: str = "test.world") -> str:
        p = tmp_path / name
        p.write_text(text)
        return str(p)

    return _write


# A robot like Stage's pioneer2dx body (0.44 x 0.38 octagon), used by several tests.
BOT_DEFINE = """
define bot position (
  size [0.44 0.38 0.22] origin [-0.04 0 0 0] drive "diff"
  velocity_bounds [-0.5 0.5 0 0 0 0 -90 90]
  block( points 8 point[0] [-0.2 0.12] point[1] [-0.2 -0.12] point[2] [-0.12 -0.2555]
    point[3] [0.12 -0.2555] point[4] [0.2 -0.12] point[5] [0.2 0.12]
    point[6] [0.12 0.2555] point[7] [-0.12 0.2555] z [0 0.22] )
)
define wall model ( color "gray30" obstacle_return 1 )
"""


@pytest.fixture(scope="session", autouse=True)
def _compiled_kernels_cached():
    """Compile numba's kernels once, in this process, before any test: a fresh clone has no
    cache, and servers and workers started side by side would each compile them (about 20 s
    of CPU apiece). With the cache on disk this takes about a second."""
    from zenstage.server.sim import world as world_mod

    for path in (WORLDS / "s1.world", WORLDS / "training.world", STAGE_WORLDS / "simple.world"):
        w = world_mod.load(str(path))
        w.step()
    yield
