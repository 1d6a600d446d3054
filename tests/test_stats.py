"""The experiment's statistics against values worked out by hand (the arithmetic is in comments)."""

from __future__ import annotations

import math
import random
import warnings

import numpy as np
import pytest
import scipy.stats
from zenstage.tools.experiment import stats


def test_sigma_and_phi_small_example():
    t, c = [100.0, 200.0, 600.0], [0, 2, 4]
    # mean t = 900 / 3 = 300 s, mean c = 6 / 3 = 2, sigma = 300 / 2 = 150 s per collision
    s = stats.sigma(t, c)
    assert s == pytest.approx(150.0)
    # phi = (t + 150 c) / 2 = (100 + 0) / 2, (200 + 300) / 2, (600 + 600) / 2
    np.testing.assert_allclose(stats.phi(t, c, s), [50.0, 250.0, 600.0])


def test_sigma_without_collisions_is_mean_t_and_phi_is_half_t():
    # mean c = 0: zenstage takes sigma = mean t = (10 + 30) / 2 = 20; phi = t / 2 regardless
    assert stats.sigma([10.0, 30.0], [0, 0]) == pytest.approx(20.0)
    np.testing.assert_allclose(stats.phi([10.0, 30.0], [0, 0], 20.0), [5.0, 15.0])


def test_sigma_rejects_empty_or_mismatched():
    with pytest.raises(ValueError):
        stats.sigma([], [])
    with pytest.raises(ValueError):
        stats.sigma([1.0, 2.0], [1])


def test_bad_count_is_exact_ceiling_of_ten_percent():
    # ceil(0.1 * 30) in floats is ceil(3.0000000000000004) = 4; the rule means 3
    assert [stats.bad_count(n) for n in (1, 9, 10, 11, 30, 31, 60)] == [1, 1, 1, 2, 3, 4, 6]


def test_classify_ten_runs():
    phis = [10, 20, 30, 40, 50, 60, 70, 80, 90, 100]
    order = list(range(10))
    random.Random(4).shuffle(order)
    p = np.array(phis, float)[order]
    good, bad = stats.classify(p)
    # mean phi = 550 / 10 = 55: good are 10..50 (five runs); bad: ceil(10% of 10) = 1 -> 100
    assert sorted(p[good]) == [10, 20, 30, 40, 50]
    assert list(p[bad]) == [100]


def test_classify_ties_at_the_cut_are_all_bad_and_range_rule():
    p = np.array([10, 10, 10, 10, 10, 10, 10, 10, 100, 100], float)
    good, bad = stats.classify(p)
    # mean = (80 + 200) / 10 = 28: the eight 10s are good; the 1 worst is 100, and so is its twin
    assert good.sum() == 8 and bad.tolist() == [False] * 8 + [True, True]
    # range rule: min 0, max 100 -> bad is phi >= 100 - 0.1 (100 - 0) = 90
    p = np.array([0, 50, 89, 90, 95, 100], float)
    _, bad = stats.classify(p, rule="range")
    assert bad.tolist() == [False, False, False, True, True, True]
    _, bad = stats.classify(np.full(5, 3.0), rule="range")
    assert not bad.any()
    with pytest.raises(ValueError):
        stats.classify(p, rule="median")


def test_failed_is_every_non_goal_outcome():
    assert stats.failed(["goal", "timeout", "goal", "crash"]).tolist() == [False, True, False, True]


def test_paired_ttest_by_hand():
    a, b = [3.0, 5.0, 4.0, 6.0], [1.0, 2.0, 2.0, 1.0]
    # d = a - b = [2, 3, 2, 5], mean d = 12 / 4 = 3; deviations [-1, 0, -1, 2], SS = 6,
    # sd = sqrt(6 / 3) = sqrt(2); t = 3 / (sqrt(2) / sqrt(4)) = 3 sqrt(2) = 4.242640..., df = 3
    t_hand = 3 * math.sqrt(2)
    t, p = stats.ttest(a, b, paired=True)
    assert t == pytest.approx(t_hand, rel=1e-12)
    assert p == pytest.approx(2 * scipy.stats.t.sf(t_hand, 3), rel=1e-10)
    assert 0.02 < p < 0.03  # two-tailed, t(3) = 4.24: p = 0.024


