"""The two baselines beside idiotypic and rl (issue 23): ``single`` (the fittest set alone) and
``random`` (a random set each cycle); their selection, their repeatability from the seed, and
the same trajectory over Zenoh (a real ``zenstage serve``) as in-process."""

from __future__ import annotations

import dataclasses
import io
import json
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from conftest import WORLDS, run_cli
from zenstage.client.stl import genome, loop, params
from zenstage.client.stl import run as stl_run
from zenstage.client.stl.network import MODES, RANDOM, SINGLE, Network
from zenstage.proxies import PlayerClient, SimulationProxy
from zenstage.server.service.inprocess import InProcessTransport
from zenstage.server.sim import world as world_mod
from zenstage.tools.jobs import procs

DATA = Path(__file__).resolve().parent / "data" / "stl"
FIXTURE = DATA / "fixture.toml"
S1 = str(WORLDS / "s1.world")
SEED = 3
CYCLES = 300
#: pioneer-s1.genome with set 2 made the fittest: t + rho c = 90 + 8 * 0 = 90 against
#: 100 + 8 = 108 (set 0), 136, 174, 194; so ``single`` must run set 2, not the first set.
FITTEST = 2


def _genome_text(*changes: tuple[str, str]) -> str:
    text = (DATA / "pioneer-s1.genome").read_text()
    for old, new in changes:
        assert old in text
        text = text.replace(old, new)
    return text


def _genome() -> genome.Genome:
    return genome.parse(_genome_text(("set 2 130 2", "set 2 90 0")), "fittest-2.genome")


def _log(lines: io.StringIO | str) -> list[dict]:
    text = lines.getvalue() if isinstance(lines, io.StringIO) else lines
    return [json.loads(x) for x in text.splitlines()]


def _in_process(mode: str, seed: int, cycles: int = CYCLES) -> tuple[loop.Outcome, list[dict]]:
    w = world_mod.load(S1, seed)
    client = PlayerClient(transport=InProcessTransport(w), robot="r0")
    log = io.StringIO()
    try:
        out = stl_run.run(
            _genome(), "pioneer", mode, client=client, seed=seed, log=log, max_cycles=cycles,
            params=FIXTURE,
        )  # fmt: skip
    finally:
        client.close()
    return out, _log(log)


def test_the_modes_are_named():
    assert (SINGLE, RANDOM) == ("single", "random")
    assert MODES == ("idiotypic", "rl", "single", "random")


def test_fittest_is_the_lowest_t_plus_rho_c_and_ties_go_to_the_lowest_index():
    p = params.load(FIXTURE)
    net = Network(_genome(), p)
    assert net.fittest == FITTEST
    assert net.mu.index(max(net.mu)) == FITTEST  # the highest mu of eq. (1)
    # set 1: 90 + 8 * 0 = 90; set 3: 82 + 8 * 1 = 90: a tie, the lower index wins
    tied = genome.parse(
        _genome_text(("set 1 120 2", "set 1 90 0"), ("set 3 150 3", "set 3 82 1")), "tied"
    )
    assert Network(tied, p).fittest == 1
    # eq. (1)'s collision weight counts: with rho = 0 set 3 (82 s) is the fittest
    rho0 = dataclasses.replace(p, fitness=dataclasses.replace(p.fitness, rho=0.0))
    assert Network(tied, rho0).fittest == 3


def test_select_random_is_uniform_over_the_eligible_sets_and_follows_the_generator():
    p = params.load(FIXTURE)
    net = Network(_genome(), p)
    rng = np.random.default_rng(7)
    draws = [net.select_random(0, rng) for _ in range(5000)]
    counts = Counter(draws)
    assert set(counts) == set(range(net.n))
    assert all(800 < k < 1200 for k in counts.values()), counts  # 1000 each, sd 28
    again = np.random.default_rng(7)  # the same generator state, the same draws
    assert [net.select_random(0, again) for _ in range(5000)] == draws
    # with the [selection] min_score gate, as RL only: sets scored below it are not drawn
    gated = dataclasses.replace(p, selection=dataclasses.replace(p.selection, min_score=1.0))
    net = Network(_genome(), gated)
    net.reinforce(0, 0, -100.0)
    net.reinforce(3, 0, -100.0)
    assert net.eligible(0) == [1, 2, 4]
    rng = np.random.default_rng(1)
    assert {net.select_random(0, rng) for _ in range(300)} == {1, 2, 4}


