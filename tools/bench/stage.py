"""``zenstage bench stage``: Stage's own worlds, run as the side-by-side script runs them.

``../shared/anchors/stage/compare.sh`` times upstream Stage 4.3 against ``zenstage sim`` on
simple.world, benchmark/cave.world (100 fancy Pioneers, 19,600 rays a step) and
benchmark/hospital.world (1,000 robots with 12 IR each). This benchmark runs zenstage alone on
the same worlds, in this process and without start-up: every robot at 0.2 m/s and 0.4 rad/s
(compare.sh's ``--speed 0.2 0.4``), every ranger computed each step. The baseline of the same
run is the same world on one of numba's threads (Stage runs on one core), so the figure and its
one-thread figure are side by side. The worlds are read from the anchor's tarball (unpacked to
a temporary folder, never copied into the project); Stage's own figures come from compare.sh.
"""

from __future__ import annotations

import tarfile
import tempfile
import time
from pathlib import Path

from ...server.casters.jit import numba
from ...server.sim import world as world_mod
from .startup import STAGE_SIMPLE

#: The anchor's tarball of upstream Stage (``../shared/anchors/stage/``).
STAGE_TARBALL = STAGE_SIMPLE.parents[1] / "anchors" / "stage" / "stage-281ed731.tar.gz"
#: world -> its path inside the tarball
STAGE_WORLDS = {
    "simple": "stage/worlds/simple.world",
    "cave": "stage/worlds/benchmark/cave.world",
    "hospital": "stage/worlds/benchmark/hospital.world",
}
#: compare.sh's speeds for every robot (m/s, rad/s)
SPEED = (0.2, 0.4)
#: Chosen: each case runs for about this much wall time (s), after WARM_STEPS steps.
CASE_SECONDS = 3.0
WARM_STEPS = 10


def unpack(dest: str) -> Path:
    """Stage's worlds folder (world files, includes, bitmaps) unpacked under ``dest``."""
    if not STAGE_TARBALL.is_file():
        raise FileNotFoundError(f"{STAGE_TARBALL}: no Stage tarball (the shared folder's anchor)")
    with tarfile.open(STAGE_TARBALL) as tar:
        members = [m for m in tar.getmembers() if m.name.startswith("stage/worlds/")]
        tar.extractall(dest, members=members, filter="data")
    return Path(dest)


def _rate(w: world_mod.World, steps: int) -> tuple[float, int]:
    """Steps per second over ``steps`` steps (0: about CASE_SECONDS of them), and the count."""
    if not steps:
        t0 = time.perf_counter()
        for _ in range(3):
            w.step()
        steps = max(10, int(CASE_SECONDS / max((time.perf_counter() - t0) / 3, 1e-6)))
    t0 = time.perf_counter()
    for _ in range(steps):
        w.step()
    return steps / (time.perf_counter() - t0), steps


def _case(path: Path, steps: int) -> dict:
    w = world_mod.load(str(path))
    w.quit_time = 0.0  # Stage's quit_time ends its runs; here the step count does
    for name in w.robots:
        w.set_speed(name, SPEED[0], 0.0, SPEED[1])
    for _ in range(WARM_STEPS):
        w.step()
    nb = numba()
    threads = nb.get_num_threads()
    rate, k = _rate(w, steps)
    nb.set_num_threads(1)
    try:
        rate_1, _ = _rate(w, k)
    finally:
        nb.set_num_threads(threads)
    rays = sum(len(a.local) for a in w.sensors.arrays.values())
    return {
        "robots": len(w.positions),
        "rays_per_step": rays,
        "steps": k,
        "threads": threads,
        "x_real_time": round(rate * w.interval_sim, 1),
        "baseline_1_thread_x_real_time": round(rate_1 * w.interval_sim, 1),
        "speedup_vs_baseline": round(rate / rate_1, 2),
    }


def bench_stage(steps: int = 0) -> dict:
    """Each of Stage's three worlds: x real time on all threads and on one."""
    cases = {}
    with tempfile.TemporaryDirectory(prefix="zenstage-stage-") as tmp:
        root = unpack(tmp)
        for name, rel in STAGE_WORLDS.items():
            cases[name] = _case(root / rel, steps)
    return {
        "benchmark": "stage",
        "speed": list(SPEED),
        "cases": cases,
        "side_by_side": "bash ../shared/anchors/stage/compare.sh .venv/bin/zenstage 3",
    }
