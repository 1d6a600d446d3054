"""Calibration: the derived worlds, a small real ``zenstage calibrate``, ``zenstage analyze``."""

from __future__ import annotations

import json

import pytest
from conftest import WORLDS, run_cli
from zenstage.client.ltl.route import Route
from zenstage.client.stl import genome as genome_mod
from zenstage.server.sim import world as world_mod
from zenstage.tools.experiment import calibrate
from zenstage.tools.worldgen import derived as worldgen


def test_derived_worlds_are_what_worldgen_makes():
    for path, text in worldgen.derived().items():
        assert path.read_text(encoding="utf-8") == text, (
            f"{path}: run zenstage calibrate --make-worlds"
        )
    import cv2
    import numpy as np

    png = cv2.imread(str(worldgen.CAVE_PNG), cv2.IMREAD_GRAYSCALE)
    assert np.array_equal(png < 128, worldgen.cave_mask()), "cave.png: run --make-worlds"


@pytest.mark.slow
def test_the_cave_benchmark_is_100_laser_pioneers_on_free_floor():
    w = world_mod.load(str(worldgen.CAVE), 0)
    assert len(w.positions) == 100
    lasers = [m for m in w.of_kind["ranger"] if len(m.sensors) == 1]
    assert len(lasers) == 100 and all(m.sensors[0].samples == 180 for m in lasers)
    for name in w.robots:  # a first step forward: nobody starts against rock or a neighbour
        w.set_speed(name, 0.3, 0.0, 0.0)
    w.step()
    assert not w.drive.stall.any() and w.drive.collisions.sum() == 0


def test_the_mirror_world_is_the_training_world_the_other_way_round():
    a = world_mod.load(str(WORLDS / "training.world"), 0)
    b = world_mod.load(str(WORLDS / "training-mirror.world"), 0)
    ra, rb = Route(a), Route(b)
    xa, ya = a.poses[0, :2]
    xb, yb = b.poses[0, :2]
    assert xb == pytest.approx(1.5 - xa) and yb == pytest.approx(ya)
    # the same way to the goal, mirrored: the route lengths agree to a grid cell or two
    assert rb.remaining(xb, yb) == pytest.approx(ra.remaining(xa, ya), abs=0.06)
    assert rb.remaining(1.5 - 1.25, 0.75) == pytest.approx(ra.remaining(1.25, 0.75), abs=0.06)


def test_the_pioneer_training_world_is_the_training_world_at_scale_k():
    a = world_mod.load(str(WORLDS / "training.world"), 0)
    p = world_mod.load(str(WORLDS / "calibration" / "training-pioneer.world"), 0)
    k = worldgen.PIONEER_SCALE
    assert tuple(p.poses[0]) == pytest.approx((a.poses[0, 0] * k, a.poses[0, 1] * k, a.poses[0, 2]))
    bx, by = (b - c for b, c in zip(p.bounds()[2:], p.bounds()[:2], strict=True))
    ax, ay = (b - c for b, c in zip(a.bounds()[2:], a.bounds()[:2], strict=True))
    assert bx == pytest.approx(ax * k, rel=0.02) and by == pytest.approx(ay * k, rel=0.02)
    assert list(p.robots) == ["r0"] and p.robots["r0"].entity.declared == "p3dx"


@pytest.fixture(scope="module")
def small_calibration(tmp_path_factory):
    out = tmp_path_factory.mktemp("cal")
    args = ["calibrate", "--runs", "1", "--limit", "15", "--step", "sensing", "--out", str(out)]
    r = run_cli(*args, "--workers", "1", timeout=300)
    return out, r, args


