"""The transfer fixes: Pioneer contact reads as collision, gated selection, kinematics, genomes.

Hand-computed cases for the selection rule (``client/stl/README.md`` gives the equations), a
Pioneer pushed onto a wall on each side, the two kinematic translations, and the genome file's
nine integers.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import WORLDS
from zenstage.client.platforms import pioneer
from zenstage.client.platforms.pioneer import PioneerRobot
from zenstage.client.stl import antigens, genome, params
from zenstage.client.stl import network as network_mod
from zenstage.client.stl.network import Network
from zenstage.client.stl.sensing import (
    LEVEL_COLLISION,
    LEVEL_OBSTACLE,
    SIDE_LEFT,
    SIDE_REAR,
    SIDE_RIGHT,
)
from zenstage.proxies import PlayerClient
from zenstage.server.service.inprocess import InProcessTransport
from zenstage.server.sim import world as world_mod

#: The spec's selection (no gate, random ties, no restore) and the paper's sonar reading.
SPEC = {
    "selection": {"min_score": 0.0, "keep_current": False},
    "reinforcement": {"restore": 0.0},
}
#: zenstage's gate (section 2 of client/stl/README.md), selectable; the calibration kept the spec's.
GATED = {
    "selection": {"min_score": 1.0, "keep_current": True},
    "reinforcement": {"restore": 0.5},
}
PAPER_SENSING = {"hull_relative": False, "stall_is_collision": False}


def _params(over: dict | None = None) -> params.Params:
    p = params.defaults()
    for section, values in (over or {}).items():
        p = p.replace(section, **values)
    return p


# Two sets of equal fitness (mu = 0.5 each). Set 0 scores 0 for antigen 0 (it has failed
# there) and 100 elsewhere; set 1 scores 10 for antigen 0 and 50 elsewhere. P0 = [0, 50 ...],
# P1 = [5, 25 ...]; I holds column 0 in set 0 and columns 1-7 in set 1, so
# link[0] = [P00, P10] = [0, 5] and link[1] = [350, 175] (sums of P over columns 1-7).
# Antigen 0: S = [0, 5], the round-1 winner w = 1, st = link[1] = [350, 175],
# su = [link[0][1], link[1][1]] = [5, 175], f = c_w / n = 0.5, k1 = 0.05, k2 = 0.1:
#   S'_0 = 0 + 0.5 (0.05 * 350 - 0.1 * 5) = 8.5
#   S'_1 = 5 + 0.5 (0.05 * 175 - 0.1 * 175) = 0.625
# The spec's argmax S' c runs set 0, whose match is zero; the gate leaves it out.
ZERO_MATCH_GENOME = """
set 0 100 0
0 1 300 0 0 2 0 0 0
1 1 300 0 0 2 0 0 100
2 1 300 0 0 2 0 0 100
3 1 300 0 0 2 0 0 100
4 1 300 0 0 2 0 0 100
5 1 300 0 0 2 0 0 100
6 1 300 0 0 2 0 0 100
7 1 300 0 0 2 0 0 100
set 1 100 0
0 5 300 0 0 2 0 0 10
1 5 300 0 0 2 0 0 50
2 5 300 0 0 2 0 0 50
3 5 300 0 0 2 0 0 50
4 5 300 0 0 2 0 0 50
5 5 300 0 0 2 0 0 50
6 5 300 0 0 2 0 0 50
7 5 300 0 0 2 0 0 50
"""
K = {"k1": 0.05, "k2": 0.1, "b": 0.002, "k3": 0.01, "c_min": 0.5}


def _net(over: dict | None = None) -> Network:
    p = _params({"idiotypic": K, **(over or {})})
    return Network(genome.parse(ZERO_MATCH_GENOME, "zero.genome", p), p)


def test_spec_selection_runs_the_zero_match_antibody_the_gate_does_not():
    spec = _net(SPEC)
    adj = spec.match(0).adjusted
    assert adj == pytest.approx([8.5, 0.625])
    spec.update_concentrations(adj)
    assert spec.choose(adj, 0) == 0  # the spec: set 0, although it scores 0 for antigen 0
    gated = _net(GATED)
    adj = gated.match(0).adjusted
    assert adj == pytest.approx([8.5, 0.625])  # S' itself is the spec's
    gated.update_concentrations(adj)
    assert gated.eligible(0) == [1]
    assert gated.choose(adj, 0) == 1  # never a zero match over a positive one
    assert gated.select_rl(0) == 1


def test_when_every_antibody_has_failed_all_may_run_and_their_scores_come_back():
    net = _net(GATED)
    net.reinforce(1, 0, -10.0)  # set 1 fails too: now both score 0 for antigen 0
    # restore = 0.5: each gets back half the score it started with (0 and 10)
    assert [row[0] for row in net.scores] == [0.0, 5.0]
    assert net.P[1][0] == pytest.approx(5.0 * net.mu[1])
    assert net.eligible(0) == [1]
    spec = _net(SPEC)
    spec.reinforce(1, 0, -10.0)
    assert [row[0] for row in spec.scores] == [0.0, 0.0]
    assert spec.eligible(0) == [0, 1]  # min_score 0: every antibody may run, as in the spec
    gate = _net({"selection": GATED["selection"], "reinforcement": {"restore": 0.0}})
    gate.reinforce(1, 0, -10.0)
    assert gate.eligible(0) == [0, 1]  # no antibody at min_score: all compete again


def test_ties_keep_the_running_antibody_instead_of_a_draw_each_cycle():
    p = _params(GATED)
    g = genome.random_genome(np.random.default_rng(3), 4, p)
    net = Network(g, p)
    for i in range(net.n):
        net._set_score(i, 2, 0.0)
    rng = np.random.default_rng(0)
    # all four have failed for antigen 2 (score 0, and restore brings back a tie at 0 + x):
    # whoever runs keeps running while the scores tie
    for i in range(net.n):
        net._set_score(i, 2, 40.0 / net.mu[i])  # P_i2 = 40 for every i: a four-way tie
    assert {net.select_rl(2, rng, current=3) for _ in range(50)} == {3}
    spec = Network(g, _params(SPEC))
    for i in range(spec.n):
        spec._set_score(i, 2, 40.0 / spec.mu[i])
    assert len({spec.select_rl(2, rng, current=3) for _ in range(200)}) == 4


# -- the Pioneer pushed onto a wall at each side ------------------------------------------
#: A P3-DX whose hull is 1 cm from a wall: the body spans x -0.26..0.18 and y -0.19..0.19
#: about its pose, so a wall face 1 cm away is at x 0.19 (front), x -0.27 (rear),
#: y -0.20 (right) or y 0.20 (left).
CONTACT_WORLD = """
include "{inc}/pioneer.inc"
include "{inc}/map.inc"
interval_sim 100
resolution 0.02
wall( pose [ {wx} {wy} 0 0 ] size [ {sx} {sy} 0.5 ] )
p3dx( name "r0" pose [ 0 0 0 0 ] )
"""
#: side -> (wall pose x, y, wall size x, y, the speed command that pushes into it)
PUSH = {
    "right": (0.0, -0.25, 3.0, 0.1, (0.0, -0.5)),  # turning right swings the rear-right in
    "left": (0.0, 0.25, 3.0, 0.1, (0.0, 0.5)),
    "rear": (-0.32, 0.0, 0.1, 3.0, (-0.2, 0.0)),
}
SIDES = {"right": SIDE_RIGHT, "left": SIDE_LEFT, "rear": SIDE_REAR}


def _pushed(write_world, side: str, p: params.Params):
    wx, wy, sx, sy, (v, w) = PUSH[side]
    path = write_world(CONTACT_WORLD.format(inc=WORLDS, wx=wx, wy=wy, sx=sx, sy=sy))
    world = world_mod.load(path, 0)
    client = PlayerClient(transport=InProcessTransport(world), robot="r0")
    bot = PioneerRobot(client, p)
    bot.InitializeRobot()
    readings = [bot.ReadSensors()]
    for _ in range(5):
        bot.position.SetSpeed(v, w)
        readings.append(bot.ReadSensors())
    client.close()
    return readings[-1]


@pytest.mark.parametrize("side", ["right", "left", "rear"])
def test_contact_reads_as_collision_on_its_side(write_world, side):
    # the fix, selectable (the calibration chose the paper's reading for the shipped genome)
    fix = _params({"pioneer": {"hull_relative": True, "stall_is_collision": True}})
    s = _pushed(write_world, side, fix)
    assert s.stalled  # the physics refused the move: the body touches the wall
    assert s.proximity.level == LEVEL_COLLISION
    assert s.proximity.side == SIDES[side]


@pytest.mark.parametrize("side", ["right", "left"])
def test_the_papers_raw_sonar_reading_calls_a_side_contact_only_an_obstacle(write_world, side):
    s = _pushed(write_world, side, _params({"pioneer": PAPER_SENSING}))
    assert s.stalled
    # the side sonars sit 5.4 cm inside the hull: touching reads about 0.064 m > tau2 0.04 m
    assert s.proximity.level == LEVEL_OBSTACLE and s.proximity.side == SIDES[side]


def _geometry(path) -> list[tuple[float, float, float]]:
    """The robot's ranger:0 transducers (x, y, heading) in its frame, as Player reports them."""
    from zenstage.proxies import RangerProxy

    client = PlayerClient(transport=InProcessTransport(world_mod.load(path, 0)), robot="r0")
    r = RangerProxy(client, 0)
    r.RequestGeom()
    dev = r.GetDevicePose()
    out = []
    for k in range(r.GetElementCount()):
        e = r.GetElementPose(k)
        c, s = math.cos(dev.pyaw), math.sin(dev.pyaw)
        out.append((dev.px + c * e.px - s * e.py, dev.py + s * e.px + c * e.py, dev.pyaw + e.pyaw))
    client.close()
    return out


