"""The LTL phase: the GA's operators, a small real evolution, its repeatability and resume."""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import signal
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import ROOT, WORLDS, ZENSTAGE, run_cli
from zenstage.client.ltl import checkpoint, evaluation, evolve, ga, population
from zenstage.client.ltl.route import Route
from zenstage.client.stl import genome as genome_mod
from zenstage.client.stl import params as params_mod
from zenstage.client.stl.genome import Behaviour
from zenstage.server.sim import world as world_mod
from zenstage.tools import common
from zenstage.tools import evolve as evolve_cmd

TRAINING = str(WORLDS / "training.world")
OPEN = str(WORLDS / "training-open.world")
#: A short evaluation limit keeps the small evolutions of these tests to seconds.
SHORT = "[ltl]\ntime_limit_s = 40.0\nmax_generations = 3\n"
#: One world keeps the small evolutions short (the three-world default has a test of its own).
SMALL = ["--world", TRAINING, "--populations", "2", "--size", "4", "--mutation", "0.05"]
SMALL += ["--seed", "3"]


@pytest.fixture
def short_params(tmp_path: Path) -> str:
    p = tmp_path / "short.toml"
    p.write_text(SHORT)
    return str(p)


@pytest.fixture(scope="module")
def evolved(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, subprocess.CompletedProcess]:
    """The small evolution on one worker, run once for the tests that compare with it (the
    parameters' file is fingerprinted by content, so each test's own copy is the same run)."""
    d = tmp_path_factory.mktemp("evolved")
    (d / "short.toml").write_text(SHORT)
    out = d / "one.txt"
    r = _evolve(out, str(d / "short.toml"), "--workers", "1")
    assert r.returncode == 0, r.stderr
    return out, r


def _b(antigen: int, T: int, S: int, score: float = 50.0, **kw) -> Behaviour:
    vals = {"F": 10, "A": 20, "D": 1, "Rf": 30, "Ra": 40, **kw}
    return Behaviour(antigen=antigen, T=T, S=S, score=score, **vals)


# -- operators -------------------------------------------------------------------------------
def test_crossover_averages_when_types_agree_and_copies_otherwise():
    a = ga.Robot([_b(0, 2, 100, 40.0, F=10), _b(1, 3, 200)])
    b = ga.Robot([_b(0, 2, 301, 61.0, F=21, D=2), _b(1, 4, 900)])
    for seed in range(20):
        child = ga.crossover(a, b, np.random.default_rng(seed))
        # same T: S (100 + 301) / 2 = 200.5 -> 201, F (10 + 21) / 2 -> 16, score 50.5
        assert (child[0].T, child[0].S, child[0].F, child[0].score) == (2, 201, 16, 50.5)
        assert child[0].D in (1, 2)
        # different T: one parent's behaviour whole
        assert child[1] in (a.behaviours[1], b.behaviours[1])


def test_mutation_rate_zero_keeps_and_rate_one_redraws_within_limits():
    p = params_mod.defaults()
    lim = genome_mod.limits(p)
    rng = np.random.default_rng(0)
    rows = [genome_mod.random_behaviour(j, rng, p) for j in range(8)]
    assert ga.mutate(rows, 0.0, rng, lim) == rows
    changed = ga.mutate(rows, 1.0, rng, lim)
    assert [b.antigen for b in changed] == list(range(8))
    assert [b.score for b in changed] == [b.score for b in rows]
    for b in changed:
        for g in ga.GENES:
            lo, hi = lim[g]
            assert lo <= getattr(b, g) <= hi
    assert changed != rows


def test_roulette_follows_mu_and_never_draws_the_excluded_parent():
    rng = np.random.default_rng(1)
    mu = np.array([0.7, 0.2, 0.1])
    draws = [ga.roulette(mu, rng) for _ in range(4000)]
    assert abs(draws.count(0) / 4000 - 0.7) < 0.03
    assert all(ga.roulette(mu, rng, exclude=0) != 0 for _ in range(500))


def test_next_generation_keeps_the_elite_and_the_population_size():
    p = params_mod.defaults()
    rng = np.random.default_rng(2)
    robots = []
    for k in range(6):
        r = ga.random_robot(rng, p)
        r.task_time, r.collisions, r.status = 100.0 + 50 * k, k, "goal"
        robots.append(r)
    nxt = ga.next_generation(robots, p, 0.05, rng)
    assert len(nxt) == 6
    # the fittest (least t + rho c) passes unchanged, due to run again (its figures averaged)
    assert nxt[0].behaviours == robots[0].behaviours and nxt[0].task_time == 100.0
    assert nxt[0].due and not nxt[0].evaluated and robots[0].evaluated
    assert all(not r.evaluated for r in nxt[1:])


