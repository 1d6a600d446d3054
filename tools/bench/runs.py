"""``zenstage bench evolve`` and ``bench experiment``: the two long jobs, timed whole.

evolve: evaluations per second on one process (the baseline) and on every core, then the wall
time of the full default evolution (``zenstage evolve`` with its defaults, seed 1) against the
target of 5 minutes and the ~25 minutes the paper's ref. [17] reports for Webots.

experiment: the wall time of the full default experiment (S1-S3, 30 runs a mode) against the
5-minute target (issue 13), with the simulated time it covered (sim s per wall s, all
workers together).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import tempfile
import time
from pathlib import Path

import numpy as np

from ...client.ltl import evolve
from ...client.ltl.evaluation import evaluate, make_task
from ...client.ltl.ga import random_robot
from ...client.ltl.population import Settings
from ...client.stl import params as params_mod
from ..common import resolve_world
from ..jobs import executors

EVOLVE_TARGET_S = 300.0
PAPER_WEBOTS_S = 25 * 60.0  # the paper's ref. [17]: about 25 minutes in Webots
EXPERIMENT_TARGET_S = 300.0  # issue 13: the default experiment (180 runs, 2 workers) in 5 minutes
#: Robots timed for the evaluations-per-second figures (chosen: a few of each worker count).
SAMPLE_ROBOTS = 8


def _sample_tasks(n: int) -> list[dict]:
    p = params_mod.defaults()
    rng = np.random.default_rng(12345)
    worlds = tuple(resolve_world(w) for w in evolve.DEFAULT_WORLDS)
    return [make_task([0, k], worlds, None, k, random_robot(rng, p)) for k in range(n)]


def _rate(executor: executors.Executor, tasks: list[dict]) -> float:
    t0 = time.perf_counter()
    n = sum(1 for _ in executor.imap(evaluate, tasks))
    return n / (time.perf_counter() - t0)


def bench_evolve(steps: int = 0) -> dict:
    """Evaluations/s on 1 and all cores, then the full default evolution's wall time."""
    tasks = _sample_tasks(steps or SAMPLE_ROBOTS)
    one = _rate(executors.Executor(), tasks)
    cores = executors.cpu_count()
    ex = executors.make_executor(cores, None)
    try:
        _rate(ex, tasks[: ex.workers])  # start the workers (spawn, imports, world load)
        many = _rate(ex, tasks)
    finally:
        ex.close()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "epuck-evolved.txt"
        worlds = tuple(resolve_world(w) for w in evolve.DEFAULT_WORLDS)
        s = Settings(worlds, 5, 10, 0.05, 1, None)
        ex = executors.make_executor(None, None)
        t0 = time.perf_counter()
        try:
            res = evolve.evolve(s, out, ex)
        finally:
            ex.close()
        wall = time.perf_counter() - t0
    goals = [q.history[-1]["goals"] for q in res.populations]
    return {
        "evals_per_s_1_worker": round(one, 3),
        f"evals_per_s_{cores}_workers": round(many, 3),
        "parallel_speedup": round(many / one, 2),
        "full_evolution_wall_s": round(wall, 1),
        "full_evolution_evaluations": res.evaluations,
        "full_evolution_evals_per_s": round(res.evaluations / wall, 3),
        "generations": [q.generation + 1 for q in res.populations],
        "last_generation_goals": goals,
        "target_s": EVOLVE_TARGET_S,
        "target_met": wall <= EVOLVE_TARGET_S,
        "vs_paper_webots": round(PAPER_WEBOTS_S / wall, 2),
    }


def bench_experiment(steps: int = 0) -> dict:
    """The paper's experiment (S1-S3, 30 idiotypic and 30 rl runs) into a scratch directory."""
    from ..experiment import transfer as experiment

    with tempfile.TemporaryDirectory() as tmp:
        args = argparse.Namespace(
            worlds=["s1", "s2", "s3"],
            runs=steps or 30,
            genome=str(experiment.GENOME),
            out=tmp,
            platform="pioneer",
            seed=0,
            limit=None,
            params=None,
            modes=["idiotypic", "rl"],  # the paper's two (the baselines double the time)
            workers=None,
            scheduler=None,
        )
        t0 = time.perf_counter()
        with contextlib.redirect_stdout(io.StringIO()):  # keep --json's output one object
            code = experiment.main(args)
        wall = time.perf_counter() - t0
        recs = experiment.read_done(Path(tmp) / experiment.RUNS_FILE)
    sim = sum(r["t"] for r in recs)
    return {
        "exit_code": code,
        "runs": len(recs),
        "wall_s": round(wall, 1),
        "mean_run_wall_s": round(sum(r["wall_s"] for r in recs) / max(len(recs), 1), 2),
        "sim_s_per_wall_s": round(sim / wall, 1),
        "target_s": EXPERIMENT_TARGET_S,
        "target_met": wall <= EXPERIMENT_TARGET_S,
    }