def test_axle_sides_agree_with_the_papers_epuck_grouping_and_put_the_pioneers_back_half_rear():
    epuck = antigens.axle_sides(_geometry(WORLDS / "training.world"))
    assert epuck == antigens.EPUCK_IR_SIDES  # the e-puck's sensors sit about its axle
    p3dx = antigens.axle_sides(_geometry(WORLDS / "s1.world"))
    assert p3dx == (SIDE_LEFT,) * 4 + (SIDE_RIGHT,) * 4 + (SIDE_REAR,) * 8
    # the paper's grouping differs in sonars 8, 9 (right) and 14, 15 (left): behind the axle
    differ = [k for k in range(16) if p3dx[k] != antigens.PIONEER_SONAR_SIDES[k]]
    assert differ == [8, 9, 14, 15]


#: A short wall beside the P3-DX's back half only, 1 cm from its left face (y = 0.20), from
#: x = -0.30 to -0.10: what a turn on the spot to the right swings the body's rear into.
REAR_LEFT_WORLD = """
include "{inc}/pioneer.inc"
include "{inc}/map.inc"
interval_sim 100
resolution 0.02
wall( pose [ -0.20 0.25 0 0 ] size [ 0.20 0.10 0.5 ] )
p3dx( name "r0" pose [ 0 0 0 0 ] )
"""


