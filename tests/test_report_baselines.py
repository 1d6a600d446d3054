"""Table 2, the box plots, the trails and the experiment's jobs with the baselines (issue 23):
four modes, idiotypic tested against each of rl, single and random; synthetic records."""

from __future__ import annotations

import argparse
import csv
import math

import matplotlib.image as mpimg
import numpy as np
import pytest
import scipy.stats
from conftest import WORLDS, run_cli
from zenstage.tools.experiment import report, stats
from zenstage.tools.experiment import transfer as experiment

MODES = ("idiotypic", "rl", "single", "random")
RUNS = 6
#: Mean task time per mode (s) of the synthetic runs.
MEAN_T = {"idiotypic": 170.0, "rl": 340.0, "single": 260.0, "random": 520.0}


def _records(world: str, paired: bool, modes=MODES) -> list[dict]:
    rng = np.random.default_rng(len(world) * 31 + ord(world[-1]))
    out = []
    for n, mode in enumerate(modes):
        for k in range(RUNS):
            fail = mode == "random" and k == RUNS - 1
            seed = 1000 + k if paired else 1000 * (n + 1) + k
            xy = np.array([1.5, 1.0]) + np.cumsum(rng.normal(0, 0.15, (50, 2)), axis=0)
            out.append(
                {
                    "world": world, "world_file": f"worlds/{world}.world", "platform": "pioneer",
                    "mode": mode, "run": k, "seed": seed,
                    "t": 900.0 if fail else float(rng.normal(MEAN_T[mode], 30)),
                    "c": int(rng.integers(0, 4)), "outcome": "timeout" if fail else "goal",
                    "limit": 900.0, "robot": "r0",
                    "path": np.column_stack([xy.clip(0.5, 7.5), np.zeros(50)]).tolist(),
                }
            )  # fmt: skip
    return out


@pytest.fixture
def records() -> list[dict]:
    return _records("s1", paired=False) + _records("s3", paired=True)


def _values(rs: list[dict], mode: str, key: str) -> np.ndarray:
    return np.array([float(r[key]) for r in rs if r["mode"] == mode])


def test_world_summary_four_modes_the_papers_bar_and_a_test_per_baseline(records):
    s1 = [r for r in records if r["world"] == "s1"]
    s = stats.world_summary(records, "s1")
    t, c = np.array([r["t"] for r in s1]), np.array([r["c"] for r in s1])
    paper = np.array([r["mode"] in ("idiotypic", "rl") for r in s1])
    # sigma from the paper's two modes: the baselines are judged by their bar, not moving it
    assert s["n"] == 4 * RUNS and s["sigma"] == pytest.approx(t[paper].mean() / c[paper].mean())
    ph = (t + s["sigma"] * c) / 2
    for m in MODES:
        sel = np.array([r["mode"] == m for r in s1])
        assert s[m]["n"] == RUNS
        assert s[m]["t"] == pytest.approx(t[sel].mean()) and s[m]["phi"] == pytest.approx(
            ph[sel].mean()
        )
    assert s["random"]["F"] == pytest.approx(100 / RUNS)
    # the bars from the 12 idiotypic and rl runs: good below their mean phi, bad at or above
    # their ceil(10% of 12) = 2nd highest phi; a baseline's run is good or bad by that bar
    ref = np.sort(ph[paper])
    for m in MODES:
        sel = np.array([r["mode"] == m for r in s1])
        assert s[m]["G"] == pytest.approx(100 * (ph[sel] < ref.mean()).mean())
        assert s[m]["B"] == pytest.approx(100 * (ph[sel] >= ref[-2]).mean())
    assert sum(s[m]["B"] * RUNS / 100 for m in ("idiotypic", "rl")) == pytest.approx(2)
    # the paper's figures do not move when the baselines are added
    two = stats.world_summary([r for r in records if r["mode"] in ("idiotypic", "rl")], "s1")
    for m in ("idiotypic", "rl"):
        assert {k: two[m][k] for k in ("t", "c", "phi", "G", "B", "F")} == pytest.approx(
            {k: s[m][k] for k in ("t", "c", "phi", "G", "B", "F")}
        )
    assert set(s["tests"]) == {"rl", "single", "random"}
    for m in ("rl", "single", "random"):
        for k in ("t", "c"):
            want = scipy.stats.ttest_ind(_values(s1, "idiotypic", k), _values(s1, m, k))
            assert s["tests"][m]["p"][k] == pytest.approx(want.pvalue)
            assert s["tests"][m]["t_stat"][k] == pytest.approx(want.statistic)
        assert s["tests"][m]["n_pairs"] is None
    assert s["p"] == s["tests"]["rl"]["p"]  # the paper's comparison, where it always was
    # S3 pairs by run index, for every baseline as for rl
    s3 = [r for r in records if r["world"] == "s3"]
    p3 = stats.world_summary(records, "s3")
    for m in ("rl", "single", "random"):
        want = scipy.stats.ttest_rel(_values(s3, "idiotypic", "t"), _values(s3, m, "t"))
        assert p3["tests"][m]["n_pairs"] == RUNS
        assert p3["tests"][m]["p"]["t"] == pytest.approx(want.pvalue)


def test_two_modes_give_the_papers_figures_whatever_else_is_defined():
    two = _records("s1", paired=False, modes=("idiotypic", "rl"))
    s = stats.world_summary(two, "s1")
    assert s["single"]["n"] == 0 and math.isnan(s["tests"]["single"]["p"]["t"])
    t, c = _values(two, "idiotypic", "t"), _values(two, "rl", "t")
    assert s["p"]["t"] == pytest.approx(scipy.stats.ttest_ind(t, c).pvalue)