def test_single_never_selects_another_set_and_is_still_reinforced():
    out, lines = _in_process(SINGLE, SEED)
    assert out.mode == SINGLE and out.cycles == CYCLES
    assert {line["antibody"] for line in lines} == {FITTEST}
    assert out.switches == 0 and out.antibody_use == [0, 0, CYCLES, 0, 0]
    net = out.network
    start = Network(_genome(), params.load(FIXTURE))
    # block 8 ran on set 2 as in RL only: its scores moved, P follows them, the others stand
    assert net.scores[FITTEST] != start.scores[FITTEST]
    assert [row for i, row in enumerate(net.scores) if i != FITTEST] == [
        row for i, row in enumerate(start.scores) if i != FITTEST
    ]
    for i in range(net.n):
        assert net.P[i] == pytest.approx([s * net.mu[i] for s in net.scores[i]])
    assert all(line["c"] == [1.0] * 5 for line in lines)  # no concentrations


def test_random_repeats_from_its_seed_and_differs_between_seeds():
    a_out, a = _in_process(RANDOM, SEED)
    _, b = _in_process(RANDOM, SEED)
    _, c = _in_process(RANDOM, SEED + 1)
    assert a == b
    assert [x["antibody"] for x in a] != [x["antibody"] for x in c]
    assert set(Counter(x["antibody"] for x in a)) == set(range(5))
    assert a_out.switches > CYCLES // 2  # a new draw nearly every cycle (4 in 5)
    assert all(line["c"] == [1.0] * 5 for line in a)


@pytest.mark.slow
def test_baselines_over_zenoh_follow_the_in_process_trajectory(tmp_path: Path):
    """``zenstage run stl --mode single`` against a real server, then ``random`` through the
    Python API after a reset to the same seed: each cycle's log as in-process."""
    g = tmp_path / "fittest-2.genome"
    g.write_text(_genome_text(("set 2 130 2", "set 2 90 0")))
    log = tmp_path / "single.jsonl"
    cycles = 200
    with procs.server(S1, "--seed", str(SEED)) as (endpoint, _proc):
        r = run_cli(
            "run", "stl", "--genome", str(g), "--platform", "pioneer", "--mode", SINGLE,
            "--connect", endpoint, "--seed", str(SEED), "--steps", str(cycles), "--log",
            str(log), "--params", str(FIXTURE), timeout=120,
        )  # fmt: skip
        assert r.returncode == 0, r.stderr
        assert f"(pioneer r0, single, seed {SEED}, {cycles} cycles, 0 antibody changes)" in r.stdout
        client = PlayerClient(connect=endpoint, robot="r0", timeout=10.0)
        try:
            SimulationProxy(client).Reset(SEED)
            buf = io.StringIO()
            stl_run.run(
                g, "pioneer", RANDOM, client=client, seed=SEED, log=buf, max_cycles=cycles,
                params=FIXTURE,
            )  # fmt: skip
        finally:
            client.close()
    assert _log(log.read_text()) == _in_process(SINGLE, SEED, cycles)[1]
    assert _log(buf) == _in_process(RANDOM, SEED, cycles)[1]


@pytest.mark.slow
def test_run_stl_and_demo_refuse_an_unknown_mode():
    r = run_cli("run", "stl", "--genome", str(DATA / "pioneer-s1.genome"), "--platform",
                "pioneer", "--mode", "greedy", "--connect", "tcp/127.0.0.1:9")  # fmt: skip
    assert r.returncode == 2 and "invalid choice: 'greedy'" in r.stderr
    assert "single" in r.stderr and "random" in r.stderr
    r = run_cli("demo", "--mode", "greedy")
    assert r.returncode == 2
    assert "--mode must be one of idiotypic, rl, single, random" in r.stderr
