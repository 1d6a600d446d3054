"""``zenstage bench startup``: how long a fresh ``zenstage sim WORLD --steps 1`` takes, and a
fresh ``zenstage serve WORLD`` to its ready line, with the kernels compiled ahead of time
(``zenstage compile``) and numba's cache warm (issue 26: <= 0.5 s on Stage's simple.world).

The cases run in turn, round after round, so a machine's drift hits them all alike; each
reports the median wall time and CPU time (user + system: on a loaded machine the steadier
figure) over the rounds. The baselines are the interpreter alone and the interpreter importing
numpy, which every world needs, and Stage's simple.world without the kernels compiled ahead
(``ZENSTAGE_AOT=0``: numba loads them from its cache).
"""

from __future__ import annotations

import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from ..common import ROOT, WORLDS
from .sim import arena_world_text

#: Rounds when ``--steps`` does not say.
DEFAULT_ROUNDS = 5
#: Stage's own simple.world, where this project keeps it (``ZENSTAGE_SHARED``: the folder).
STAGE_SIMPLE = Path(os.environ.get("ZENSTAGE_SHARED", ROOT.parent / "shared")) / (
    "stage-worlds/simple.world"
)
TARGET_SIMPLE_S = 0.5
#: Chosen: a ready line later than this is a failed start.
SERVE_TIMEOUT_S = 60.0


def _children_cpu_s() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _run(cmd: list[str], env: dict[str, str] | None = None) -> tuple[float, float]:
    """(wall s, CPU s) of ``cmd`` run to its end (with ``env`` added to the environment)."""
    t0, c0 = time.perf_counter(), _children_cpu_s()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                   env={**os.environ, **(env or {})})  # fmt: skip
    return time.perf_counter() - t0, _children_cpu_s() - c0


def _process_cpu_s(pid: int) -> float:
    """CPU time (user + system, every thread) of a running process, from /proc (nan without)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
    except OSError:
        return float("nan")
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _serve(world: str) -> tuple[float, float]:
    """(wall s, CPU s) of ``zenstage serve world`` from its start to its ready line."""
    from ..jobs.procs import free_port, stop

    endpoint = f"tcp/127.0.0.1:{free_port()}"
    cmd = [*_zenstage(), "serve", world, "--listen", endpoint, "--no-progress"]
    t0 = time.perf_counter()
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, start_new_session=True
    )
    try:
        for line in proc.stdout:
            if "zenstage serve: ready" in line:
                return time.perf_counter() - t0, _process_cpu_s(proc.pid)
            if time.perf_counter() - t0 > SERVE_TIMEOUT_S:
                break
        raise RuntimeError(f"zenstage serve {world} did not get ready")
    finally:
        stop(proc)


def _zenstage() -> list[str]:
    return [sys.executable, "-m", "zenstage.tools.cli"]


def bench_startup(rounds: int = 0) -> dict:
    """Median wall and CPU time of each start-up case over ``rounds`` alternating rounds."""
    rounds = rounds or DEFAULT_ROUNDS
    tmp = tempfile.mkdtemp(prefix="zenstage-bench-")
    bots = os.path.join(tmp, "bots.world")
    with open(bots, "w") as f:
        f.write(arena_world_text(3, seed=26, size=6.0))
    py = [sys.executable, "-c"]
    sim = [*_zenstage(), "sim"]
    cases = {
        "python": lambda: _run([*py, "pass"]),
        "python_numpy": lambda: _run([*py, "import numpy"]),
        "sim_3_position_only_robots": lambda: _run([*sim, bots, "--steps", "1"]),
        "sim_s1_pioneer": lambda: _run([*sim, str(WORLDS / "s1.world"), "--steps", "1"]),
    }
    if STAGE_SIMPLE.exists():
        cases["sim_stage_simple"] = lambda: _run([*sim, str(STAGE_SIMPLE), "--steps", "1"])
        cases["sim_stage_simple_numba"] = lambda: _run(
            [*sim, str(STAGE_SIMPLE), "--steps", "1"], {"ZENSTAGE_AOT": "0"}
        )
        cases["serve_stage_simple_ready"] = lambda: _serve(str(STAGE_SIMPLE))
    cases["serve_s1_ready"] = lambda: _serve(str(WORLDS / "s1.world"))
    for run in cases.values():  # once each: numba's cache filled on a machine's first run
        run()
    times: dict[str, list[tuple[float, float]]] = {name: [] for name in cases}
    for _ in range(rounds):
        for name, run in cases.items():
            times[name].append(run())
    from ...server.casters import aot

    found = aot.find()
    out: dict = {"benchmark": "startup", "rounds": rounds, "cases": {},
                 "kernels_compiled_ahead": str(found[0]) if found else None}  # fmt: skip
    for name, ts in times.items():
        out["cases"][name] = {
            "wall_s": round(statistics.median(t for t, _ in ts), 3),
            "cpu_s": round(statistics.median(c for _, c in ts), 3),
            "wall_min_s": round(min(t for t, _ in ts), 3),
        }
    if "sim_stage_simple" in out["cases"]:
        got = out["cases"]["sim_stage_simple"]["wall_s"]
        out["target"] = {"sim_stage_simple_wall_s_max": TARGET_SIMPLE_S, "got": got}
    return out
