"""Eq. (1), the matrices P and I, reinforcement, and one idiotypic step, against hand arithmetic."""

from __future__ import annotations

import numpy as np
import pytest
from zenstage.client.stl import genome, network, params

P0 = params.load()


def _genome(headers: list[tuple[float, int]], scores: list[list[float]]) -> genome.Genome:
    """Sets whose behaviours are all 'wander' lines with the given scores (behaviour unused)."""
    lines = []
    for k, ((t, c), row) in enumerate(zip(headers, scores, strict=True)):
        lines.append(f"set {k} {t} {c}")
        lines += [f"{a} 1 300 0 0 2 0 0 {s}" for a, s in enumerate(row)]
    return genome.parse("\n".join(lines) + "\n", "hand.genome")


def test_relative_fitness_two_sets():
    # costs t + 8c = 100 + 8 = 108 and 200 + 16 = 216: mu = (1/108) / (1/108 + 1/216) = 2/3
    mu = network.relative_fitness([100, 200], [1, 2], rho=8)
    assert mu == pytest.approx([2 / 3, 1 / 3])


def test_relative_fitness_three_sets():
    # costs 120, 150 + 8 = 158, 200 + 40 = 240; sum of inverses = 85680 / 4550400
    # mu_0 = 4550400 / (120 * 85680) = 0.442577, mu_1 = 0.336134, mu_2 = 0.221289
    mu = network.relative_fitness([120, 150, 200], [0, 1, 5], rho=8)
    assert mu == pytest.approx([0.442577, 0.336134, 0.221289], abs=1e-6)
    assert mu.sum() == pytest.approx(1.0)
    # rho = 1 (the LTL phase's weighting): costs 120, 151, 205
    assert network.relative_fitness([120, 150, 200], [0, 1, 5], rho=1)[0] == pytest.approx(
        (1 / 120) / (1 / 120 + 1 / 151 + 1 / 205)
    )


def test_P_and_I_for_a_small_file():
    g = _genome(
        [(120, 0), (150, 1), (200, 5)],
        [
            [50, 80, 50, 50, 50, 50, 50, 50],
            [90, 60, 60, 60, 60, 60, 60, 60],
            [40, 40, 40, 40, 40, 40, 40, 100],
        ],
    )
    net = network.Network(g, P0)
    P, idio, c = net.matrices()
    # P_ij = score_ij * mu_i with mu = 0.442577, 0.336134, 0.221289
    assert P[0, 0] == pytest.approx(22.1289, abs=1e-4)  # 50 * 0.442577
    assert P[0, 1] == pytest.approx(35.4062, abs=1e-4)  # 80 * 0.442577
    assert P[1, 0] == pytest.approx(30.2521, abs=1e-4)  # 90 * 0.336134
    assert P[1, 3] == pytest.approx(20.1681, abs=1e-4)  # 60 * 0.336134
    assert P[2, 3] == pytest.approx(8.8515, abs=1e-4)  # 40 * 0.221289
    assert P[2, 7] == pytest.approx(22.1289, abs=1e-4)  # 100 * 0.221289
    # column minima: set 2 for antigens 0-6 (8.85 each); antigen 7: 22.13, 20.17, 22.13 -> set 1
    expected_I = np.zeros((3, 8))
    expected_I[2, :7] = 1.0
    expected_I[1, 7] = 1.0
    assert np.array_equal(idio, expected_I)
    assert list(c) == [1.0, 1.0, 1.0]


def test_reinforcement_updates_P_and_clips():
    g = _genome([(100, 0), (100, 0)], [[50] * 8, [60] * 8])
    net = network.Network(g, P0)
    net.reinforce(0, 3, 25.0)
    assert net.scores[0][3] == 75.0 and net.P[0][3] == pytest.approx(37.5)
    net.reinforce(0, 3, 40.0)
    assert net.scores[0][3] == 100.0  # clipped at score_max
    net.reinforce(1, 3, -80.0)
    assert net.scores[1][3] == 0.0 and net.P[1][3] == 0.0  # clipped at score_min
    # I is fixed even though P's column 3 minimum is now set 1
    assert net.I[0][3] == 1.0 and net.I[1][3] == 0.0


def test_rl_only_is_argmax_of_P():
    g = _genome([(100, 0), (100, 0), (100, 0)], [[50] * 8, [70] * 8, [60] * 8])
    net = network.Network(g, P0)
    assert net.select_rl(4) == 1
    net.reinforce(1, 4, -30)  # 40 * 1/3 < 60 * 1/3
    assert net.select_rl(4) == 2


def test_ties_within_tolerance_are_drawn_at_random():
    rng = np.random.default_rng(0)
    picks = {network.argmax([5.0, 5.2, 1.0, 4.0], rng, 0.5) for _ in range(200)}
    assert picks == {0, 1}
    assert network.argmax([5.0, 5.2, 1.0], None, 0.5) == 0
    assert network.argmax([5.0, 5.2, 1.0], rng, 0.0) == 1


