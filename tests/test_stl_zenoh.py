"""The same loop finishing S1 on the Pioneer and the training world on the e-puck over Zenoh
(real ``zenstage serve`` subprocesses), the ``zenstage run stl`` command, its errors, the bench."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from conftest import WORLDS, run_cli
from zenstage.client.stl import run as stl_run
from zenstage.proxies import PlayerClient
from zenstage.server.service.inprocess import InProcessTransport
from zenstage.server.sim import world as world_mod
from zenstage.tools.bench.stl import bench_stl
from zenstage.tools.jobs import procs

DATA = Path(__file__).resolve().parent / "data" / "stl"
LINE = re.compile(
    r"^stl: (?P<status>\w+) at (?P<t>\d+\.\d) s, (?P<c>\d+) collisions \((?P<rest>.*)\)$"
)
#: Seeds whose episodes end at the goal with the hand-written fixtures (same seed for the
#: server's noise and the controller's generator). S1 has no noise; the e-puck's IR has.
S1_SEED = 3
TRAINING_SEED = 16


@pytest.mark.slow
def test_cli_pioneer_finishes_s1_over_zenoh(tmp_path: Path):
    log = tmp_path / "s1.jsonl"
    with procs.server(str(WORLDS / "s1.world"), "--seed", str(S1_SEED)) as (endpoint, _proc):
        r = run_cli(
            "run",
            "stl",
            "--genome",
            str(DATA / "pioneer-s1.genome"),
            "--platform",
            "pioneer",
            "--mode",
            "idiotypic",
            "--connect",
            endpoint,
            "--seed",
            str(S1_SEED),
            "--log",
            str(log),
            "--params",
            str(DATA / "fixture.toml"),
            timeout=120,
        )
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert len(lines) == 1, r.stdout
    m = LINE.match(lines[0])
    assert m, lines[0]
    assert m["status"] == "goal"
    t, c = float(m["t"]), int(m["c"])
    assert 0 < t < 900
    assert f"pioneer r0, idiotypic, seed {S1_SEED}" in m["rest"]
    cycles = [json.loads(x) for x in log.read_text().splitlines()]
    assert len(cycles) == round(t / 0.1)
    first, last = cycles[0], cycles[-1]
    assert set(first) >= {"t", "pose", "antigen", "antibody", "wheels", "P"}
    assert first["pose"] == pytest.approx([1.5, 1.0, 1.5708], abs=1e-4)
    assert first["t"] == 0.0 and last["t"] == pytest.approx(t - 0.1)
    # the goal zone is the alcove x -1.8..-0.4: the last logged pose is at its door or in it
    assert last["pose"][0] < 0.2
    # the same seed in-process: the same episode, collisions included
    w = world_mod.load(str(WORLDS / "s1.world"), S1_SEED)
    client = PlayerClient(transport=InProcessTransport(w), robot="r0")
    try:
        here = stl_run.run(
            DATA / "pioneer-s1.genome", "pioneer", "idiotypic", client=client, seed=S1_SEED,
            params=DATA / "fixture.toml",
        )  # fmt: skip
    finally:
        client.close()
    assert (here.status, round(here.task_time, 1), here.collisions) == ("goal", t, c)


@pytest.mark.slow
def test_epuck_finishes_training_world_over_zenoh():
    with procs.server(str(WORLDS / "training.world"), "--seed", str(TRAINING_SEED)) as (
        endpoint,
        _proc,
    ):
        out = stl_run.run(
            DATA / "epuck-training.genome",
            "epuck",
            "idiotypic",
            connect=endpoint,
            robot="r0",
            seed=TRAINING_SEED,
        )
    assert out.status == "goal", out.line()
    assert 0 < out.task_time < 900
    assert out.platform == "epuck" and out.cycles == round(out.task_time / 0.1)


def _cli_error(*extra: str) -> str:
    r = run_cli("run", "stl", *extra, "--connect", "tcp/127.0.0.1:9", "--timeout", "0.3")
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert r.stdout == ""
    err = r.stderr.strip()
    assert "\n" not in err and "Traceback" not in err, r.stderr
    return err


def test_cli_bad_genome_is_one_line_with_file_and_line(tmp_path: Path):
    g = tmp_path / "bad.genome"
    g.write_text("set 0 100 1\n0 2 537 80 51 2 37 76\n")
    err = _cli_error("--genome", str(g), "--platform", "pioneer")
    assert err.startswith(f"zenstage run stl: {g}:2: expected a behaviour line of 9 numbers")


def test_cli_bad_params_names_the_key(tmp_path: Path):
    p = tmp_path / "p.toml"
    p.write_text("[idiotypic]\nk1 = 0.1\nk7 = 2\n")
    err = _cli_error(
        "--genome", str(DATA / "pioneer-s1.genome"), "--platform", "pioneer", "--params", str(p)
    )
    assert err.startswith(f'zenstage run stl: {p}:3: unknown parameter "idiotypic.k7"')
    p.write_text("[pioneer]\nzeta = 'fast'\n")
    err = _cli_error(
        "--genome", str(DATA / "pioneer-s1.genome"), "--platform", "pioneer", "--params", str(p)
    )
    assert "pioneer.zeta must be a number" in err


@pytest.mark.slow
def test_cli_usage_errors_and_no_server():
    assert "--genome" in _cli_error("--platform", "pioneer")
    assert "invalid choice: 'khepera'" in _cli_error(
        "--genome", str(DATA / "pioneer-s1.genome"), "--platform", "khepera"
    )
    err = _cli_error("--genome", str(DATA / "pioneer-s1.genome"), "--platform", "pioneer")
    assert "no zenstage server at tcp/127.0.0.1:9" in err


def test_bench_stl_reports_the_ratio():
    out = bench_stl(cycles=300, steps=300)
    assert out["world"] == "s1.world" and out["platform"] == "pioneer"
    assert out["step_cpu_s"] > 0
    for mode in ("idiotypic", "rl"):
        m = out["modes"][mode]
        assert m["cycles"] == 300
        assert 0 < m["controller_cpu_per_cycle_s"] < out["step_cpu_s"]
        assert m["ratio_to_step"] == pytest.approx(
            m["controller_cpu_per_cycle_s"] / out["step_cpu_s"]
        )
    assert out["target_ratio"] == 0.10
    worst = max(out["modes"][m]["ratio_to_step"] for m in ("idiotypic", "rl"))
    assert out["ratio_to_step"] == worst
    assert out["within_target"] is (worst <= 0.10)
    json.dumps(out)


def test_cli_unwritable_log(tmp_path: Path):
    err = _cli_error(
        "--genome",
        str(DATA / "pioneer-s1.genome"),
        "--platform",
        "pioneer",
        "--log",
        str(tmp_path / "no" / "such" / "dir.jsonl"),
    )
    assert "--log must be in an existing folder" in err and "dir.jsonl" in err


@pytest.mark.slow
def test_cli_platform_mismatch_and_steps(tmp_path: Path):
    with procs.server(str(WORLDS / "s1.world")) as (endpoint, _proc):
        r = run_cli(
            "run",
            "stl",
            "--genome",
            str(DATA / "epuck-training.genome"),
            "--platform",
            "epuck",
            "--connect",
            endpoint,
        )
        assert r.returncode == 2
        assert r.stderr.strip().startswith("zenstage run stl: robot r0 has no diffwheels:0")
        r = run_cli(
            "run",
            "stl",
            "--genome",
            str(DATA / "pioneer-s1.genome"),
            "--platform",
            "pioneer",
            "--mode",
            "rl",
            "--connect",
            endpoint,
            "--steps",
            "20",
        )
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("stl: stopped at 2.0 s, ")
    assert "(pioneer r0, rl, seed 0, 20 cycles" in r.stdout