def test_unpaired_ttest_is_students_pooled_by_hand():
    a, b = [1.0, 2.0, 3.0], [4.0, 6.0, 8.0, 10.0]
    # mean a = 2, SS_a = 1 + 0 + 1 = 2; mean b = 7, SS_b = 9 + 1 + 1 + 9 = 20
    # pooled variance = (2 + 20) / (3 + 4 - 2) = 4.4; se = sqrt(4.4 (1/3 + 1/4)) = sqrt(2.5667)
    # t = (2 - 7) / 1.602082... = -3.120938..., df = 5
    t_hand = -5 / math.sqrt(4.4 * (1 / 3 + 1 / 4))
    t, p = stats.ttest(a, b, paired=False)
    assert t == pytest.approx(t_hand, rel=1e-12)
    assert t == pytest.approx(-3.120938, abs=1e-6)
    assert p == pytest.approx(2 * scipy.stats.t.sf(abs(t_hand), 5), rel=1e-10)
    # Welch's would be -5 / sqrt(1/3 + (20/3)/4) = -5 / sqrt(2) = -3.536: not what we use
    assert abs(t - (-5 / math.sqrt(2))) > 0.4


def test_degenerate_ttests_give_nan_without_warnings():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for a, b, paired in [
            ([1.0, 1.0, 1.0], [1.0, 1.0, 1.0], False),  # no variance at all
            ([0.0, 0.0, 0.0], [2.0, 2.0, 2.0], False),  # constant groups
            ([3.0, 4.0, 5.0], [1.0, 2.0, 3.0], True),  # constant differences (2, 2, 2)
            ([3.0], [1.0], True),  # one pair
            ([3.0], [1.0], False),  # two values
            ([], [1.0, 2.0], False),  # an empty group
            ([1.0, math.nan], [1.0, 2.0], False),  # not finite
        ]:
            t, p = stats.ttest(a, b, paired=paired)
            assert math.isnan(t) and math.isnan(p), (a, b, paired)
    with pytest.raises(ValueError):
        stats.ttest([1.0, 2.0], [1.0, 2.0, 3.0], paired=True)


def test_significant_at_99_percent():
    assert stats.significant(0.009)
    assert not stats.significant(0.01)  # p must be below 1 - 0.99 = 0.01
    assert not stats.significant(0.011)
    assert not stats.significant(math.nan)
    assert stats.significant(0.04, level=0.95)
    assert stats.confidence(0.04) == pytest.approx(96.0)


def _rec(world, mode, run, t, c, outcome="goal", seed=None):
    return {
        "world": world,
        "mode": mode,
        "run": run,
        "seed": run if seed is None else seed,
        "t": t,
        "c": c,
        "outcome": outcome,
        "limit": 900.0,
        "robot": "r0",
        "path": [],
    }


def test_world_summary_ten_runs_unpaired():
    idio_t, idio_c = [100, 120, 140, 160, 180], [1, 0, 2, 1, 1]
    rl_t, rl_c = [200, 300, 400, 900, 900], [2, 3, 1, 0, 5]
    rl_out = ["goal", "goal", "goal", "timeout", "timeout"]
    idio = enumerate(zip(idio_t, idio_c, strict=True))
    recs = [_rec("s1", "idiotypic", k, t, c) for k, (t, c) in idio]
    recs += [
        _rec("s1", "rl", k, t, c, o, seed=100 + k)
        for k, (t, c, o) in enumerate(zip(rl_t, rl_c, rl_out, strict=True))
    ]
    recs += [_rec("s2", "rl", 0, 5.0, 5)]  # another world: ignored
    s = stats.world_summary(recs, "s1")
    # mean t = (700 + 2700) / 10 = 340, mean c = (5 + 11) / 10 = 1.6, sigma = 340 / 1.6 = 212.5
    assert s["n"] == 10 and not s["paired"] and s["n_pairs"] is None
    assert s["sigma"] == pytest.approx(212.5)
    # phi idio = (100 + 212.5) / 2, (120 + 0) / 2, (140 + 425) / 2, (160 + 212.5) / 2,
    #   (180 + 212.5) / 2 = 156.25, 60, 282.5, 186.25, 196.25; mean 881.25 / 5 = 176.25
    # phi rl = (200 + 425) / 2, (300 + 637.5) / 2, (400 + 212.5) / 2, (900 + 0) / 2,
    #   (900 + 1062.5) / 2 = 312.5, 468.75, 306.25, 450, 981.25; mean 2518.75 / 5 = 503.75
    # world mean phi = 3400 / 10 = 340 (= mean t, always: (mean t + sigma mean c) / 2)
    i, r = s["idiotypic"], s["rl"]
    assert [i["n"], i["t"], i["c"], i["phi"]] == pytest.approx([5, 140, 1.0, 176.25])
    assert [r["n"], r["t"], r["c"], r["phi"]] == pytest.approx([5, 540, 2.2, 503.75])
    # good (phi < 340): all 5 idio, rl 312.5 and 306.25 -> 100 %, 40 %
    # bad: ceil(10% of 10) = 1 worst -> rl 981.25 -> 0 %, 20 %; fails: rl 2 of 5 = 40 %
    assert (i["G"], i["B"], i["F"]) == (pytest.approx(100), 0, 0)
    assert (r["G"], r["B"], r["F"]) == (pytest.approx(40), pytest.approx(20), pytest.approx(40))
    # the unpaired tests are Student's over the two modes' values
    t_hand, p_hand = scipy.stats.ttest_ind(idio_t, rl_t, equal_var=True)
    assert s["t_stat"]["t"] == pytest.approx(t_hand) and s["p"]["t"] == pytest.approx(p_hand)


