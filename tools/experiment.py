"""``zenstage experiment``: the transfer paper's experiment (its sec. 4-5, Table 2, Fig. 3).

    zenstage experiment [--worlds s1 s2 s3] [--runs 30] [--genome genomes/epuck-evolved.txt]
                        [--out results/] [--platform pioneer|epuck] [--seed N] [--limit S]
                        [--params FILE] [--modes idiotypic rl single random]
                        [--workers K | --scheduler tcp://HOST:8786]

For each world, ``--runs`` runs of the STL controller in each of ``--modes`` (default all four:
the idiotypic network, RL only, and the baselines ``single``, the fittest set alone, and
``random``, a random set each cycle), each over
Zenoh against a real ``zenstage serve`` process: every worker keeps one server (restarted only
when its world changes) and resets it through the simulation interface before each run, with
the run's pair seed. Run k of every mode shares that seed, so in S3, whose obstacles, block and
start are re-placed on reset, all modes meet the same layout (paired data). A run that has not
reached the goal by the limit (the world's quit_time, 900 s, or ``--limit``) fails.

``--suite DIR`` runs a folder of generated worlds (``zenstage worldgen``; ``tools/suite.py``)
instead: ``--runs`` pair seeds per family, spread over its worlds, every mode sharing each.

``OUT/runs.jsonl`` gets one line per run as it ends (flushed and fsynced); the same command
after an interruption runs only what is missing. Each record keeps the run's fingerprint: content
hashes of the world (with its includes and bitmaps), the genome and the parameters, and the
limit, mode, platform, seed and zenstage version. A record whose fingerprint differs from the
command's is refused, naming what differs (the same content by another path is the same run).

At the end ``tools/report.py`` writes ``table2.md``/``.csv`` (ours beside the paper's),
``trails-<world>.png`` and ``boxplots.png``.
"""

from __future__ import annotations

import argparse
import atexit
import contextlib
import dataclasses
import functools
import json
import multiprocessing.util
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..client.stl import genome as genome_mod
from ..client.stl import params as params_mod
from ..client.stl.loop import PoseTrail
from ..client.stl.network import MODES
from . import analyze, report, stats, suite
from .common import (
    EXIT_INTERRUPTED,
    EXIT_USER_ERROR,
    GENOME,
    ROOT,
    UserError,
    file_digest,
    params_digest,
    version,
    world_digest,
)
from .common import resolve_world as find_world
from .executors import Executor, make_executor

RUNS_FILE = "runs.jsonl"
DIAGNOSTICS_FILE = "diagnostics.md"
#: Poses kept for the trail pictures: one every this many control cycles (0.1 s each).
PATH_EVERY = 5
PLATFORM_OF_WORLD = {"training": "epuck"}


class ExperimentError(UserError):
    """A bad option, genome, world or results file: one line for the user."""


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


def fingerprint(world_file: str, genome: str, params: str | None, **run) -> dict:
    """What determines a run; two runs with equal fingerprints are the same run."""
    return {
        "world": world_digest(world_path(world_file)),
        "genome": file_digest(genome),
        "params": params_digest(params),
        **run,
        "version": version(),
    }


#: How a fingerprint field is named in a refusal.
FINGERPRINT_WHAT = {
    "world": "world content (the file, its includes or bitmaps)",
    "genome": "genome content",
    "params": "parameters (--params or defaults.toml)",
    "limit": "--limit",
    "mode": "mode",
    "platform": "--platform",
    "seed": "seed (--seed)",
    "version": "zenstage version",
}


def pair_seed(seed: int, world: str, run: int) -> int:
    """The seed both modes of run ``run`` in ``world`` share (layout, noise, controller)."""
    tag = int.from_bytes(world.encode()[:8].ljust(8, b"\0"), "little")
    ss = np.random.SeedSequence([seed, tag, run])
    return int(ss.generate_state(1, np.uint32)[0])


def resolve_world(name: str) -> tuple[str, str]:
    """(short name, file as records keep it) for ``s1`` or a path to a world file."""
    try:
        f = Path(find_world(name))
    except UserError as e:
        raise ExperimentError(f"--worlds {e}") from None
    return f.stem, _shown(f)


def _shown(p: Path) -> str:
    """A world file as the records keep it: relative to the project if it lies inside."""
    try:
        return str(p.resolve().relative_to(ROOT))
    except ValueError:
        return str(p.resolve())


def world_path(shown: str) -> str:
    """The file behind a record's world_file."""
    p = Path(shown)
    return str(p if p.is_absolute() else ROOT / p)


def modes_of(args: argparse.Namespace) -> tuple[str, ...]:
    """The modes to run: ``--modes`` in ``MODES``' order, without repeats (none given: all)."""
    chosen = getattr(args, "modes", None) or MODES
    unknown = [m for m in chosen if m not in MODES]
    if unknown:
        raise ExperimentError(
            f"--modes {unknown[0]!r} is not a mode; choose from {', '.join(MODES)}"
        )
    return tuple(m for m in MODES if m in chosen)