@pytest.mark.parametrize(("sides", "expected"), [("paper", SIDE_LEFT), ("axle", SIDE_REAR)])
def test_a_wall_beside_the_back_half_reads_left_by_the_paper_and_rear_by_the_axle(
    write_world, sides, expected
):
    path = write_world(REAR_LEFT_WORLD.format(inc=WORLDS))
    client = PlayerClient(transport=InProcessTransport(world_mod.load(path, 0)), robot="r0")
    bot = PioneerRobot(client, _params({"pioneer": {**PAPER_SENSING, "sonar_sides": sides}}))
    bot.InitializeRobot()
    s = bot.ReadSensors()
    assert s.proximity.level == LEVEL_OBSTACLE and s.proximity.side == expected
    # the genome's answer to "obstacle left" is often a turn on the spot to the right: the
    # rear swings into the wall and the move is refused (what pinned the Pioneers)
    for _ in range(5):
        bot.position.SetSpeed(0.0, -0.5)
        s = bot.ReadSensors()
    assert s.stalled
    client.close()


def test_sonar_insets_are_measured_to_the_hull():
    outline = pioneer.hull(0.44, 0.38, (-0.04, 0.0))
    # sonar 0 looks left from (0.069, 0.136): the left face is y = 0.19, 5.4 cm away
    assert pioneer.inset(0.069, 0.136, math.pi / 2, outline) == pytest.approx(0.054)
    # sonar 3 looks 10 degrees left of ahead from (0.166, 0.027): the front face is x = 0.18
    assert pioneer.inset(0.166, 0.027, math.radians(10), outline) == pytest.approx(
        0.014 / math.cos(math.radians(10))
    )
    # a transducer outside the outline has nothing of the body in its way
    assert pioneer.inset(0.3, 0.0, 0.0, outline) == 0.0


