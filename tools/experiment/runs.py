"""The experiment's runs: what names one (its job, pair seed and fingerprint) and one run in a
worker process (``run_job``: a reset server or in-process world, the STL loop, its record).

The driver (``transfer.py``) plans the jobs and fans them out; the calibration
(``calibration.py``) runs the same ``run_job`` in-process.
"""

from __future__ import annotations

import atexit
import contextlib
import dataclasses
import functools
import multiprocessing.util
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ...client.stl.loop import PoseTrail
from ..common import ROOT, file_digest, params_digest, version, world_digest

#: Poses kept for the trail pictures: one every this many control cycles (0.1 s each).
PATH_EVERY = 5


@dataclass(frozen=True)
class Job:
    world: str  # short name: s1, s2, s3, training
    world_file: str
    platform: str
    mode: str
    run: int
    seed: int
    genome: str
    limit: float | None
    params: str | None
    fingerprint: dict = dataclasses.field(default_factory=dict, compare=False)

    @property
    def key(self) -> tuple[str, str, str, int]:
        return (self.world, self.platform, self.mode, self.run)


#: The parameter sections no STL run reads (the LTL's GA): a change there is not a new run.
RUN_UNREAD = ("ltl",)


def fingerprint(world_file: str, genome: str, params: str | None, **run) -> dict:
    """What determines a run; two runs with equal fingerprints are the same run."""
    return {
        "world": world_digest(world_path(world_file)),
        "genome": file_digest(genome),
        "params": params_digest(params, RUN_UNREAD),
        **run,
        "version": version(),
    }


def pair_seed(seed: int, world: str, run: int) -> int:
    """The seed both modes of run ``run`` in ``world`` share (layout, noise, controller)."""
    tag = int.from_bytes(world.encode()[:8].ljust(8, b"\0"), "little")
    ss = np.random.SeedSequence([seed, tag, run])
    return int(ss.generate_state(1, np.uint32)[0])


def shown(p: Path, beside: Path | None = None) -> str:
    """A file (a world, a genome) as the records keep it: relative to the project if it lies
    inside, else to ``beside`` (the output folder) if it lies there, else absolute."""
    p = p.resolve()
    for base in (ROOT, beside):
        if base is not None and p.is_relative_to(base.resolve()):
            return str(p.relative_to(base.resolve()))
    return str(p)


def world_path(shown: str) -> str:
    """The file behind a record's world_file."""
    p = Path(shown)
    return str(p if p.is_absolute() else ROOT / p)


# -- one run, in a worker process ----------------------------------------------------------
_SERVER: dict[str, object] = {}


def _server_for(world_file: str, limit: float | None) -> str:
    """This worker's server for ``world_file`` (one at a time), started if need be."""
    from ..jobs import procs

    key = f"{world_file}|{limit}"
    if _SERVER.get("key") == key and _SERVER["proc"].poll() is None:
        return _SERVER["endpoint"]
    _stop_server()
    args = ["--stay", "--quiet"]
    if limit is not None:
        args += ["--quit-time", str(limit)]
    stack = contextlib.ExitStack()
    endpoint, proc = stack.enter_context(procs.server(world_file, *args))
    _SERVER.update(key=key, stack=stack, endpoint=endpoint, proc=proc)
    return endpoint


def _stop_server() -> None:
    stack = _SERVER.pop("stack", None)
    _SERVER.clear()
    if stack is not None:
        stack.close()


# A pool worker leaves through os._exit, which skips atexit but runs multiprocessing's own
# finalizers: register with both, so no server outlives its worker.
atexit.register(_stop_server)
multiprocessing.util.Finalize(None, _stop_server, exitpriority=10)


def _client_for(job: dict):
    """A client on robot r0 of this run's world, reset to the run's seed, and its world file.

    Over Zenoh (the experiment): this worker's server. In-process (``job["inprocess"]``, the
    calibration script): a world this worker keeps, the same protocol and trajectory.
    """
    from ...proxies import PlayerClient, SimulationProxy

    file = world_path(job["world_file"])
    if job.get("inprocess"):
        from ...server.service.inprocess import InProcessTransport

        w = _local_world(file)
        w.quit_time = _limit(job)
        w.reset(job["seed"])
        return PlayerClient(transport=InProcessTransport(w), robot="r0")
    endpoint = _server_for(file, job["limit"])
    client = PlayerClient(connect=endpoint, robot="r0", timeout=10.0)
    try:
        SimulationProxy(client).Reset(job["seed"])
    except BaseException:
        client.close()
        raise
    return client