def jobs_for(args: argparse.Namespace) -> list[Job]:
    if getattr(args, "suite", None):  # --suite: per family, pair seeds spread over its worlds
        return suite.jobs_for(args)
    jobs = []
    modes = modes_of(args)
    for name in args.worlds:
        short, path = resolve_world(name)
        for k in range(args.runs):
            s = pair_seed(args.seed, short, k)
            for mode in modes:
                fp = fingerprint(
                    path,
                    args.genome,
                    args.params,
                    limit=args.limit,
                    mode=mode,
                    platform=args.platform,
                    seed=s,
                )
                jobs.append(
                    Job(
                        short,
                        path,
                        args.platform,
                        mode,
                        k,
                        s,
                        args.genome,
                        args.limit,
                        args.params,
                        fp,
                    )
                )
    return jobs


# -- one run, in a worker process ----------------------------------------------------------
_SERVER: dict[str, object] = {}


def _server_for(world_file: str, limit: float | None) -> str:
    """This worker's server for ``world_file`` (one at a time), started if need be."""
    from . import procs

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
    from ..proxies import PlayerClient, SimulationProxy

    file = world_path(job["world_file"])
    if job.get("inprocess"):
        from ..server.inprocess import InProcessTransport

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
    from ..server import worldfile

    q = worldfile.load(file).world.read_float("quit_time", 0.0)
    return q if q > 0 else None


def _limit(job: dict) -> float:
    """A run's time limit (s): --limit, else the world's quit_time (0: none)."""
    if job["limit"] is not None:
        return job["limit"]
    return _quit_time(world_path(job["world_file"])) or 0.0


def _local_world(file: str):
    """This worker's own copy of a world for in-process runs."""
    from ..server import world as world_mod

    if file not in _WORLDS:
        _WORLDS[file] = world_mod.load(file, 0)
    return _WORLDS[file]


def _route(file: str, seed: int) -> tuple:
    """The route to the goal of ``file``'s layout for ``seed``, and the start's distance (m).

    Kept per file for a fixed layout; built anew for a re-placed one (S3), whose grid differs
    from seed to seed.
    """
    from ..server import world as world_mod
    from .route import Route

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
    from ..client.stl import run as stl_run
    from ..client.stl.diagnostics import Diagnostics

    path = PoseTrail(every=PATH_EVERY, digits=3)
    diag = Diagnostics()

    def trace(cycle) -> None:
        path(cycle)
        diag(cycle)

    t0 = time.perf_counter()
    client = _client_for(job)
    finish = None
    if job.get("record") and not job.get("inprocess"):  # --record: the world and the mind
        from .view import record_world_and_mind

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
        "genome": job["genome"],
        "cycles": out.cycles,
        "switches": out.switches,
        "wall_s": round(time.perf_counter() - t0, 3),
        "progress": route_progress(job["world_file"], job["seed"], path.poses, goal),
        "diag": diag.summary(goal),
        "fingerprint": job.get("fingerprint", {}),
        "path": path.poses,
    }


# -- the driver -----------------------------------------------------------------------------
def read_done(path: Path) -> list[dict]:
    """The runs already in ``runs.jsonl`` (a torn last line from a crash is dropped)."""
    if not path.exists():
        return []
    out = []
    lines = path.read_text(encoding="utf-8").splitlines()
    for n, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            out.append(json.loads(line))
        except json.JSONDecodeError:
            if n == len(lines):  # interrupted mid-write: that run is simply run again
                break
            raise ExperimentError(f"{path}:{n}: not a JSON run record") from None
    return out


def _key(rec: dict) -> tuple[str, str, str, int]:
    return (rec["world"], rec["platform"], rec["mode"], int(rec["run"]))


def missing(jobs: list[Job], done: list[dict], runs_path: Path) -> list[Job]:
    """The jobs not yet in ``done``; a record made differently is an error naming the difference."""
    have = {_key(r): r for r in done}
    todo = []
    for j in jobs:
        rec = have.get(j.key)
        if rec is None:
            todo.append(j)
            continue
        old = rec.get("fingerprint")
        where = f"{runs_path}: run {j.world} {j.mode} #{j.run}"
        if not old:
            raise ExperimentError(
                f"{where} has no fingerprint (an earlier zenstage made it); use a new --out"
            )
        for field, what in FINGERPRINT_WHAT.items():
            if old.get(field) != j.fingerprint.get(field):
                raise ExperimentError(
                    f"{where} was made with another {what}: {old.get(field)} there, "
                    f"{j.fingerprint.get(field)} now; use a new --out to keep both"
                )
    return todo


def append(fh, rec: dict) -> None:
    fh.write(json.dumps(rec, separators=(",", ":")) + "\n")
    fh.flush()
    os.fsync(fh.fileno())


