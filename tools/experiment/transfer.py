"""``zenstage experiment``: the transfer paper's experiment (its sec. 4-5, Table 2, Fig. 3).

    zenstage experiment [--worlds s1 s2 s3] [--runs 30] [--genome genomes/epuck-evolved.txt]
                        [--out out/experiment] [--platform pioneer|epuck] [--seed N] [--limit S]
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

``--suite DIR`` runs a folder of generated worlds (``zenstage worldgen``; ``suite.py``)
instead: ``--runs`` pair seeds per family, spread over its worlds, every mode sharing each.

``OUT/runs.jsonl`` gets one line per run as it ends (flushed and fsynced); the same command
after an interruption runs only what is missing. Each record keeps the run's fingerprint: content
hashes of the world (with its includes and bitmaps), the genome and the parameters, and the
limit, mode, platform, seed and zenstage version. A record whose fingerprint differs from the
command's is refused, naming what differs (the same content by another path is the same run).

At the end ``report.py`` writes ``table2.md``/``.csv`` (ours beside the paper's),
``trails-<world>.png`` and ``boxplots.png``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

from ...client.stl import genome as genome_mod
from ...client.stl import params as params_mod
from ...client.stl.network import MODES
from ..common import EXIT_INTERRUPTED, EXIT_USER_ERROR, GENOME, UserError
from ..common import resolve_world as find_world
from ..jobs.executors import Executor, make_executor
from . import analyze, report, stats, suite
from .runs import Job, fingerprint, pair_seed, run_job, shown, world_path

RUNS_FILE = "runs.jsonl"
DIAGNOSTICS_FILE = "diagnostics.md"
PLATFORM_OF_WORLD = {"training": "epuck"}


class ExperimentError(UserError):
    """A bad option, genome, world or results file: one line for the user."""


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


def resolve_world(name: str) -> tuple[str, str]:
    """(short name, file as records keep it) for ``s1`` or a path to a world file."""
    try:
        f = Path(find_world(name))
    except UserError as e:
        raise ExperimentError(f"--worlds {e}") from None
    return f.stem, shown(f)


def modes_of(args: argparse.Namespace) -> tuple[str, ...]:
    """The modes to run: ``--modes`` in ``MODES``' order, without repeats (none given: all)."""
    chosen = getattr(args, "modes", None) or MODES
    unknown = [m for m in chosen if m not in MODES]
    if unknown:
        raise ExperimentError(
            f"--modes {unknown[0]!r} is not a mode; choose from {', '.join(MODES)}"
        )
    return tuple(m for m in MODES if m in chosen)


def _pair_jobs(
    args: argparse.Namespace, short: str, path: str, k: int, s: int, modes: tuple[str, ...]
) -> list[Job]:
    """One pair seed's jobs in ``short`` (file ``path``), one per mode, all on seed ``s``."""
    return [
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
            fingerprint(
                path,
                args.genome,
                args.params,
                limit=args.limit,
                mode=mode,
                platform=args.platform,
                seed=s,
            ),
        )  # fmt: skip
        for mode in modes
    ]


def jobs_for(args: argparse.Namespace) -> list[Job]:
    if getattr(args, "suite", None):  # --suite: per family, pair seeds spread over its worlds
        return suite_jobs(args)
    jobs = []
    modes = modes_of(args)
    for name in args.worlds:
        short, path = resolve_world(name)
        for k in range(args.runs):
            jobs += _pair_jobs(args, short, path, k, pair_seed(args.seed, short, k), modes)
    return jobs


def suite_jobs(args: argparse.Namespace) -> list[Job]:
    """The experiment's jobs for a suite: per family ``args.runs`` pair seeds over its worlds,
    each seed shared by every mode (``args.worlds`` holds the suite's files)."""
    modes = modes_of(args)
    files = dict(resolve_world(f) for f in args.worlds)
    jobs = []
    for fam, worlds in suite.families(list(files)).items():
        for k in range(args.runs):
            short = worlds[k % len(worlds)]
            jobs += _pair_jobs(args, short, files[short], k, pair_seed(args.seed, fam, k), modes)
    return jobs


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


def check_worlds(files: list[str], platform: str) -> None:
    """Load each world here, before any worker starts, so a bad one is one line now: it must
    load and have a robot r0 with the devices ``platform`` drives."""
    from ...client.stl.run import PLATFORMS
    from ...server.service.devices import DeviceServer
    from ...server.sim import world as world_mod
    from ...server.sim.worldfile import WorldFileError

    for f in dict.fromkeys(files):
        try:
            w = world_mod.load(world_path(f), 0)
        except WorldFileError as e:
            raise ExperimentError(str(e)) from None
        names = [m.name for m in w.positions]
        if "r0" not in names:
            raise ExperimentError(
                f"--worlds {f}: no robot named r0, which the runs drive "
                f"(has: {', '.join(names) or 'none'})"
            )
        have = {d.address for d in DeviceServer(w, "check").by_robot["r0"]}
        lacking = [d for d in PLATFORMS[platform].needs if d not in have]
        if lacking:
            raise ExperimentError(
                f"--worlds {f}: r0 has no {', '.join(lacking)}, which --platform {platform} needs"
            )


def main(args: argparse.Namespace) -> int:
    """The ``zenstage experiment`` entry (options from commands.py)."""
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
        check_worlds([j.world_file for j in todo], args.platform)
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