@pytest.mark.slow
def test_a_small_calibration_runs_every_candidate_and_says_what_it_chose(small_calibration):
    out, r, _ = small_calibration
    assert r.returncode == 0, r.stderr
    recs = [json.loads(ln) for ln in (out / "runs.jsonl").read_text().splitlines()]
    # the e-puck's reference (2 modes) and each of the genome's sets alone (RL) in each e-puck
    # world, and 5 sensing candidates x 3 Pioneer worlds x 2 modes (no set reaches the goal in
    # 15 s: none is competent, so none runs alone on the Pioneer under the chosen constants)
    n_sets = genome_mod.read(calibrate.GENOME).n
    ne, nw = len(calibrate.EPUCK_WORLDS), len(calibrate.WORLDS)
    assert len(recs) == ne * (2 + n_sets) + len(calibrate.SENSING) * nw * 2
    assert {(r["step"], r["candidate"]) for r in recs} == {
        ("reference", "epuck"),
        *(("sets-alone", f"set-{k}") for k in range(n_sets)),
        *(("sensing", c) for c in calibrate.SENSING),
    }
    assert all("diag" in r and 0.0 <= r["progress"] <= 1.0 for r in recs)
    assert all(r["limit"] == 15 and r["t"] <= 15.0 for r in recs)
    # paths relative to the project (the genome) or to OUT (the set files), never absolute
    assert {r["genome"] for r in recs} == {
        "genomes/epuck-evolved.txt",
        *(f"set-{k}.txt" for k in range(n_sets)),
    }
    assert (out / "set-0.txt").read_text().startswith("# set 0 of genomes/epuck-evolved.txt\n")
    md = (out / "calibration.md").read_text()
    assert "--genome genomes/epuck-evolved.txt " in md and str(out) not in md
    assert "## Step sensing" in md and "**(chosen)**" in md and "## Chosen" in md
    assert "## Each set alone" in md
    assert "calibrate: sensing: " in r.stdout
    assert "defaults.toml" in r.stdout.splitlines()[-1]
    for cand in calibrate.SENSING:
        assert (out / f"sensing-{cand}.toml").exists()
    assert "competent set alone on the Pioneer" in md and "(none)" in md


@pytest.mark.slow
def test_the_same_calibration_again_runs_nothing(small_calibration):
    out, _, args = small_calibration
    r = run_cli(*args, "--workers", "1", timeout=120)
    assert r.returncode == 0, r.stderr
    assert "calibrate: 0 runs" in r.stdout
    n_sets = genome_mod.read(calibrate.GENOME).n
    ne, nw = len(calibrate.EPUCK_WORLDS), len(calibrate.WORLDS)
    assert len((out / "runs.jsonl").read_text().splitlines()) == (
        ne * (2 + n_sets) + len(calibrate.SENSING) * nw * 2
    )


def test_a_changed_genome_in_the_same_file_runs_again(tmp_path):
    # a genome evolved again into the same file must not reuse the old genome's records
    import argparse

    from zenstage.tools.jobs.executors import Executor

    args = argparse.Namespace(runs=1, seed=1000, limit=5.0)
    genome = tmp_path / "g.txt"
    genome.write_text(calibrate.GENOME.read_text())
    first = calibrate.Calibration(args, tmp_path, Executor())
    first.reference(str(genome))
    n = 2 * len(calibrate.EPUCK_WORLDS)  # both modes in each e-puck world
    assert first.ran == n
    again = calibrate.Calibration(args, tmp_path, Executor())
    again.reference(str(genome))
    assert again.ran == 0  # the same content: kept
    g = genome_mod.read(genome)
    genome_mod.write(genome, g.sets, "evolved again")  # other bytes in the same file
    changed = calibrate.Calibration(args, tmp_path, Executor())
    recs = changed.reference(str(genome))
    assert changed.ran == n and len(recs) == n
    assert len({r["genome_sha"] for r in recs}) == 1 and recs[0]["version"]