def test_world_summary_pairs_s3_by_run_index():
    idio_t, rl_t = [100, 150, 120, 130], [200, 260, 210, 250]
    recs = [_rec("s3", "rl", k, t, k % 2, seed=7 * k) for k, t in enumerate(rl_t)]
    recs += [_rec("s3", "idiotypic", k, t, 1, seed=7 * k) for k, t in enumerate(idio_t)]
    recs.reverse()  # pairing is by run index, not by order
    s = stats.world_summary(recs, "s3")
    assert s["paired"] and s["n_pairs"] == 4
    # d = idio - rl = [-100, -110, -90, -120], mean -105; deviations [5, -5, 15, -15], SS = 500
    # sd = sqrt(500 / 3) = 12.9099; t = -105 / (12.9099 / 2) = -16.2665, df = 3
    t_hand = -105 / (math.sqrt(500 / 3) / 2)
    assert s["t_stat"]["t"] == pytest.approx(t_hand, rel=1e-12)
    assert s["p"]["t"] == pytest.approx(2 * scipy.stats.t.sf(abs(t_hand), 3), rel=1e-9)
    assert stats.significant(s["p"]["t"])
    # c: idio all 1, rl [0, 1, 0, 1] -> d = [1, 0, 1, 0], mean 0.5, sd = sqrt(1 / 3);
    # t = 0.5 / (sqrt(1/3) / 2) = sqrt(3) = 1.732
    assert s["t_stat"]["c"] == pytest.approx(math.sqrt(3))
    unpaired = stats.world_summary(recs, "s3", paired=False)
    assert unpaired["n_pairs"] is None and unpaired["t_stat"]["t"] != pytest.approx(t_hand)


def test_world_summary_rejects_bad_pairs_and_modes():
    recs = [_rec("s3", "idiotypic", 0, 100, 1, seed=1), _rec("s3", "rl", 0, 200, 1, seed=2)]
    with pytest.raises(ValueError, match="seeds"):
        stats.world_summary(recs, "s3")
    with pytest.raises(ValueError, match="modes"):
        stats.world_summary([_rec("s1", "greedy", 0, 1.0, 0)], "s1")
    with pytest.raises(ValueError, match="no run records"):
        stats.world_summary(recs, "s9")


def test_world_summary_with_one_mode_missing():
    recs = [_rec("s1", "idiotypic", k, 100.0 + k, 0) for k in range(3)]
    s = stats.world_summary(recs, "s1")
    assert s["rl"]["n"] == 0 and math.isnan(s["rl"]["t"]) and math.isnan(s["p"]["t"])
    assert s["idiotypic"]["t"] == pytest.approx(101.0)


def test_paper_table2_constant():
    assert stats.PAPER_TABLE2["s1"]["idiotypic"] == {
        "t": 176,
        "c": 2,
        "phi": 166,
        "G": 70,
        "B": 3,
        "F": 0,
    }
    assert stats.PAPER_TABLE2["s2"]["rl"]["B"] == 60
    assert stats.PAPER_TABLE2["s3"]["rl"] == {
        "t": 395,
        "c": 1,
        "phi": 322,
        "G": 37,
        "B": 37,
        "F": 7,
    }
    assert stats.PAPER_TABLE2["s3"]["significance"] == {"t": 100, "c": 56, "phi": 97}


def test_paper_table2_is_consistent_with_sigma_over_both_modes():
    # With sigma = mean t / mean c over all 60 runs, the world's mean phi is
    # (mean t + sigma mean c) / 2 = mean t; the paper's rounded means agree:
    # S1 (166 + 346) / 2 = 256 = (176 + 336) / 2, S2 411 = 411, S3 277.5 = 277.5
    for world in ("s1", "s2", "s3"):
        i, r = stats.PAPER_TABLE2[world]["idiotypic"], stats.PAPER_TABLE2[world]["rl"]
        assert (i["phi"] + r["phi"]) / 2 == (i["t"] + r["t"]) / 2