def _result(*goals: bool) -> dict:
    """An evaluation's result in the three default worlds: goal or time-out in each."""
    names = ("training.world", "training-mirror.world", "training-open.world")
    runs = [
        {"world": w, "status": "goal" if g else "timeout"}
        for w, g in zip(names, goals, strict=True)
    ]
    return {
        "behaviours": [], "task_time": 100.0, "collisions": 0, "progress": 1.0,
        "selection": 100.0, "replacements": 0, "runs": runs,
        "status": "goal" if all(goals) else "timeout",
    }  # fmt: skip


def _ltl(**kw) -> params_mod.Params:
    p = params_mod.defaults()
    return dataclasses.replace(p, ltl=dataclasses.replace(p.ltl, **kw))


def test_a_record_certifies_a_set_by_its_failures_in_each_world():
    # [ltl] converge_failures: a robot's evaluations count while it has failed in no world
    # more often than that; -1 is the first rule, its run of goals in every world in a row
    p = _ltl(converge_runs=5, converge_failures=2)
    r = ga.Robot([])
    for goals in [(1, 1, 0), (1, 1, 1), (1, 1, 0), (1, 0, 1)]:
        r.absorb(_result(*goals))
    assert r.fails == {"training.world": 0, "training-mirror.world": 1, "training-open.world": 2}
    assert r.certified(p.ltl) == 4 and r.streak == 0
    assert r.certified(_ltl(converge_failures=-1).ltl) == 0  # its streak
    r.absorb(_result(1, 1, 1))
    assert r.certified(p.ltl) == 5 and r.certified(_ltl(converge_failures=-1).ltl) == 1
    r.absorb(_result(1, 1, 0))  # a third failure in the open room: no longer a candidate
    assert r.certified(p.ltl) == 0
    assert ga.Robot.from_json(r.to_json()).fails == r.fails
    old = r.to_json()
    del old["fails"]  # a checkpoint from before per-world failures
    assert ga.Robot.from_json(old).fails == {}


def _population(records: list[list[tuple]], p) -> population.Population:
    rng = np.random.default_rng(5)
    robots = []
    for rec in records:
        r = ga.random_robot(rng, p)
        for goals in rec:
            r.absorb(_result(*goals))
        robots.append(r)
    return population.Population(0, rng, robots)


@pytest.mark.parametrize(
    ("failures", "runs", "records", "done"),
    [
        (2, 5, [[(1, 1, 1)] * 3 + [(1, 1, 0)] * 2, [(1, 1, 1)]], True),
        (2, 5, [[(1, 1, 1)] * 2 + [(1, 1, 0)] * 3, [(1, 1, 1)]], False),  # 3 open-room failures
        (2, 5, [[(1, 1, 1)] * 4, [(1, 1, 1)]], False),  # 4 evaluations of 5
        (-1, 3, [[(1, 1, 0)] + [(1, 1, 1)] * 3, [(1, 1, 0)]], True),  # the first rule: 3 in a row
        (-1, 3, [[(1, 1, 1)] * 2 + [(1, 1, 0)] + [(1, 1, 1)] * 2], False),
    ],
)
def test_a_population_converges_on_a_certifying_record(failures, runs, records, done):
    p = _ltl(converge_runs=runs, converge_failures=failures)
    s = population.Settings(("a", "b", "c"), 1, len(records), 0.05, 1, None)
    q = _population(records, p)
    population.close_generation(q, s, p)
    assert q.done is done
    assert q.history[-1]["best_record"] == max(r.certified(p.ltl) for r in q.robots)


def test_the_champion_with_the_longest_record_survives_a_fitter_newcomer():
    # a newcomer's one lucky run (goal everywhere, fast) must not end the record of a robot
    # four evaluations along with two open-room failures (its mean is worse)
    p = _ltl(converge_runs=5, converge_failures=2, elite=1)
    q = _population([[(1, 1, 1), (1, 1, 0), (1, 1, 1), (1, 1, 0)], [(1, 1, 1)], [(1, 0, 0)]], p)
    champion, newcomer = q.robots[0], q.robots[1]
    champion.task_time, newcomer.task_time = 400.0, 50.0
    champion.selection, newcomer.selection = 400.0, 50.0
    nxt = ga.next_generation(q.robots, p, 0.05, np.random.default_rng(1))
    kept = [r.behaviours for r in nxt if r.due]
    assert kept == [newcomer.behaviours, champion.behaviours]
    assert q.chosen(p.ltl) is champion


def _kept(q: population.Population, p, times: tuple[float, ...]) -> list:
    """The behaviours next_generation carries over when q's robots have these mean times."""
    for r, t in zip(q.robots, times, strict=True):
        r.task_time = r.selection = t
    nxt = ga.next_generation(q.robots, p, 0.05, np.random.default_rng(1))
    return [r.behaviours for r in nxt if r.due]