def test_table2_with_four_modes(records, tmp_path):
    md, csv_path = report.write_table(records, tmp_path)
    text = md.read_text()
    header = next(line for line in text.splitlines() if line.startswith("| World"))
    # World, n, 3 significances x 3 comparisons, 6 columns x 4 modes, sigma
    assert header.count("|") - 1 == 2 + 3 * 3 + 4 * 6 + 1
    assert "sig. t vs rl" in header and "sig. φ vs random" in header and "single t̄ (s)" in header
    row = next(line for line in text.splitlines() if line.startswith("| S1"))
    cells = [x.strip() for x in row.strip("|").split("|")]
    s = stats.world_summary(records, "s1")
    assert cells[1] == f"{RUNS}/{RUNS}/{RUNS}/{RUNS} / 30/30/–/–"
    assert cells[2].endswith(" / 100")  # vs rl: ours / the paper's
    p_single = s["tests"]["single"]["p"]["t"]
    star = "*" if stats.significant(p_single) else ""
    # ours only: the paper has no baseline
    assert cells[5] == f"{stats.confidence(p_single):.2f}{star} (p={p_single:.2g})"
    single_t = cells[2 + 9 + 2 * 6]
    assert single_t == f"{s['single']['t']:.1f}"
    assert "Baselines" in text and "paper's two modes" in text
    with open(csv_path, newline="") as f:
        rows = list(csv.DictReader(f))
    keys = [(r["world"], r["mode"], r["source"]) for r in rows]
    # ours for four modes, the paper's for two, in two worlds
    assert len(keys) == 2 * (4 + 2) and len(set(keys)) == len(keys)
    by = {k: r for k, r in zip(keys, rows, strict=True)}
    assert ("s1", "single", "paper") not in by
    single = by["s1", "single", "ours"]
    assert single["compared"] == "idiotypic vs single"
    assert float(single["p_t"]) == pytest.approx(p_single)
    assert float(single["t_mean_s"]) == pytest.approx(s["single"]["t"])
    assert by["s1", "idiotypic", "ours"]["compared"] == "idiotypic vs rl"
    assert by["s3", "random", "ours"]["paired"] == "1"
    assert float(by["s3", "random", "ours"]["p_t"]) == pytest.approx(
        stats.world_summary(records, "s3")["tests"]["random"]["p"]["t"]
    )


def test_table2_with_two_modes_keeps_the_papers_layout(tmp_path):
    md, _ = report.write_table(_records("s1", False, modes=("idiotypic", "rl")), tmp_path)
    text = md.read_text()
    header = next(line for line in text.splitlines() if line.startswith("| World"))
    assert header.count("|") - 1 == 2 + 3 + 2 * 6 + 1 and "vs" not in header
    assert "n (idio/rl)" in header and "Baselines" not in text


@pytest.mark.slow
def test_boxplots_and_trails_show_every_mode(records, tmp_path):
    box = report.write_boxplots(records, tmp_path / "boxplots.png")
    img = mpimg.imread(box)
    assert img.shape[1] > 1.5 * img.shape[0]  # four boxes a world: wider than for two
    pair = report.trail_pair([r for r in records if r["world"] == "s3"])
    assert list(pair) == list(MODES) and {r["run"] for r in pair.values()} == {0}
    files = {"s1": str(WORLDS / "s1.world")}
    (trails,) = report.write_trails(records, files, tmp_path)
    img = mpimg.imread(trails)
    assert img[..., :3].std() > 0.05 and img.shape[0] > 0.8 * img.shape[1]  # two rows


def test_trail_pair_without_a_run_index_common_to_all_modes():
    recs = [
        {"mode": "idiotypic", "run": 1},
        {"mode": "rl", "run": 1},
        {"mode": "random", "run": 4},
    ]
    pair = report.trail_pair(recs)
    assert list(pair) == ["idiotypic", "rl", "random"]
    assert [pair[m]["run"] for m in pair] == [1, 1, 4]


def _args(**kw) -> argparse.Namespace:
    base = dict(worlds=["s1"], runs=2, genome=str(experiment.GENOME), params=None, seed=5,
                limit=10.0, platform="pioneer")  # fmt: skip
    return argparse.Namespace(**{**base, **kw})


def test_experiment_runs_every_mode_by_default_and_modes_picks_a_subset():
    jobs = experiment.jobs_for(_args())
    assert [j.mode for j in jobs if j.run == 0] == list(MODES)
    assert len({j.seed for j in jobs if j.run == 0}) == 1  # one pair seed for all four modes
    assert all(j.fingerprint["mode"] == j.mode for j in jobs)
    sub = experiment.jobs_for(_args(modes=["random", "idiotypic", "random"]))
    assert [j.mode for j in sub] == ["idiotypic", "random"] * 2  # MODES' order, no repeats
    same = {j.key: j.fingerprint for j in jobs}
    assert all(same[j.key] == j.fingerprint for j in sub)  # a subset resumes the full run


@pytest.mark.slow
def test_experiment_refuses_an_unknown_mode_in_one_line(tmp_path):
    r = run_cli("experiment", "--worlds", "s1", "--modes", "rl", "greedy", "--out", str(tmp_path))
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert "--modes 'greedy' is not a mode; choose from idiotypic, rl, single, random" in r.stderr