def test_a_competent_set_runs_alone_on_the_pioneer_under_the_chosen_constants(tmp_path):
    import argparse
    import dataclasses

    from zenstage.tools.jobs.executors import Executor

    args = argparse.Namespace(runs=1, seed=1000, limit=5.0)
    cal = calibrate.Calibration(args, tmp_path, Executor())
    g = genome_mod.read(calibrate.GENOME)
    genome_mod.write(tmp_path / "set-1.txt", [dataclasses.replace(g.sets[1], index=0)], "set 1")
    # set 1 reached the goal in 1 of 2 runs (competent: half), set 0 in 0 of 1
    alone = [
        {"candidate": "set-0", "outcome": "timeout"},
        {"candidate": "set-1", "outcome": "goal"},
        {"candidate": "set-1", "outcome": "timeout"},
    ]
    chosen = calibrate.merged(calibrate.PAPER, {"pioneer": {"sonar_sides": "axle"}})
    recs = cal.transfer_alone(str(calibrate.GENOME), alone, chosen)
    assert len(recs) == len(calibrate.WORLDS)
    assert {r["candidate"] for r in recs} == {"set-1"}
    assert all(r["platform"] == "pioneer" and r["mode"] == "rl" for r in recs)
    assert all(r["genome"] == "set-1.txt" for r in recs)  # relative to OUT, which holds it
    assert 'sonar_sides = "axle"' in (tmp_path / "transfer-alone.toml").read_text()
    text = "\n".join(cal.lines)
    assert "(1)" in text and "| 1 | " in text
    assert len({r["params_sha"] for r in recs}) == 1


@pytest.mark.slow
def test_analyze_prints_the_diagnostics_per_world_and_mode(small_calibration):
    out, _, _ = small_calibration
    r = run_cli("analyze", str(out / "runs.jsonl"))
    assert r.returncode == 0, r.stderr
    for world in ("training-pioneer", "clutter", "training"):
        assert f"| {world} | idiotypic |" in r.stdout and f"| {world} | rl |" in r.stdout
    assert "switches/min" in r.stdout and "obst R" in r.stdout


@pytest.mark.slow
def test_analyze_bad_input_is_one_line(tmp_path):
    r = run_cli("analyze", str(tmp_path / "none.jsonl"))
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "no such file" in r.stderr
    bad = tmp_path / "bad.jsonl"
    bad.write_text('{"world": "s1", "mode": "rl", "outcome": "goal"}\nnot json\n{}\n')
    r = run_cli("analyze", str(bad))
    assert r.returncode == 2 and f"{bad}:2: not a JSON run record" in r.stderr
    assert "Traceback" not in r.stderr


@pytest.mark.slow
@pytest.mark.parametrize(
    "args, message",
    [
        (["--runs", "0"], "--runs must be >= 1"),
        (["--limit", "-3"], "--limit must be > 0 s"),
        (["--step", "nonsense"], "--step nonsense: unknown"),
        (["--genome", "missing.txt"], "missing.txt: no such file"),
    ],
)
def test_calibrate_bad_options_are_one_line(tmp_path, args, message):
    r = run_cli("calibrate", "--out", str(tmp_path / "c"), *args, timeout=60)
    assert r.returncode == 2 and message in r.stderr and "Traceback" not in r.stderr


def test_every_step_starts_from_the_papers_reading():
    # each knob a step turns starts at the paper's reading, except the network's constants,
    # which the paper does not give (they start at defaults.toml's)
    keys = {
        (s, k)
        for st in calibrate.STEPS
        for c in st.candidates
        for s, kv in c.values.items()
        for k in kv
    }
    paper = {(s, k) for s, kv in calibrate.PAPER.items() for k in kv}
    assert keys - paper == {("pioneer", "similarity_tau"), ("idiotypic", "k1"), ("idiotypic", "b")}


def test_the_pioneer_arena_is_the_open_room_at_scale_k():
    e = world_mod.load(str(worldgen.OPEN), 0)
    p = world_mod.load(str(worldgen.OPEN_PIONEER), 0)
    k = worldgen.PIONEER_SCALE
    bx, by = (b - c for b, c in zip(p.bounds()[2:], p.bounds()[:2], strict=True))
    ax, ay = (b - c for b, c in zip(e.bounds()[2:], e.bounds()[:2], strict=True))
    assert bx == pytest.approx(ax * k, rel=0.02) and by == pytest.approx(ay * k, rel=0.02)
    assert list(p.robots) == ["r0"] and p.robots["r0"].entity.declared == "p3dx"
    assert p.place_clearance == pytest.approx(e.place_clearance * k)
    for seed in (1000, 1001):  # every seeded layout reachable by the Pioneer
        p.reset(seed)
        assert Route(p).remaining(*map(float, p.poses[0, :2])) < 40.0
    assert set(calibrate.WORLDS) == {"training-pioneer", "clutter", "open-pioneer"}