def test_a_record_that_failed_one_world_twice_yields_to_a_newcomer_at_every_goal():
    # within the bound, but no goal in every world yet: less likely to be certified than a
    # robot that reached the goal everywhere once (Robot.rank)
    p = _ltl(converge_runs=5, converge_failures=2, elite=1)
    q = _population([[(1, 1, 0), (1, 1, 0)], [(1, 1, 1)], [(0, 0, 0)]], p)
    old, newcomer = q.robots[0], q.robots[1]
    assert _kept(q, p, (100.0, 120.0, 50.0)) == [q.robots[2].behaviours, newcomer.behaviours]
    assert q.chosen(p.ltl) is newcomer and old.certified(p.ltl) == 2


def test_a_record_with_a_goal_everywhere_and_a_failure_outranks_a_newcomer():
    # the same goals in every world, more evaluations: the newcomer's one goal may be luck
    p = _ltl(converge_runs=5, converge_failures=2, elite=1)
    q = _population([[(1, 1, 1), (1, 1, 0)], [(1, 1, 1)], [(0, 0, 0)]], p)
    old, newcomer = q.robots[0], q.robots[1]
    assert _kept(q, p, (500.0, 60.0, 900.0)) == [newcomer.behaviours, old.behaviours]
    assert q.chosen(p.ltl) is old


def test_an_elite_keeps_the_mean_of_its_evaluations():
    r = ga.Robot([])
    row = ga.behaviour_row(_b(0, 2, 100))
    res = {"behaviours": [row], "replacements": 1}
    r.absorb(
        {
            **res,
            "task_time": 100.0,
            "collisions": 2,
            "status": "goal",
            "progress": 1.0,
            "selection": 100.0,
        }
    )
    assert (r.task_time, r.status, r.evaluations) == (100.0, "goal", 1)
    r.due = True
    r.absorb(
        {
            **res,
            "task_time": 450.0,
            "collisions": 0,
            "status": "timeout",
            "progress": 0.5,
            "selection": 675.0,
        }
    )
    assert r.evaluations == 2 and not r.due and r.status == "timeout"
    assert (r.task_time, r.collisions, r.selection) == (275.0, 1.0, 387.5)
    assert r.cost(1.0) == pytest.approx(388.5) and r.replacements == 2


def test_a_time_out_scores_the_limit_plus_the_route_it_did_not_cover():
    r = ga.Robot([], task_time=600.0, collisions=2, status="timeout", progress=0.75)
    w = params_mod.defaults().ltl.timeout_weight
    assert r.selection_time() == pytest.approx(600.0 * math.exp(w * 0.25))
    assert r.cost(1.0) == pytest.approx(600.0 * math.exp(w * 0.25) + 2.0)
    done = ga.Robot([], task_time=599.0, collisions=0, status="goal", progress=1.0)
    assert done.cost(1.0) < ga.Robot([], 600.0, 0, "timeout", progress=0.99).cost(1.0)


def test_route_progress_of_a_start_at_the_goal_edge_is_zero_not_a_crash():
    assert evaluation.route_progress(2.0, 0.5) == 0.75
    assert evaluation.route_progress(2.0, 3.0) == 0.0  # never nearer than at the start
    assert evaluation.route_progress(0.0, 0.0) == 0.0  # re-placed next to the goal zone


def test_route_measures_the_way_through_the_doors_not_the_straight_line():
    w = world_mod.load(TRAINING, 0)
    route = Route(w)
    start = route.remaining(0.20, 0.22)
    # R1 to the finish: east through d1, d2, north through d3, west through d4 and d5: the
    # straight line is 0.55 m, the way round the U is several metres
    assert 2.0 < start < 3.5
    assert route.remaining(0.19, 0.75) == 0.0  # inside the finish zone
    assert route.remaining(1.25, 0.75) < route.remaining(1.25, 0.30) < start


def test_evaluation_is_a_pure_function_of_its_task(short_params):
    p = params_mod.load(short_params)
    rng = np.random.default_rng(4)
    robot = ga.random_robot(rng, p)
    task = {
        "key": [0, 0],
        "worlds": [TRAINING],
        "params": short_params,
        "seed": 17,
        "behaviours": [ga.behaviour_row(b) for b in robot.behaviours],
    }
    a, b = evaluation.evaluate(dict(task)), evaluation.evaluate(dict(task))
    assert a == b
    assert a["status"] == "timeout" and a["task_time"] == 40.0  # a time-out scores the limit
    assert 0.0 <= a["progress"] < 1.0
    assert len(a["behaviours"]) == 8


