"""The experiment's outputs from synthetic run records: Table 2 (md, csv), box plots, trails."""

from __future__ import annotations

import csv
import json
import math

import matplotlib.image as mpimg
import numpy as np
import pytest
from conftest import WORLDS
from zenstage.tools.experiment import report, stats

RUNS = 8  # per world and mode (the paper has 30)
MIN_PNG_BYTES = 10_000


def _path(rng: np.random.Generator, start: tuple[float, float], n: int, yaw: bool) -> list:
    """A wandering path of n poses from start, inside a 10 m square."""
    xy = np.array(start) + np.cumsum(rng.normal(0, 0.15, (n, 2)), axis=0)
    xy = np.clip(xy, 0.5, 7.5)
    heading = np.arctan2(np.gradient(xy[:, 1]), np.gradient(xy[:, 0]))
    return np.column_stack([xy, heading]).tolist() if yaw else xy.tolist()


def _records(world: str, paired: bool, rl_fails: int = 2, yaw: bool = True) -> list[dict]:
    rng = np.random.default_rng(len(world) * 17 + ord(world[-1]))
    out = []
    for mode, mean_t in (("idiotypic", 170.0), ("rl", 340.0)):
        for k in range(RUNS):
            fail = mode == "rl" and k >= RUNS - rl_fails
            seed = 1000 + k if paired else (1000 if mode == "idiotypic" else 2000) + k
            out.append(
                {
                    "world": world,
                    "world_file": f"worlds/{world}.world",
                    "platform": "pioneer",
                    "mode": mode,
                    "run": k,
                    "seed": seed,
                    "t": 900.0 if fail else float(rng.normal(mean_t, 40)),
                    "c": int(rng.integers(0, 5)),
                    "outcome": "timeout" if fail else "goal",
                    "limit": 900.0,
                    "robot": "r0",
                    "path": _path(rng, (1.5, 1.0), 200, yaw),
                }
            )
    return out


@pytest.fixture
def records() -> list[dict]:
    return _records("s1", paired=False) + _records("s3", paired=True)


@pytest.fixture
def world_files() -> dict[str, str]:
    return {w: str(WORLDS / f"{w}.world") for w in ("s1", "s3", "training")}


def _png_ok(path) -> np.ndarray:
    assert path.exists() and path.stat().st_size > MIN_PNG_BYTES, path
    img = mpimg.imread(path)
    assert img.ndim == 3 and img.shape[2] in (3, 4)
    assert img[..., :3].std() > 0.05  # not a blank canvas
    return img


def test_table_md_has_ours_beside_the_papers(records, tmp_path):
    md, csv_path = report.write_table(records, tmp_path / "out")
    assert md == tmp_path / "out" / "table2.md" and csv_path.name == "table2.csv"
    text = md.read_text()
    rows = {line.split(" | ")[0].lstrip("| "): line for line in text.splitlines()}
    assert {"S1", "S3"} <= rows.keys() and "S2" not in rows
    s1 = [r for r in records if r["world"] == "s1"]
    t_idio = np.mean([r["t"] for r in s1 if r["mode"] == "idiotypic"])
    t_rl = np.mean([r["t"] for r in s1 if r["mode"] == "rl"])
    assert f"{t_idio:.1f} / 176" in rows["S1"] and f"{t_rl:.1f} / 336" in rows["S1"]
    # the paper's other S1 numbers: c 2 / 4, phi 166 / 346, G 70 / 47, B 3 / 30, F 0 / 17
    for paper in ("/ 166", "/ 346", "/ 70", "/ 47", "/ 30", "/ 17"):
        assert paper in rows["S1"], paper
    # fails: 2 of 8 rl runs = 25 %; S3's paper phi 233 / 322 and significance 100 / 56 / 97
    assert "25 / 17" in rows["S1"]
    assert "/ 233" in rows["S3"] and "/ 322" in rows["S3"] and "/ 56" in rows["S3"]
    s = stats.world_summary(records, "s3")
    assert f"{s['sigma']:.1f}" in rows["S3"]
    assert f"(p={s['p']['t']:.2g})" in rows["S3"]
    assert "σ_i" in text and "Paired by run index" in text  # the legend
    header = next(line for line in text.splitlines() if line.startswith("| World"))
    assert header.count("|") - 1 == 2 + 3 + 2 * 6 + 1