def run_all(
    todo: list[Job], executor: Executor, runs_path: Path, progress=None, record: Path | None = None
) -> list[dict]:
    """Run ``todo``, appending each record to ``runs_path`` the moment it ends; ``record``: a
    folder for one Rerun recording per run (``WORLD-MODE-RUN.rrd``)."""
    new = []
    tasks = [dict(j.__dict__) for j in todo]
    if record is not None:
        record.mkdir(parents=True, exist_ok=True)
        for t in tasks:
            t["record"] = str(record / f"{t['world']}-{t['mode']}-{t['run']:02d}.rrd")
    with open(runs_path, "a", encoding="utf-8") as fh:
        for rec in executor.imap(run_job, tasks):
            append(fh, rec)
            new.append(rec)
            if progress is not None:
                progress(rec)
    return new


def check(args: argparse.Namespace) -> None:
    if args.runs < 1:
        raise ExperimentError(f"--runs must be >= 1, got {args.runs}")
    if args.limit is not None and not args.limit > 0:
        raise ExperimentError(f"--limit must be > 0 s, got {args.limit}")
    if args.workers is not None and args.workers < 1:
        raise ExperimentError(f"--workers must be >= 1, got {args.workers}")
    modes_of(args)
    p = params_mod.load(args.params)
    genome_mod.read(args.genome, p)


def main(args: argparse.Namespace) -> int:
    """The ``zenstage experiment`` entry (arguments from tools/cli.py)."""
    out = Path(args.out)
    args.genome = args.genome or str(GENOME)
    if getattr(args, "suite", None):
        try:
            args.worlds = suite.world_files(args.suite)
        except UserError as e:
            print(f"zenstage experiment: {e}", file=sys.stderr)
            return EXIT_USER_ERROR
    if args.platform is None:
        names = {Path(w).stem for w in args.worlds}
        args.platform = "epuck" if names and names <= set(PLATFORM_OF_WORLD) else "pioneer"
    try:
        check(args)
        jobs = jobs_for(args)
        out.mkdir(parents=True, exist_ok=True)
        runs_path = out / RUNS_FILE
        done = read_done(runs_path)
        todo = missing(jobs, done, runs_path)
        executor = make_executor(args.workers, args.scheduler) if todo else Executor()
    except (UserError, genome_mod.GenomeError, params_mod.ParamsError) as e:
        print(f"zenstage experiment: {e}", file=sys.stderr)
        return EXIT_USER_ERROR
    except OSError as e:
        print(f"zenstage experiment: {out}: {e.strerror or e}", file=sys.stderr)
        return EXIT_USER_ERROR
    if done:
        print(
            f"zenstage experiment: {len(jobs) - len(todo)} of {len(jobs)} runs already in "
            f"{runs_path}; running the other {len(todo)}",
            file=sys.stderr,
        )
    from tqdm import tqdm

    bar = tqdm(total=len(todo), unit="run", file=sys.stderr, dynamic_ncols=True, mininterval=0.5)

    def progress(rec: dict) -> None:
        bar.update(1)
        bar.set_postfix_str(
            f"{rec['world']} {rec['mode']} #{rec['run']}: {rec['outcome']} {rec['t']:.0f} s",
            refresh=False,
        )

    t0 = time.perf_counter()
    try:
        record = getattr(args, "record", None)
        run_all(todo, executor, runs_path, progress, Path(record) if record else None)
    except KeyboardInterrupt:
        executor.interrupt()
        bar.close()
        print(
            f"zenstage experiment: interrupted; {runs_path} keeps every finished run and the "
            "same command runs the rest",
            file=sys.stderr,
        )
        return EXIT_INTERRUPTED
    except Exception as e:  # a dead server or worker: one line, the finished runs are kept
        bar.close()
        print(f"zenstage experiment: a run failed: {e}", file=sys.stderr)
        return 1
    finally:
        executor.close()
    bar.close()
    wall = time.perf_counter() - t0
    records = read_done(runs_path)  # the report covers every run in OUT, this command's and others'
    files = {r["world"]: world_path(r["world_file"]) for r in records}
    on_suite = bool(getattr(args, "suite", None))
    written = (suite.write_report if on_suite else report.write_report)(records, files, out)
    written.append(analyze.write(records, out / DIAGNOSTICS_FILE))
    modes = modes_of(args)
    if on_suite:  # per family, pooled over its worlds, paired by pair seed
        summed = suite.summaries(records)
    else:
        summed = {n: stats.world_summary(records, n) for n in dict.fromkeys(j.world for j in jobs)}
    for name, s in summed.items():
        parts = [
            f"{m} t {s[m]['t']:.0f} s c {s[m]['c']:.1f} phi {s[m]['phi']:.0f} "
            f"G{s[m]['G']:.0f} B{s[m]['B']:.0f} F{s[m]['F']:.0f}"
            for m in modes
        ]
        others = [m for m in modes if m != stats.IDIOTYPIC] if stats.IDIOTYPIC in modes else []
        if others == [stats.RL]:
            parts.append(f"p(t) {s['p']['t']:.3g}")
        else:
            parts += [f"p(t) vs {m} {s['tests'][m]['p']['t']:.3g}" for m in others]
        print(f"experiment: {name}: " + " | ".join(parts))
    print(
        f"experiment: {len(todo)} runs in {wall:.1f} s on {executor.workers} workers; wrote "
        + ", ".join(str(p) for p in [runs_path, *written])
    )
    return 0