def test_one_idiotypic_selection_step():
    """Two sets, mu = 0.5 each; antigen 0; k1 0.01, k2 0.1, b 0.0005, k3 0.01, c_min 0.5.

    scores A = [80, 20, 60 x 6], B = [76, 50, 70 x 6]  ->  P_A = [40, 10, 30 x 6],
    P_B = [38, 25, 35 x 6]. Column minima: 0 -> B (38 < 40), 1..7 -> A, so I_A = [0, 1 x 7],
    I_B = [1, 0 x 7].

    1. S = [40, 38], c = [1, 1]: w = A (RL-only would run A too).
    2. st_A = sum_k P_Ak I_Ak = 10 + 6*30 = 190, st_B = sum_k P_Bk I_Ak = 25 + 6*35 = 235;
       su_A = sum_k P_Ak I_Ak = 190, su_B = sum_k P_Ak I_Bk = P_A0 = 40.
    3. S'_A = 40 + (1/2)(0.01*190 - 0.1*190) = 40 - 8.55 = 31.45,
       S'_B = 38 + (1/2)(0.01*235 - 0.1*40) = 38 - 0.825 = 37.175.
    4. mean S' = 34.3125; c_A = 1 + 0.0005*(31.45 - 34.3125) - 0.01 = 0.98856875,
       c_B = 1 + 0.0005*(37.175 - 34.3125) - 0.01 = 0.99143125; sum 1.98 -> times 2/1.98:
       c_A = 0.99855429, c_B = 1.00144571.
    5. S'c = [31.4045, 37.2287]: the network runs B. A, the weakest antibody for 7 of the 8
       antigens (its idiotope), is suppressed by its own paratope.
    """
    g = _genome(
        [(100, 0), (100, 0)],
        [[80, 20, 60, 60, 60, 60, 60, 60], [76, 50, 70, 70, 70, 70, 70, 70]],
    )
    p = P0.replace("idiotypic", k1=0.01, k2=0.1, b=0.0005, k3=0.01, c_min=0.5)
    net = network.Network(g, p)
    assert net.I[0] == [0.0] + [1.0] * 7 and net.I[1] == [1.0] + [0.0] * 7
    assert net.select_rl(0) == 0
    m = net.match(0, np.random.default_rng(0))
    net.update_concentrations(m.adjusted)
    chosen = net.choose(m.adjusted, 0, np.random.default_rng(0))
    assert m.strength == pytest.approx([40, 38])
    assert m.winner == 0
    assert m.stimulation == pytest.approx([190, 235])
    assert m.suppression == pytest.approx([190, 40])
    assert m.adjusted == pytest.approx([31.45, 37.175])
    assert net.c == pytest.approx([0.99855429, 1.00144571])
    assert sum(net.c) == pytest.approx(2.0)
    assert chosen == 1


def test_concentration_floor_then_rescale():
    """Step 4 in the spec's order: floor at c_min, then rescale to sum n (so a floored antibody
    ends a little below c_min when another has grown: the rescale factor is n / sum)."""
    g = _genome([(100, 0), (100, 0), (100, 0)], [[90] * 8, [10] * 8, [10] * 8])
    p = P0.replace("idiotypic", b=0.05, k3=0.01, c_min=0.5)
    net = network.Network(g, p)
    for _ in range(200):
        net.update_concentrations(net.match(0).adjusted)
    before, adj = list(net.c), net.match(0).adjusted
    net.update_concentrations(adj)
    mean = sum(adj) / 3
    raw = [max(0.5, c + 0.05 * (a - mean) * c - 0.01 * c) for c, a in zip(before, adj, strict=True)]
    assert raw[1] == raw[2] == 0.5
    assert net.c == pytest.approx([r * 3 / sum(raw) for r in raw])
    assert sum(net.c) == pytest.approx(3.0)
    assert net.c[0] > 2.0 and 0 < net.c[1] < 0.5


def test_link_matrix_follows_reinforcement():
    rng = np.random.default_rng(3)
    g = genome.random_genome(rng, 4)
    net = network.Network(g, P0)
    for _ in range(300):
        net.reinforce(int(rng.integers(4)), int(rng.integers(8)), float(rng.normal(0, 20)))
    P, idio, _c = net.matrices()
    assert np.allclose(net.link, idio @ P.T)  # link[a][b] = sum_k P_bk I_ak
    for j in range(8):
        _S, w, st, su, _a = net.match(j)
        assert st == pytest.approx(list(P @ idio[w]))
        assert su == pytest.approx(list(idio @ P[w]))


def test_a_search_that_finds_nothing_costs_target_unfound_per_cycle():
    # [reinforcement] target_unfound (zenstage's, issue 23, calibrated): 0 is the spec's silence
    import dataclasses as dc

    from zenstage.client.stl import params as params_mod
    from zenstage.client.stl.antigens import TARGET_UNSEEN
    from zenstage.client.stl.reinforcement import reward
    from zenstage.client.stl.sensing import BLOB_CENTRE, NO_BLOB, BlobInfo

    table = params_mod.defaults().reinforcement
    args = (TARGET_UNSEEN, TARGET_UNSEEN, NO_BLOB, NO_BLOB, 0, False, True)
    assert reward(*args, table, 0.1) == table.target_unfound < 0.0  # the calibrated cost
    assert reward(*args, dc.replace(table, target_unfound=0.0), 0.1) == 0.0  # the spec's
    costly = dc.replace(table, target_unfound=-2.0)
    assert reward(*args, costly, 0.1) == -2.0
    found = (TARGET_UNSEEN, 1, NO_BLOB, BlobInfo(True, BLOB_CENTRE, 40.0), 0, False, True)
    assert reward(*found, costly, 0.1) == costly.target_found
