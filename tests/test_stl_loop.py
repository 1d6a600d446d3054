"""The shared 11-block loop: a pinned robot (idiotypic vs RL-only), determinism, imports."""

from __future__ import annotations

import ast
import io
import json
from pathlib import Path

import pytest
from conftest import WORLDS
from zenstage.client.stl import genome, loop, params
from zenstage.client.stl import run as stl_run
from zenstage.proxies import PlayerClient
from zenstage.server.service.inprocess import InProcessTransport
from zenstage.server.sim import world as world_mod

STL = Path(__file__).resolve().parents[1] / "client" / "stl"
DATA = Path(__file__).resolve().parent / "data" / "stl"

#: A Pioneer whose front corner is 1 cm from a wall, turned 5 degrees so that sonar 4 (right)
#: is the nearest: every cycle's antigen is 5, collision right, and driving forward stalls.
PINNED_WORLD = f"""
include "{WORLDS / "pioneer.inc"}"
include "{WORLDS / "map.inc"}"
interval_sim 100
resolution 0.02
wall( pose [ 1.0 0 0 0 ] size [ 0.1 4 0.5 ] )
p3dx( name "r0" pose [ 0.745 0 0 5 ] )
"""

#: Two sets of equal fitness (mu = 0.5 each). Set 0 is the greedy choice for antigen 5 (drive
#: forward, score 100: P = 50) but the weaker set for the other seven antigens (90 vs 95), so
#: its idiotope holds those seven columns; set 1 backs away (score 50: P = 25).
#: RL-only runs set 0 until 0.5 * (100 - 12 k) < 25 - 0.5: five failed cycles (stall -10 and
#: no change -2 each). Idiotypic: S'_0 = 50 + 0.5 (0.01 - 0.1) 315 = 35.8,
#: S'_1 = 25 + 0.5 (0.01 * 332.5 - 0.1 * 50) = 24.2; each failure lowers S'_0 by 6 and, as set
#: 0's paratope weakens, lifts S'_1 by 0.3: two failed cycles.
PINNED_GENOME = """
set 0 100 0
0 1 300 0 0 2 0 0 90
1 1 300 0 0 2 0 0 90
2 1 300 0 0 2 0 0 90
3 1 300 0 0 2 0 0 90
4 1 300 0 0 2 0 0 90
5 1 300 0 0 2 0 0 100
6 1 300 0 0 2 0 0 90
7 1 300 0 0 2 0 0 90
set 1 100 0
0 1 300 0 0 2 0 0 95
1 1 300 0 0 2 0 0 95
2 5 300 0 0 2 0 0 95
3 1 300 0 0 2 0 0 95
4 5 300 0 0 2 0 0 95
5 5 300 0 0 2 0 0 50
6 1 300 0 0 2 0 0 95
7 5 300 0 0 2 0 0 95
"""


def _run_log(world: str, g, platform: str, mode: str, seed: int, cycles: int, p=None) -> list[dict]:
    w = world_mod.load(world, seed)
    client = PlayerClient(transport=InProcessTransport(w), robot="r0")
    log = io.StringIO()
    try:
        stl_run.run(
            g, platform, mode, client=client, seed=seed, log=log, max_cycles=cycles, params=p
        )
    finally:
        client.close()
    return [json.loads(line) for line in log.getvalue().splitlines()]


def _first_switch(lines: list[dict]) -> int:
    first = lines[0]["antibody"]
    return next(k for k, line in enumerate(lines) if line["antibody"] != first)


def test_pinned_robot_idiotypic_switches_sooner(write_world):
    world = write_world(PINNED_WORLD, "pinned.world")
    g = genome.parse(PINNED_GENOME, "pinned.genome")
    cycles = {}
    # the case was worked out with k1 = 0.05, b = 0.002, eq. (2)/(3) and the paper's sonar
    # thresholds (pinned here: the calibrated constants may move; with k1 = 0.01 it switches
    # one cycle later, and the calibrated tau2 of 0.006 m reads the wall as an obstacle)
    import dataclasses

    d = params.defaults()
    p = dataclasses.replace(
        d,
        idiotypic=dataclasses.replace(d.idiotypic, k1=0.05, b=0.002),
        pioneer=dataclasses.replace(
            d.pioneer, kinematics="paper", obstacle_m=0.15, collision_m=0.04
        ),
        reinforcement=dataclasses.replace(d.reinforcement, target_unfound=0.0),
    )
    for mode in ("idiotypic", "rl"):
        lines = _run_log(world, g, "pioneer", mode, seed=1, cycles=12, p=p)
        assert lines[0]["antibody"] == 0, "both modes start with the greedy choice"
        k = _first_switch(lines)
        # pinned until the switch: same pose, collision right, the forward command failing
        assert {line["antigen"] for line in lines[:k]} == {5}
        assert {tuple(line["pose"]) for line in lines[:k]} == {tuple(lines[0]["pose"])}
        assert all(line["reward"] == -12.0 for line in lines[1:k])
        # the new antibody backs away: the pose changes on the next cycle
        assert lines[k]["wheels"] == [-300.0, -300.0]
        assert lines[k + 1]["pose"][0] < lines[0]["pose"][0]
        cycles[mode] = k
    assert cycles == {"idiotypic": 2, "rl": 5}


def test_same_seed_same_run_and_seeds_differ():
    g = genome.read(DATA / "pioneer-s1.genome")
    world = str(WORLDS / "s1.world")
    a = _run_log(world, g, "pioneer", "idiotypic", seed=3, cycles=400)
    b = _run_log(world, g, "pioneer", "idiotypic", seed=3, cycles=400)
    c = _run_log(world, g, "pioneer", "idiotypic", seed=4, cycles=400)
    assert a == b
    assert a != c


def test_log_lines_carry_the_cycle():
    g = genome.read(DATA / "epuck-training.genome")
    lines = _run_log(str(WORLDS / "training.world"), g, "epuck", "rl", seed=2, cycles=30)
    assert len(lines) == 30
    first = lines[0]
    assert set(first) >= {"t", "pose", "antigen", "antibody", "wheels", "P", "c"}
    assert len(first["pose"]) == 3 and len(first["wheels"]) == 2 and len(first["P"]) == 8
    assert [line["t"] for line in lines[:3]] == pytest.approx([0.0, 0.1, 0.2])
    # RL-only: concentrations stay at 1.0
    assert all(line["c"] == [1.0] * 5 for line in lines)


def test_loop_imports_no_platform_module():
    tree = ast.parse((STL / "loop.py").read_text())
    names = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            names.append("." * node.level + (node.module or ""))
            names += [a.name for a in node.names]
    assert names, "loop.py imports something"
    assert not [n for n in names if "platform" in n or n in ("epuck", "pioneer", "weblobs")]
    assert not [n for n in names if "proxies" in n or "server" in n or "zenoh" in n]


def test_the_eleven_blocks_are_in_the_loop():
    text = (STL / "loop.py").read_text()
    body = text[text.index("def run(") :]
    for block in range(1, 12):
        assert f"# {block}" in body, f"block {block} is not marked in loop.run"


def test_outcome_line():
    out = loop.Outcome("goal", 176.04, 2, 1760, 40, "idiotypic", "pioneer", "r0", 1)
    assert out.line() == (
        "stl: goal at 176.0 s, 2 collisions "
        "(pioneer r0, idiotypic, seed 1, 1760 cycles, 40 antibody changes)"
    )


def test_bad_mode_is_refused():
    with pytest.raises(ValueError, match="mode must be one of"):
        loop.run(None, None, params.load(), "greedy")  # type: ignore[arg-type]