def test_an_elite_rerun_replaces_no_behaviour(short_params):
    # a first run may replace failing behaviours (the RL-assisted part); an elite's re-run runs
    # its set as it is, so the goals that certify it certify the set the file will store
    p = params_mod.load(short_params)
    assert p.ltl.elite_replaces is False
    robot = next(
        r
        for r in (ga.random_robot(np.random.default_rng(k), p) for k in range(50))
        if evaluation.evaluate(evaluation.make_task([0, 0], (TRAINING,), short_params, 17, r))[
            "replacements"
        ]
    )
    first = evaluation.evaluate(evaluation.make_task([0, 0], (TRAINING,), short_params, 17, robot))
    assert first["replacements"] > 0
    frozen = evaluation.make_task([0, 0], (TRAINING,), short_params, 17, robot, replace=False)
    rerun = evaluation.evaluate(frozen)
    assert rerun["replacements"] == 0
    kept = [ga.row_behaviour(r) for r in rerun["behaviours"]]
    strip = lambda bs: [dataclasses.replace(b, score=0.0) for b in bs]  # noqa: E731
    assert strip(kept) == strip(robot.behaviours)  # only the scores moved
    # the evolution asks for it: a robot's first evaluation replaces, an elite's does not
    s = population.Settings((TRAINING,), 1, 2, 0.05, 3, short_params)
    pops = population.initial_populations(s, p)
    pops[0].robots[1].evaluations = 1  # an elite carried over, due again
    tasks = evolve._tasks(s, pops, p)
    assert [t["replace"] for t in tasks] == [True, False]
    # with --vary unseen no run replaces: the GA alone searches "target unseen"
    searched = dataclasses.replace(s, start=str(ROOMS), vary="unseen")
    pops = population.initial_populations(searched, p)
    assert not any(t["replace"] for t in evolve._tasks(searched, pops, p))


# -- the command -----------------------------------------------------------------------------
def _evolve(out: Path, params: str, *extra: str, timeout: float = 240):
    return run_cli("evolve", *SMALL, "--params", params, "--out", str(out), *extra, timeout=timeout)


