"""Generated test worlds (``zenstage worldgen``) and the experiment on a suite of them.

Real files, real world loads: a generated maze and arena load, reach their goal
(client/ltl/route.py) and repeat byte for byte from their seed; a maze's markers face the robot
that comes to their door and hide from the room after it; the bundled suite (worlds/suite/) is
what its commands make; the suite experiment pairs seeds across modes; bad input is one line,
exit 2. The seeds used here are not the suite's: nothing but the byte comparison and loading
touches the suite.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
from conftest import ROOT, WORLDS, run_cli
from zenstage.client.ltl.route import Route
from zenstage.server.sim import world as world_mod
from zenstage.tools.experiment import stats, suite
from zenstage.tools.experiment import transfer as experiment
from zenstage.tools.worldgen import families

SUITE = WORLDS / "suite"
#: The suite's commands as worlds/suite/README.md gives them: family, first seed, count.
SUITE_COMMANDS = (("maze", 5000, 10), ("arena", 6000, 10))
PIONEER = str(ROOT / "tests" / "data" / "stl" / "pioneer-s1.genome")
#: Seeds for these tests, away from the suite's.
MAZE_SEED, ARENA_SEED = 77, 78


@pytest.fixture(scope="module")
def made(tmp_path_factory) -> dict[str, Path]:
    """A generated maze and arena (each made twice, into two files) and the folder."""
    out = tmp_path_factory.mktemp("gen")
    paths = {}
    for family, seed in (("maze", MAZE_SEED), ("arena", ARENA_SEED)):
        r = run_cli("worldgen", "--family", family, "--seed", str(seed), "--out", str(out))
        assert r.returncode == 0, r.stderr
        p = out / families.file_name(family, 0)
        assert r.stdout.strip() == f"wrote {p}"
        paths[family] = p
    paths["dir"] = out
    return paths


def _check_common(path: Path, seed: int, family: str) -> world_mod.World:
    text = path.read_text()
    assert f"family {family}, seed {seed}" in text
    shown = path.parent.resolve().as_posix()
    assert f"zenstage worldgen --family {family} --seed {seed} --out {shown}`" in text
    w = world_mod.load(str(path), 0)
    assert not w.wf.warnings, w.wf.warnings
    assert (w.quit_time, w.interval_sim, w.resolution) == (900, 0.1, 0.02)
    assert list(w.robots) == ["r0"] and w.robots["r0"].size[:2].tolist() == [0.44, 0.38]
    for clearance in (0.0, families.PASS_CLEARANCE_M):
        dist = Route(w, clearance=clearance).remaining(*map(float, w.poses[0, :2]))
        assert math.isfinite(dist) and dist > 0.5
    # the same seed, the same bytes
    again = families.generate(family, seed, 1, path.parent)
    assert again == {path: text}
    return w


@pytest.mark.slow
def test_a_generated_maze_loads_reaches_its_goal_and_repeats(made):
    w = _check_common(made["maze"], MAZE_SEED, "maze")
    text = made["maze"].read_text()
    rooms = int(re.search(r"route rooms (\d+)", text).group(1))
    side = float(re.search(r"rooms ([\d.]+) x", text).group(1))
    assert families.ROUTE_ROOMS[0] <= rooms <= families.ROUTE_ROOMS[1]
    assert families.ROOM_SIZE_M[0] <= side <= families.ROOM_SIZE_M[1]
    markers = [m for m in w.models if re.fullmatch(r"m\d+", m.name)]
    assert len(markers) == rooms - 1 and all(m.color[:3] == (0.0, 0.0, 1.0) for m in markers)
    assert [g.name for g, _ in w.goals] == ["finish"]
    for wd in re.findall(r"([\d.]+) m wide", text):
        assert families.DOOR_WIDTH_M[0] <= float(wd) <= families.DOOR_WIDTH_M[1]
    walls = re.findall(
        r"^wall\( pose \[[^\]]*\] size \[ ([\d.]+) ([\d.]+) ([\d.]+) \] \)", text, re.M
    )
    assert len(walls) > 8  # the unnamed walls: 0.5 m high, 0.1 m thick
    assert all(h == "0.5" and "0.1" in (a, b) for a, b, h in walls)


def _blocked(p: np.ndarray, q: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """For rays p[i] -> q, whether an edge crosses one before it reaches q."""
    d = q - p
    a, e = edges[:, :2], edges[:, 2:] - edges[:, :2]
    den = d[:, None, 0] * e[None, :, 1] - d[:, None, 1] * e[None, :, 0]
    ap = a[None] - p[:, None]
    with np.errstate(all="ignore"):
        t = (ap[..., 0] * e[None, :, 1] - ap[..., 1] * e[None, :, 0]) / den
        u = (ap[..., 0] * d[:, None, 1] - ap[..., 1] * d[:, None, 0]) / den
    return ((np.abs(den) > 1e-12) & (t > 1e-9) & (t < 1 - 1e-6) & (u >= 0) & (u <= 1)).any(1)


@pytest.mark.slow
def test_a_mazes_markers_face_their_door_and_hide_from_the_room_after(made):
    """worlds/README.md's marker rule, by 2-D rays from a 0.1 m grid of camera positions in
    every room (0.2 m from its walls) to points just off each face of each marker."""
    text = made["maze"].read_text()
    s = float(re.search(r"rooms ([\d.]+) x", text).group(1))
    w = world_mod.load(str(made["maze"]))
    parts = w.static_parts
    x0, y0, x1, y1 = w.bounds()
    xs, ys = np.meshgrid(np.arange(x0 + 0.05, x1, 0.1), np.arange(y0 + 0.05, y1, 0.1))
    eyes = np.column_stack([xs.ravel(), ys.ravel()])
    fx, fy = np.mod(eyes[:, 0], s), np.mod(eyes[:, 1], s)
    eyes = eyes[(fx > 0.2) & (fx < s - 0.2) & (fy > 0.2) & (fy < s - 0.2)]
    room = np.floor(eyes / s).astype(int)
    checked = 0
    for k, part in enumerate(parts):
        m = w.models[part.model_index]
        if not re.fullmatch(r"m\d+", m.name):
            continue
        others = np.vstack([p.edges for j, p in enumerate(parts) if j != k])
        centre = part.edges[:, :2].mean(axis=0)
        seen = np.zeros(len(eyes), bool)
        for ax, ay, bx, by in part.edges:
            n = np.array([by - ay, ax - bx]) / math.hypot(bx - ax, by - ay)
            if np.dot([(ax + bx) / 2, (ay + by) / 2] - centre, n) < 0:
                n = -n
            for f in np.linspace(0.05, 0.95, 7):
                q = np.array([ax + f * (bx - ax), ay + f * (by - ay)]) + 1e-3 * n
                seen |= ~_blocked(eyes, q, others)
        before = tuple(np.floor(centre / s).astype(int))
        thin = 0 if np.ptp(part.edges[:, [0, 2]]) < np.ptp(part.edges[:, [1, 3]]) else 1
        line = round(centre[thin] / s)
        after = list(before)
        after[thin] = line - 1 if before[thin] == line else line
        rooms_seeing = {tuple(r) for r in room[seen]}
        assert before in rooms_seeing, f"{m.name} is not seen from its own room"
        assert tuple(after) not in rooms_seeing, f"{m.name} is seen from the room after its door"
        checked += 1
    assert checked == len([x for x in w.models if re.fullmatch(r"m\d+", x.name)]) >= 2


@pytest.mark.slow
def test_a_generated_arena_loads_lays_out_reaches_its_goal_and_repeats(made):
    w = _check_common(made["arena"], ARENA_SEED, "arena")
    text = made["arena"].read_text()
    n = int(re.search(r"obstacles (\d+):", text).group(1))
    assert families.OBSTACLES[0] <= n <= families.OBSTACLES[1]
    # every obstacle, the block and the robot are re-placed; the file's poses are seed 0's
    assert len(w.place_boxes) == n + 2 and w.place_clearance == 0.4
    block = w.by_name["block"]
    gx, gy, _ = w.global_pose(block)
    assert f'name "block" pose [ {families._n(round(gx, 3))} ' in text
    assert [g.name for g, _ in w.goals] == ["goal"] and block.color[:3] == (0.0, 0.0, 1.0)
    poses = set()
    for seed in (1, 2, 3):
        w.reset(seed)
        route = Route(w, clearance=families.PASS_CLEARANCE_M)
        assert math.isfinite(route.remaining(*map(float, w.poses[0, :2])))
        poses.add(tuple(np.round(w.global_pose(block)[:2], 3)))
    assert len(poses) == 3  # each seed its own layout


@pytest.mark.slow
def test_the_bundled_suite_is_what_its_commands_make():
    """worlds/suite/ never drifts from the generator (this remakes all 20 worlds, ~15 s)."""
    readme = (SUITE / "README.md").read_text()
    expected = {}
    for family, seed, count in SUITE_COMMANDS:
        cmd = families.command(family, seed, count, SUITE)
        assert cmd in readme
        expected.update(families.generate(family, seed, count, SUITE))
    assert sorted(SUITE.glob("*.world")) == sorted(expected)
    for path, text in expected.items():
        assert path.read_text() == text, f"{path.name} differs from `zenstage worldgen`"
    assert "seeds 5000-5009" in (ROOT / "README.md").read_text().replace("\n", " ")


def _suite_args(folder: Path, runs: int) -> argparse.Namespace:
    return argparse.Namespace(
        suite=str(folder),
        worlds=suite.world_files(folder),
        runs=runs,
        seed=0,
        genome=PIONEER,
        params=None,
        limit=None,
        platform="pioneer",
        modes=None,
    )


def test_suite_jobs_pair_each_seed_across_modes_and_spread_it_over_the_worlds():
    jobs = experiment.jobs_for(_suite_args(SUITE, 30))
    modes = {j.mode for j in jobs}
    assert {"idiotypic", "rl"} <= modes
    by_pair: dict[tuple[str, int], list] = {}
    for j in jobs:
        by_pair.setdefault((suite.family_of(j.world), j.run), []).append(j)
    assert sorted(by_pair) == [(f, k) for f in ("arena", "maze") for k in range(30)]
    seeds = set()
    for (fam, k), js in by_pair.items():
        assert sorted(j.mode for j in js) == sorted(modes)  # every mode once
        assert len({j.seed for j in js}) == 1 and len({j.world for j in js}) == 1
        assert js[0].world == f"{fam}-{k % 10:02d}"  # run k on world k mod 10: 3 a world
        assert js[0].seed == experiment.pair_seed(0, fam, k)
        assert js[0].world_file == f"worlds/suite/{js[0].world}.world"
        seeds.add(js[0].seed)
    assert len(seeds) == 60  # no two pairs share a seed
    assert len({j.key for j in jobs}) == len(jobs)


def test_the_suite_table_pools_a_family_and_pairs_by_pair_seed(tmp_path):
    recs = []
    for k in range(6):  # family maze: runs 0, 2, 4 on maze-00 and 1, 3, 5 on maze-01
        for mode, t in (("idiotypic", 100 + 10 * k + k * k), ("rl", 200 + 7 * k)):
            recs.append({"world": f"maze-{k % 2:02d}", "mode": mode, "run": k, "seed": 50 + k,
                         "t": float(t), "c": 0, "outcome": "goal"})  # fmt: skip
    md, cv = suite.write_table(recs, tmp_path)
    with open(cv) as f:
        rows = {(r["group"], r["mode"]): r for r in csv.DictReader(f)}
    idio = [r["t"] for r in recs if r["mode"] == "idiotypic"]
    rl = [r["t"] for r in recs if r["mode"] == "rl"]
    pooled = rows[("maze", "rl")]
    assert pooled["kind"] == "family" and pooled["worlds"] == "2" and pooled["n_pairs"] == "6"
    p = stats.ttest(idio, rl, paired=True)[1]
    assert float(pooled["p_t"]) == pytest.approx(p)
    assert float(pooled["t_mean_s"]) == pytest.approx(np.mean(rl))
    world = rows[("maze-01", "rl")]
    assert world["kind"] == "world" and world["n_pairs"] == "3"
    assert float(world["p_t"]) == pytest.approx(stats.ttest(idio[1::2], rl[1::2], paired=True)[1])
    text = md.read_text()
    assert text.index("**MAZE**") < text.index("| maze-00 |") < text.index("| maze-01 |")


@pytest.mark.slow
def test_a_tiny_suite_experiment_reports_per_family_and_world(made, tmp_path):
    """Two families of one world each (not the suite's), 2 pair seeds, 3 s runs."""
    folder = tmp_path / "mini"
    folder.mkdir()
    for family in ("maze", "arena"):  # their includes are absolute: they load from anywhere
        (folder / made[family].name).write_bytes(made[family].read_bytes())
    out = tmp_path / "res"
    r = run_cli(
        "experiment", "--suite", str(folder), "--runs", "2", "--limit", "3", "--genome", PIONEER,
        "--modes", "idiotypic", "rl", "--out", str(out), "--workers", "1", timeout=300,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    recs = [json.loads(x) for x in (out / "runs.jsonl").read_text().splitlines()]
    modes = {x["mode"] for x in recs}
    assert len(recs) == 2 * 2 * 2 and modes == {"idiotypic", "rl"}
    for fam in ("maze", "arena"):
        for k in range(2):
            pair = [x for x in recs if x["world"] == f"{fam}-00" and x["run"] == k]
            assert len(pair) == len(modes) and len({x["seed"] for x in pair}) == 1
    md = (out / "table2.md").read_text()
    assert "**MAZE**" in md and "**ARENA**" in md and "| maze-00 |" in md and "| arena-00 |" in md
    assert "paired by pair seed" in md
    for name in ("table2.csv", "boxplots.png", "trails-maze-00.png", "trails-arena-00.png"):
        assert (out / name).stat().st_size > 300, name
    assert "experiment: maze: idiotypic t" in r.stdout
    assert "experiment: arena: idiotypic t" in r.stdout


BAD = [
    ("worldgen", "--family", "maze", "--seed", "-1", "--out", "."),
    ("worldgen", "--family", "maze", "--seed", "1", "--out", "nowhere"),
    ("worldgen", "--family", "cave", "--seed", "1", "--out", "."),
    ("worldgen", "--family", "arena", "--seed", "x", "--out", "."),
    ("worldgen", "--family", "arena", "--seed", "1", "--count", "0", "--out", "."),
    ("worldgen", "--family", "maze", "--out", "."),
    ("worldgen", "--seed", "1", "--out", "."),
    ("worldgen", "--family", "maze", "--seed", "1"),
    ("experiment", "--suite", "nowhere"),
    ("experiment", "--suite", "."),  # no worlds in it
    ("experiment", "--suite", str(SUITE), "--worlds", "s1"),
]


@pytest.mark.slow
@pytest.mark.parametrize("args", BAD, ids=[" ".join(a[1:])[:50] for a in BAD])
def test_bad_input_is_one_line_and_exit_2(args, tmp_path):
    r = run_cli(*args, cwd=tmp_path)
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    err = r.stderr.strip()
    assert err and "\n" not in err and "Traceback" not in err, r.stderr
    assert not list(tmp_path.iterdir())  # nothing written


def test_worldgen_has_help():
    r = run_cli("worldgen", "--help")
    assert r.returncode == 0 and r.stdout.startswith("usage: zenstage worldgen")
    assert "--family" in r.stdout and "--count" in r.stdout