#: This worker's worlds for in-process runs: file -> world.
_WORLDS: dict[str, object] = {}
#: Routes to the goal of fixed-layout worlds: file -> (route, the start's distance (m)).
_ROUTES: dict[str, tuple] = {}
#: One world per file to lay out for routes (sensing off).
_ROUTE_WORLDS: dict[str, object] = {}


@functools.lru_cache(maxsize=64)
def _quit_time(file: str) -> float | None:
    """The world file's ``quit_time`` (s), None if it has none (0: run until the goal)."""
    from ...server.sim import worldfile

    q = worldfile.load(file).world.read_float("quit_time", 0.0)
    return q if q > 0 else None


def _limit(job: dict) -> float:
    """A run's time limit (s): --limit, else the world's quit_time (0: none)."""
    if job["limit"] is not None:
        return job["limit"]
    return _quit_time(world_path(job["world_file"])) or 0.0


def _local_world(file: str):
    """This worker's own copy of a world for in-process runs."""
    from ...server.sim import world as world_mod

    if file not in _WORLDS:
        _WORLDS[file] = world_mod.load(file, 0)
    return _WORLDS[file]


def _route(file: str, seed: int) -> tuple:
    """The route to the goal of ``file``'s layout for ``seed``, and the start's distance (m).

    Kept per file for a fixed layout; built anew for a re-placed one (S3), whose grid differs
    from seed to seed.
    """
    from ...client.ltl.route import Route
    from ...server.sim import world as world_mod

    if file in _ROUTES:
        return _ROUTES[file]
    if file not in _ROUTE_WORLDS:
        w = world_mod.load(file, 0)
        w.sensing = False
        _ROUTE_WORLDS[file] = w
    w = _ROUTE_WORLDS[file]
    w.reset(seed)
    route = Route(w)
    out = (route, route.remaining(float(w.poses[0, 0]), float(w.poses[0, 1])))
    if not w.place_boxes:
        _ROUTES[file] = out
    return out


def route_progress(world_file: str, seed: int, path: list[list[float]], reached: bool) -> float:
    """The share of the shortest route to the goal the robot covered at best (1 at the goal)."""
    if reached:
        return 1.0
    if not path:
        return 0.0
    route, start = _route(world_path(world_file), seed)
    if not np.isfinite(start) or start <= 0:
        return 0.0
    best = min(route.remaining(float(x), float(y)) for x, y, *_ in path)
    return round(max(0.0, 1.0 - min(best, start) / start), 4)


def run_job(job: dict) -> dict:
    """One run: reset the world to the pair seed, run the STL loop, keep its path and figures."""
    from ...client.stl import run as stl_run
    from ...client.stl.diagnostics import Diagnostics

    path = PoseTrail(every=PATH_EVERY, digits=3)
    diag = Diagnostics()

    def trace(cycle) -> None:
        path(cycle)
        diag(cycle)

    t0 = time.perf_counter()
    client = _client_for(job)
    finish = None
    if job.get("record") and not job.get("inprocess"):  # --record: the world and the mind
        from ..viewing.view import record_world_and_mind

        traced, finish = record_world_and_mind(_SERVER["endpoint"], job["record"], "r0", trace)
    else:
        traced = trace
    try:
        out = stl_run.run(
            job["genome"],
            job["platform"],
            job["mode"],
            client=client,
            seed=job["seed"],
            params=job["params"],
            trace=traced,
        )
    finally:
        client.close()
        if finish is not None:
            finish()
    limit = _limit(job) or None  # --limit or the world's quit_time, not this run's task time
    goal = out.status == "goal"
    return {
        "world": job["world"],
        "world_file": job["world_file"],
        "platform": job["platform"],
        "mode": job["mode"],
        "run": job["run"],
        "seed": job["seed"],
        "t": round(out.task_time if goal else (limit or out.task_time), 3),
        "c": out.collisions,
        "outcome": out.status,
        "limit": limit,
        "robot": out.robot,
        "genome": shown(Path(job["genome"])),
        "cycles": out.cycles,
        "switches": out.switches,
        "wall_s": round(time.perf_counter() - t0, 3),
        "progress": route_progress(job["world_file"], job["seed"], path.poses, goal),
        "diag": diag.summary(goal),
        "fingerprint": job.get("fingerprint", {}),
        "path": path.poses,
    }