def test_kinematics_paper_and_similar():
    p = params.defaults().pioneer
    psi, re, ae = p.psi_rad, p.epuck_wheel_radius_m, p.epuck_axle_m
    paper = p.__class__(**{**p.__dict__, "kinematics": "paper"})
    v, w = pioneer.wheel_speeds_to_velocity(300.0, 500.0, paper)
    assert v == pytest.approx(psi * p.wheel_radius_m * 400.0)  # eq. (2)
    assert w == pytest.approx(p.zeta * psi * re * 200.0 / ae)  # eq. (3)
    sim = p.__class__(**{**p.__dict__, "kinematics": "similar", "similarity_tau": 2.0})
    v2, w2 = pioneer.wheel_speeds_to_velocity(300.0, 500.0, sim)
    ve, we = psi * re * 400.0, psi * re * 200.0 / ae  # the e-puck's own v and omega
    assert v2 == pytest.approx(sim.similarity_k * ve / 2.0)
    assert w2 == pytest.approx(we / 2.0)
    # the turn radius grows by k, the e-puck's path at the Pioneer's scale
    assert (v2 / w2) / (ve / we) == pytest.approx(sim.similarity_k)


# -- genome files ---------------------------------------------------------------------------
def test_genome_files_round_trip_as_nine_integers(tmp_path):
    g = genome.parse(
        "set 0 44.9 0\n"
        + "".join(f"{j} 2 537 80 51 2 37 76 {50 + j + 0.5}\n" for j in range(8))
        + "set 1 120 3\n"
        + "".join(f"{j} 6 300 10 20 1 30 40 {97.8 - j}\n" for j in range(8)),
        "in.genome",
    )
    out = tmp_path / "out.genome"
    genome.write(out, g.sets, "round trip")
    rows = [ln.split() for ln in out.read_text().splitlines() if ln and ln[0].isdigit()]
    assert len(rows) == 16 and all(len(r) == 9 for r in rows)
    assert all(tok.lstrip("-").isdigit() for r in rows for tok in r)  # nine integers
    assert [int(r[-1]) for r in rows[:8]] == [51 + j for j in range(8)]  # halves round up
    assert [int(r[-1]) for r in rows[8:]] == [98, 97, 96, 95, 94, 93, 92, 91]
    again = genome.read(out)
    assert [b.score for b in again.sets[1].behaviours] == [98, 97, 96, 95, 94, 93, 92, 91]
    genome.write(tmp_path / "again.genome", again.sets, "round trip")
    assert (tmp_path / "again.genome").read_text() == out.read_text()


# -- eq. (1) and a set that never reached the goal ------------------------------------------
def test_eq1_reads_an_unfinished_set_as_its_time_limit_times_e_to_the_w():
    p = _params({"genome": {"unfinished_weight": 3.0}})
    # set 0 reached the goal (100 s), set 1 timed out at the LTL's 900 s limit
    assert network_mod.eq1_times([100.0, 900.0], p) == pytest.approx([100.0, 900.0 * math.e**3])
    g = genome.parse(
        "set 0 100 0\n"
        + "".join(f"{j} 1 300 0 0 2 0 0 50\n" for j in range(8))
        + "set 1 900 0\n"
        + "".join(f"{j} 1 300 0 0 2 0 0 50\n" for j in range(8)),
        "two.genome",
    )
    rho = p.fitness.rho
    # mu_0 / mu_1 = (900 e^3) / 100 with the weight; 900 / 100 as the paper writes eq. (1)
    net = Network(g, p)
    assert net.mu[0] / net.mu[1] == pytest.approx(900.0 * math.e**3 / 100.0)
    paper = Network(g, _params({"genome": {"unfinished_weight": 0.0}}))
    assert paper.mu[0] / paper.mu[1] == pytest.approx(900.0 / 100.0)
    assert sum(net.mu) == pytest.approx(1.0) and rho == 8.0