@pytest.mark.slow
def test_small_evolution_writes_a_genome_and_is_repeatable_from_its_seed(
    tmp_path, short_params, evolved
):
    one, r1 = evolved
    two = tmp_path / "two.txt"
    r2 = _evolve(two, short_params, "--workers", "2")
    assert r2.returncode == 0, r2.stderr
    text = one.read_text()
    # same seed, different worker count: the same behaviours, scores and headers
    body = [ln for ln in text.splitlines() if not ln.startswith("# command")]
    assert body == [ln for ln in two.read_text().splitlines() if not ln.startswith("# command")]
    g = genome_mod.read(one)
    assert g.n == 2 and all(len(s.behaviours) == 8 for s in g.sets)
    assert "# command: zenstage evolve --world" in text and "--seed 3" in text
    assert "# zenstage 0.1.0" in text
    assert one.with_suffix(".png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not one.with_name("one.txt.checkpoint").exists()
    assert "evolve: population 0: best t" in r1.stdout


@pytest.mark.slow
def test_interrupted_evolution_resumes_to_the_same_file(tmp_path, short_params, evolved):
    whole = evolved[0]
    cut = tmp_path / "cut.txt"
    ckpt = tmp_path / "cut.txt.checkpoint"
    cmd = [*ZENSTAGE, "evolve", *SMALL, "--params", short_params, "--out", str(cut)]
    proc = subprocess.Popen(
        [*cmd, "--workers", "1"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    deadline = time.monotonic() + 120
    while not ckpt.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    assert ckpt.exists(), "no checkpoint after the first generation"
    os.kill(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == common.EXIT_INTERRUPTED, err
    assert "interrupted; the same command resumes" in err and "Traceback" not in err
    assert not cut.exists() and ckpt.exists()
    r = subprocess.run([*cmd, "--workers", "2"], capture_output=True, text=True, timeout=240)
    assert r.returncode == 0, r.stderr
    assert "resuming from" in r.stderr
    strip = lambda p: [ln for ln in p.read_text().splitlines() if not ln.startswith("# command")]  # noqa: E731
    assert strip(cut) == strip(whole)


@pytest.mark.slow
def test_a_finished_evolution_is_done_unless_forced(tmp_path, short_params, evolved):
    out = tmp_path / "g.txt"
    out.write_text(evolved[0].read_text())
    first = out.read_text()
    assert "# fingerprint: {" in first
    again = _evolve(out, short_params, "--workers", "1", timeout=60)
    assert again.returncode == 0 and again.stderr.count("\n") == 1, again.stderr
    assert f"{out} is done" in again.stderr and "--force" in again.stderr
    assert out.read_text() == first and not (tmp_path / "g.txt.checkpoint").exists()
    # another seed into the same file: refused, naming the difference
    other = run_cli("evolve", *SMALL[:-2], "--seed", "4", "--params", short_params, "--out",
                    str(out), timeout=60)  # fmt: skip
    assert other.returncode == 2 and other.stderr.count("\n") == 1, other.stderr
    assert "holds another evolution (seed 3 (now 4))" in other.stderr
    # a file that is not an evolution's is not overwritten either
    foreign = tmp_path / "notes.txt"
    foreign.write_text("my notes\n")
    r = _evolve(foreign, short_params, timeout=60)
    assert r.returncode == 2 and "is not a finished zenstage evolution" in r.stderr
    assert foreign.read_text() == "my notes\n"
    # --force evolves again, to the same result
    forced = _evolve(out, short_params, "--workers", "1", "--force")
    assert forced.returncode == 0 and "evolve: population 0" in forced.stdout
    strip = lambda t: [ln for ln in t.splitlines() if not ln.startswith("# command")]  # noqa: E731
    assert strip(out.read_text()) == strip(first)  # the command line names another --params


def _evaluations_shown(bar: str) -> bool:
    """Whether tqdm's bar text (``... | N/TOTAL [...``, redrawn after each ``\\r``, which a
    text stream reads as a new line) has shown an evaluation done."""
    counts = [
        seg.split("|")[2].split("/")[0].strip() for seg in bar.splitlines() if seg.count("|") >= 2
    ]
    return any(c.isdigit() and int(c) > 0 for c in counts)


@pytest.mark.slow
def test_ctrl_c_before_the_first_generation_is_one_line(tmp_path, short_params):
    out = tmp_path / "g.txt"
    # a first generation of 24 evaluations (--size 12, a second or more each): once the bar shows
    # one done, the evolution is running (past start-up and the bar's) and its first
    # checkpoint is many evaluations away, however loaded the machine
    cmd = [*ZENSTAGE, "evolve", *SMALL[2:], "--size", "12", "--params", short_params]  # 3 worlds
    cmd += ["--out", str(out)]
    proc = subprocess.Popen(
        [*cmd, "--workers", "2"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True
    )
    watchdog = threading.Timer(300, proc.kill)
    watchdog.start()
    seen = ""
    while not _evaluations_shown(seen) and proc.poll() is None:
        seen += proc.stderr.read(1)
    assert not (tmp_path / "g.txt.checkpoint").exists()
    os.kill(proc.pid, signal.SIGINT)
    # the rest through the same text stream: what it has buffered past ``seen`` is not lost
    err = seen + proc.stderr.read()
    watchdog.cancel()
    proc.wait(timeout=30)
    assert proc.returncode == common.EXIT_INTERRUPTED, err
    assert "Traceback" not in err
    line = err.strip().splitlines()[-1]
    assert line == (
        "zenstage evolve: interrupted before the first checkpoint; the same command starts again"
    )
    assert not out.exists()


@pytest.mark.slow
def test_a_checkpoint_of_another_evolution_is_refused_in_one_line(tmp_path, short_params):
    out = tmp_path / "g.txt"
    ckpt = tmp_path / "g.txt.checkpoint"
    world = common.resolve_world("worlds/training.world")
    s = population.Settings((world,), 2, 4, 0.05, 99, short_params)
    checkpoint.save_checkpoint(
        ckpt, s, population.initial_populations(s, params_mod.load(short_params))
    )
    r = _evolve(out, short_params)
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and "checkpoint of another evolution" in r.stderr
    assert "seed 99 (now 3)" in r.stderr


@pytest.mark.slow
@pytest.mark.parametrize(
    "args, message",
    [
        (["--world", "nowhere.world"], "nowhere.world: no such world file"),
        (["--size", "1"], "--size must be >= 2"),
        (["--mutation", "1.5"], "--mutation must be a probability"),
        (["--workers", "0"], "--workers must be >= 1"),
    ],
)
def test_bad_options_are_one_line(tmp_path, args, message):
    r = run_cli("evolve", "--out", str(tmp_path / "x.txt"), *args, timeout=60)
    assert r.returncode == 2
    assert message in r.stderr and "Traceback" not in r.stderr


@pytest.mark.slow
def test_a_malformed_world_is_one_line_naming_the_file(tmp_path, write_world):
    bad = write_world('include "missing.inc"\n', "bad.world")
    r = run_cli("evolve", "--world", bad, "--out", str(tmp_path / "x.txt"), timeout=60)
    assert r.returncode == 2 and "bad.world:1" in r.stderr and "Traceback" not in r.stderr


@pytest.mark.slow
def test_dask_cluster_gives_the_same_genome(tmp_path, short_params, evolved):
    distributed = pytest.importorskip("distributed")
    local = evolved[0]
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as cluster:
        out = tmp_path / "dask.txt"
        r = _evolve(out, short_params, "--scheduler", cluster.scheduler_address)
        assert r.returncode == 0, r.stderr
        assert "on 2 workers" in r.stdout
    strip = lambda p: [ln for ln in p.read_text().splitlines() if not ln.startswith("# command")]  # noqa: E731
    assert strip(out) == strip(local)


@pytest.mark.slow
def test_unreachable_scheduler_is_one_line(tmp_path, short_params):
    pytest.importorskip("distributed")
    r = _evolve(tmp_path / "x.txt", short_params, "--scheduler", "tcp://127.0.0.1:9", timeout=90)
    assert r.returncode == 2 and "cannot reach the scheduler" in r.stderr


# -- --start: populations grown from an evolved genome --------------------------------------
ROOMS = ROOT / "genomes" / "epuck-rooms.txt"


def test_a_started_population_holds_its_set_and_variants_with_a_new_search():
    p = params_mod.defaults()
    s = population.Settings((TRAINING,), 3, 10, 0.05, 4, None, str(ROOMS))
    sets = genome_mod.read(ROOMS, p).sets
    pops = population.initial_populations(s, p)
    robots = [q.robots for q in pops]
    assert robots == [q.robots for q in population.initial_populations(s, p)]  # from the seed alone
    for q in pops:
        own = list(sets[q.index].behaviours)
        assert q.robots[0].behaviours == own and len(q.robots) == 10
        for r in q.robots[1:]:
            # the "target unseen" behaviour drawn anew; the rest mutated at 5% per attribute
            assert r.behaviours[0] != own[0] and r.behaviours[0].antigen == 0
            assert r.behaviours[0].score == p.ltl.initial_score
        shared = [sum(a == b for a, b in zip(r.behaviours, own, strict=True)) for r in q.robots]
        assert np.mean(shared[1:]) >= 4  # of 7: each kept with probability 0.95^7 = 0.7
    exact = population.initial_populations(dataclasses.replace(s, mutation=0.0), p)
    assert all(r.behaviours[1:] == list(sets[0].behaviours[1:]) for r in exact[0].robots)
    random_start = population.initial_populations(dataclasses.replace(s, start=None), p)
    assert random_start[0].robots[0].behaviours != pops[0].robots[0].behaviours


def test_vary_unseen_keeps_the_start_sets_other_seven_in_every_generation():
    p = params_mod.defaults()
    s = population.Settings((TRAINING,), 2, 8, 1.0, 4, None, str(ROOMS), "unseen")
    sets = genome_mod.read(ROOMS, p).sets
    for q in population.initial_populations(s, p):
        own = list(sets[q.index].behaviours)
        assert all(r.behaviours[1:] == own[1:] for r in q.robots)  # mutation 1.0: still kept
        assert len({r.behaviours[0] for r in q.robots}) == 8
        for k, r in enumerate(q.robots):  # as if evaluated, so a generation can be bred
            r.task_time, r.collisions, r.status, r.evaluations = 100.0 + k, 0, "timeout", 1
        children = ga.next_generation(q.robots, p, 1.0, q.rng, s.varied)
        assert all(c.behaviours[1:] == own[1:] for c in children)
        assert sum(c.behaviours[0] not in {r.behaviours[0] for r in q.robots} for c in children) > 4
    # without it every behaviour mutates (the rate 1.0 redraws all)
    every = population.initial_populations(dataclasses.replace(s, vary="all"), p)
    assert all(r.behaviours[1:] != list(sets[0].behaviours[1:]) for r in every[0].robots[1:])


def test_a_checkpoint_from_before_start_resumes(tmp_path):
    p = params_mod.defaults()
    s = population.Settings((TRAINING,), 2, 4, 0.05, 9, None)
    ckpt = tmp_path / "g.txt.checkpoint"
    checkpoint.save_checkpoint(ckpt, s, population.initial_populations(s, p))
    data = json.loads(ckpt.read_text())
    del data["settings"]["start"]  # as written before --start and --vary existed
    del data["settings"]["vary"]
    ckpt.write_text(json.dumps(data))
    loaded = checkpoint.load_checkpoint(ckpt, s)
    assert [q.robots for q in loaded] == [q.robots for q in population.initial_populations(s, p)]
    with pytest.raises(common.UserError, match="start None"):
        checkpoint.load_checkpoint(ckpt, dataclasses.replace(s, start=str(ROOMS)))


@pytest.mark.slow
def test_start_is_in_the_header_and_a_bad_start_is_one_line(tmp_path, short_params):
    out = tmp_path / "g.txt"
    r = _evolve(out, short_params, "--workers", "1", "--start", str(ROOMS))
    assert r.returncode == 0, r.stderr
    text = out.read_text()
    assert f"--start {ROOMS}" in text and '"start": "' in text
    # the same evolution is done; from random robots it is another one
    again = _evolve(out, short_params, "--start", str(ROOMS))
    assert again.returncode == 0 and "is done" in again.stderr
    other = _evolve(out, short_params)
    assert other.returncode == 2 and "holds another evolution" in other.stderr
    bad = tmp_path / "bad.txt"
    bad.write_text("set 0 1.0 0\n0 9 1 1 1 1 1 1 50\n")
    for start, message in [
        (str(tmp_path / "none.txt"), "none.txt: no such file"),
        (str(bad), "bad.txt:2"),
        (str(out), "is --out"),
    ]:
        r = _evolve(out, short_params, "--start", start, "--force")
        assert r.returncode == 2 and message in r.stderr, r.stderr
        assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr
    r = _evolve(out, short_params, "--vary", "unseen", "--force")
    assert r.returncode == 2 and "--vary unseen needs --start" in r.stderr, r.stderr


# -- the shipped genome ----------------------------------------------------------------------
SHIPPED = ROOT / "genomes" / "epuck-evolved.txt"


def test_shipped_genome_records_its_command_and_version():
    text = SHIPPED.read_text()
    assert (
        "# command: zenstage evolve --world worlds/training.world worlds/training-mirror.world "
        "worlds/training-open.world --populations 5 --size 20" in text
    )
    assert "--group 3,4=worlds/training-open.world" in text and "# specialists: " in text
    assert "# fingerprint: {" in text
    assert "--mutation 0.05 --seed" in text
    assert "# zenstage " in text
    g = genome_mod.read(SHIPPED)
    assert g.n == 5
    assert (ROOT / "genomes" / "epuck-evolved.png").stat().st_size > 10_000


def test_network_replace_updates_p_and_the_idiotope_links():
    from zenstage.client.stl.network import Network

    p = params_mod.defaults()
    g = genome_mod.random_genome(np.random.default_rng(8), 3, p)
    net = Network(g, p)
    new = _b(4, 3, 700, score=90.0)
    net.replace(1, 4, new)
    assert net.behaviours[1][4] == new and net.scores[1][4] == 90.0
    assert net.P[1][4] == pytest.approx(90.0 * net.mu[1])
    fresh = [[sum(row[k] for k in cols) for row in net.P] for cols in net.idiotope_columns]
    assert np.allclose(net.link, fresh)
    with pytest.raises(ValueError):
        net.replace(0, 2, new)  # a behaviour for antigen 4 cannot match antigen 2


def _training_runs(genome: Path, seeds: range, mode: str = "idiotypic") -> list:
    from zenstage.client.stl import run as stl_run
    from zenstage.proxies import PlayerClient
    from zenstage.server.service.inprocess import InProcessTransport

    w = world_mod.load(TRAINING, 0)
    outs = []
    for seed in seeds:
        w.reset(seed)
        client = PlayerClient(transport=InProcessTransport(w), robot="r0")
        try:
            outs.append(stl_run.run(genome, "epuck", mode, client=client, seed=seed))
        finally:
            client.close()
    return outs


@pytest.mark.slow
def test_shipped_genome_finishes_the_training_world_in_most_idiotypic_runs():
    # under the frozen constants (target_unfound -8, calibrated on the Pioneer) the e-puck's
    # room chain is no longer 20/20: 15/20 at seeds 1-20 when measured (README, "The
    # transfer experiment": the cost wears out the room sets); RL only reaches far fewer
    outs = _training_runs(SHIPPED, range(1, 21))
    goals = [o for o in outs if o.status == "goal"]
    times = sorted(round(o.task_time) for o in goals)
    assert len(goals) >= 12, f"{len(goals)}/20 reached the goal (times {times})"


@pytest.mark.slow
@pytest.mark.parametrize(
    "out, args",
    [
        (
            "epuck-evolved.txt",
            ["--start", "genomes/epuck-rooms.txt", "--vary", "unseen",
             "--group", "0,1,2=worlds/training.world,worlds/training-mirror.world",
             "--group", "3,4=worlds/training-open.world"],
        ),
        # the rooms' genome: the room chain and its mirror under the first rule
        (
            "epuck-rooms.txt",
            ["--world", "worlds/training.world", "worlds/training-mirror.world",
             "--params", "genomes/rooms-rule.toml"],
        ),
    ],
)  # fmt: skip
def test_the_shipped_genomes_are_done_by_their_documented_commands(out, args):
    # genomes/README.md: the fingerprint in a genome's header must match what its command
    # makes under today's defaults, or the command would evolve it again
    r = run_cli(
        "evolve", "--seed", "1", "--size", "20", *args,
        "--out", str(ROOT / "genomes" / out), timeout=120,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert "is done" in r.stderr


def test_the_open_room_is_re_placed_from_the_seed_and_its_route_follows_the_layout():
    # the LTL's open-room search task: block, obstacles and start are drawn from the seed, and
    # an evaluation measures progress round the layout it runs in, not the file's nominal one
    w = world_mod.load(OPEN, 0)
    layouts = []
    for seed in (3, 4, 3):
        w.reset(seed)
        block = next(m for m in w.models if m.name == "block")
        layouts.append((tuple(w.poses[0]), tuple(block.pose[:2])))
        route = Route(w)
        x, y = w.poses[0, :2]
        assert 0.0 < route.remaining(float(x), float(y)) < 5.0  # reachable, and not at the goal
        bx, by = block.pose[:2]
        assert route.remaining(float(bx) + 0.07, float(by)) == 0.0  # beside the block: arrived
    assert layouts[0] == layouts[2] and layouts[0] != layouts[1]


def test_an_evaluation_in_the_open_room_repeats_from_its_seed(short_params):
    p = params_mod.load(short_params)
    robot = ga.random_robot(np.random.default_rng(5), p)
    task = evaluation.make_task([0, 0], (OPEN,), short_params, 23, robot)
    a, b = evaluation.evaluate(dict(task)), evaluation.evaluate(dict(task))
    assert a == b and a["runs"][0]["world"] == "training-open.world"
    assert 0.0 <= a["progress"] <= 1.0


def test_evolve_runs_every_robot_in_the_rooms_their_mirror_and_the_open_room():
    names = [Path(w).name for w in evolve.DEFAULT_WORLDS]
    assert names == ["training.world", "training-mirror.world", "training-open.world"]
    args = argparse.Namespace(
        world=None, populations=2, size=4, mutation=0.05, seed=3, params=None, workers=None,
        out="x.txt",
    )  # fmt: skip
    assert [Path(w).name for w in evolve_cmd.settings_from(args).worlds] == names


@pytest.mark.parametrize(
    "group, message",
    [
        ("0", "expected POPULATIONS=WORLDS"),
        ("x=training", "expected POPULATIONS=WORLDS"),
        ("5=training", "population 5 out of range 0..1"),
        ("0=s1", "s1 is not one of --world"),
    ],
)
def test_a_bad_group_is_one_line(tmp_path, group, message):
    r = run_cli(
        "evolve", *SMALL, "--out", str(tmp_path / "x.txt"), "--group", group, timeout=60
    )  # fmt: skip
    assert r.returncode == 2, r.stderr
    assert message in r.stderr and "Traceback" not in r.stderr


def test_a_population_in_two_groups_is_one_line(tmp_path):
    r = run_cli(
        "evolve", *SMALL, "--out", str(tmp_path / "x.txt"),
        "--group", f"0={TRAINING}", "--group", f"0,1={TRAINING}", timeout=60,
    )  # fmt: skip
    assert r.returncode == 2 and "population 0 is in another group already" in r.stderr


@pytest.mark.slow
def test_specialists_evolve_in_their_worlds_and_the_file_says_so(tmp_path):
    """--group: population 1 evolves in the open room alone, population 0 in both worlds; the
    header names the groups and each set's measured goals, the command line repeats it."""
    params = tmp_path / "short.toml"
    params.write_text("[ltl]\ntime_limit_s = 30.0\nmax_generations = 2\nmeasure_runs = 2\n")
    out = tmp_path / "spec.txt"
    args = ["--world", TRAINING, OPEN, "--populations", "2", "--size", "3", "--seed", "5"]
    args += ["--group", f"1={OPEN}", "--params", str(params), "--out", str(out)]
    r = run_cli("evolve", *args, "--workers", "2", timeout=240)
    assert r.returncode == 0, r.stderr
    text = out.read_text()
    assert "# specialists: populations 1 in training-open.world" in text
    assert text.count("measured, goals of 2: training.world") == 2
    assert f"--group 1={OPEN}" in text.splitlines()[1]
    assert json.loads(text.splitlines()[3].split("fingerprint: ", 1)[1])["groups"][0][0] == [1]
    again = run_cli("evolve", *args, timeout=60)
    assert again.returncode == 0 and "is done" in again.stderr, again.stderr


class _Serial:
    def imap(self, fn, tasks):
        return map(fn, tasks)


def test_a_specialist_set_is_measured_in_every_world(short_params):
    """The file's t, c and scores of a grouped evolution: the means of measure_runs
    evaluations of the chosen set in every --world, as it is (no replacement), from seeds of
    their own."""
    p = params_mod.load(short_params).replace("ltl", measure_runs=2, time_limit_s=20.0)
    groups = (((0,), (OPEN,)),)
    s = population.Settings((TRAINING, OPEN), 1, 2, 0.05, 7, short_params, groups=groups)
    assert s.worlds_of(0) == (OPEN,)
    q = population.initial_populations(s, p)[0]
    robot = q.robots[0]
    rows = [ga.behaviour_row(b) for b in robot.behaviours]
    run = {"world": "training-open.world", "status": "timeout"}
    robot.absorb(
        {"task_time": 20.0, "collisions": 0, "status": "timeout", "behaviours": rows,
         "replacements": 0, "progress": 0.1, "selection": 20.0, "runs": [run]}
    )  # fmt: skip
    q.robots = [robot]
    sets, measured, n = evolve._measured_sets(s, [q], p, _Serial(), None, 0)
    assert n == 2 and set(measured[0]) == {"training.world", "training-open.world"}
    chosen = q.chosen(p.ltl)
    runs = [
        evaluation.evaluate(
            evaluation.make_task(
                [0, k], s.worlds, s.params,
                population.eval_seed(7, 0, evolve.MEASURE_GENERATION, k), chosen, replace=False,
            )
        )
        for k in range(2)
    ]  # fmt: skip
    assert sets[0].task_time == pytest.approx(sum(r["task_time"] for r in runs) / 2, abs=1e-3)
    for j, b in enumerate(sets[0].behaviours):
        mine = chosen.behaviours[j]
        assert (b.T, b.S, b.F, b.A) == (mine.T, mine.S, mine.F, mine.A)
        mean = sum(float(r["behaviours"][j][-1]) for r in runs) / 2
        assert b.score == pytest.approx(mean, abs=1e-3)