def test_table_csv_rows(records, tmp_path):
    _, csv_path = report.write_table(records + _records("training", paired=False), tmp_path)
    with open(csv_path, newline="") as f:
        rows = list(csv.DictReader(f))
    keys = [(r["world"], r["mode"], r["source"]) for r in rows]
    assert len(keys) == 3 * 2 * 2 and len(set(keys)) == len(keys)
    assert {k[0] for k in keys} == {"s1", "s3", "training"}
    by = {(r["world"], r["mode"], r["source"]): r for r in rows}
    paper = by["s1", "idiotypic", "paper"]
    assert float(paper["t_mean_s"]) == 176 and float(paper["bad_pct"]) == 3
    assert float(paper["sig_c_pct"]) == 96 and paper["p_t"] == "" and paper["n"] == "30"
    assert float(by["s3", "rl", "paper"]["phi_mean_s"]) == 322
    assert by["s3", "rl", "paper"]["paired"] == "1" and by["s1", "rl", "paper"]["paired"] == "0"
    ours = by["s1", "rl", "ours"]
    s = stats.world_summary(records, "s1")
    assert float(ours["t_mean_s"]) == pytest.approx(s["rl"]["t"])
    assert float(ours["fail_pct"]) == pytest.approx(25.0)
    assert float(ours["p_phi"]) == pytest.approx(s["p"]["phi"])
    assert float(ours["sig_phi_pct"]) == pytest.approx(100 * (1 - s["p"]["phi"]))
    assert int(ours["n"]) == RUNS and ours["paired"] == "0"
    assert by["s3", "idiotypic", "ours"]["paired"] == "1"
    # the training world is not in the paper: its paper rows have empty numbers
    tr = by["training", "idiotypic", "paper"]
    assert all(tr[k] == "" for k in report.CSV_FIELDS[3:])
    assert float(by["training", "idiotypic", "ours"]["t_mean_s"]) > 0


def test_table_md_world_not_in_paper(records, tmp_path):
    md, _ = report.write_table(records + _records("training", paired=False), tmp_path)
    row = next(line for line in md.read_text().splitlines() if line.startswith("| TRAINING"))
    assert row.count("/ –") == 1 + 3 + 12  # n, three significances, twelve mode columns


def test_boxplots_png(records, tmp_path):
    out = report.write_boxplots(records, tmp_path / "figs" / "boxplots.png")
    img = _png_ok(out)
    assert img.shape[1] > img.shape[0] * 0.8  # two world columns, two rows


@pytest.mark.slow
def test_trails_one_png_per_world_with_a_file(records, world_files, tmp_path):
    recs = records + _records("training", paired=False, yaw=False)
    recs += _records("elsewhere", paired=False)  # no world file: skipped
    paths = report.write_trails(recs, world_files, tmp_path)
    assert [p.name for p in paths] == ["trails-s1.png", "trails-s3.png", "trails-training.png"]
    for p in paths:
        img = _png_ok(p)
        assert img.shape[1] > img.shape[0]  # two panels side by side


def test_trail_pair_is_lowest_common_run_index():
    recs = [
        {"mode": "idiotypic", "run": 0},
        {"mode": "idiotypic", "run": 2},
        {"mode": "idiotypic", "run": 1},
        {"mode": "rl", "run": 2},
        {"mode": "rl", "run": 1},
    ]
    pair = report.trail_pair(recs)
    assert pair["idiotypic"]["run"] == 1 and pair["rl"]["run"] == 1
    pair = report.trail_pair([{"mode": "idiotypic", "run": 3}, {"mode": "idiotypic", "run": 2}])
    assert pair["idiotypic"]["run"] == 2 and pair["rl"] is None


@pytest.mark.slow
def test_write_report_from_jsonl(records, world_files, tmp_path):
    runs = tmp_path / "runs.jsonl"
    runs.write_text("".join(json.dumps(r) + "\n" for r in records) + "\n")
    loaded = report.read_records(runs)
    assert len(loaded) == len(records)
    paths = report.write_report(loaded, world_files, tmp_path / "out")
    assert {p.name for p in paths} == {
        "table2.md",
        "table2.csv",
        "boxplots.png",
        "trails-s1.png",
        "trails-s3.png",
    }
    assert all(p.exists() for p in paths)
    assert not math.isnan(stats.world_summary(loaded, "s3")["p"]["t"])
