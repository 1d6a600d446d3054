"""The transfer experiment end to end: real servers, Zenoh, runs.jsonl, the report, resume."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from pathlib import Path

import pytest
from conftest import ROOT, ZENSTAGE, run_cli
from zenstage.tools.experiment import transfer as experiment

pytestmark = pytest.mark.slow  # each runs the experiment end to end (servers, workers, runs)

PIONEER = str(ROOT / "tests" / "data" / "stl" / "pioneer-s1.genome")
EPUCK = str(ROOT / "tests" / "data" / "stl" / "epuck-training.genome")
TINY = ["--runs", "2", "--limit", "15", "--seed", "5"]


def _records(out: Path) -> list[dict]:
    return [json.loads(x) for x in (out / "runs.jsonl").read_text().splitlines() if x.strip()]


def test_tiny_experiment_writes_every_output(tmp_path):
    out = tmp_path / "res"
    r = run_cli(
        "experiment", "--worlds", "s1", "s3", *TINY, "--genome", PIONEER, "--out", str(out),
        "--workers", "2", timeout=300,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    recs = _records(out)
    assert len(recs) == 2 * 2 * 4  # worlds x runs x modes (all four by default)
    keys = {(x["world"], x["mode"], x["run"]) for x in recs}
    assert len(keys) == 16 and {x["mode"] for x in recs} == set(experiment.MODES)
    for x in recs:
        assert x["platform"] == "pioneer" and x["limit"] == 15.0
        assert x["outcome"] in ("goal", "timeout") and x["t"] <= 15.0
        assert len(x["path"]) >= 2 and len(x["path"][0]) == 3
        assert x["world_file"] == f"worlds/{x['world']}.world"
    # every mode of a pair shares the seed; in S3 the seed re-places the layout
    for w in ("s1", "s3"):
        for k in range(2):
            a = [x for x in recs if x["world"] == w and x["run"] == k]
            assert len({x["seed"] for x in a}) == 1
    assert {x["seed"] for x in recs if x["world"] == "s3"} != {
        x["seed"] for x in recs if x["world"] == "s1"
    }
    for name in ("table2.md", "table2.csv", "boxplots.png", "trails-s1.png", "trails-s3.png"):
        assert (out / name).stat().st_size > 500, name
    md = (out / "table2.md").read_text()
    assert "S1" in md and "S3" in md and "176" in md  # ours beside the paper's
    assert "sig. t vs single" in md and "random F %" in md  # the baselines beside them
    assert "experiment: s1: idiotypic t" in r.stdout and "p(t) vs random" in r.stdout


#: Runs long enough (simulated 120 s, some seconds of wall time) to be cut in the middle; the
#: paper's two modes (--modes) keep it to four runs.
RESUME = ["--runs", "2", "--limit", "120", "--seed", "5", "--modes", "idiotypic", "rl"]
#: Generous, for a loaded machine: the issue's bound is 2 s (measured figures: README); this
#: catches a hang, or a return of the 18 s an interrupt took before workers were stopped.
SIGINT_BOUND_S = 15.0


def test_interrupted_experiment_resumes_without_repeating_a_run(tmp_path):
    out = tmp_path / "res"
    cmd = [*ZENSTAGE, "experiment", "--worlds", "s1", *RESUME, "--genome", PIONEER]
    cmd += ["--out", str(out), "--workers", "2"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    runs = out / "runs.jsonl"
    deadline = time.monotonic() + 120
    while proc.poll() is None and time.monotonic() < deadline:
        if runs.exists() and runs.read_text().count("\n") >= 1:
            break
        time.sleep(0.05)
    t0 = time.monotonic()
    os.kill(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    took = time.monotonic() - t0
    print(f"SIGINT to exit: {took:.2f} s")
    assert proc.returncode == experiment.EXIT_INTERRUPTED, err
    assert "interrupted" in err and "Traceback" not in err
    assert took < SIGINT_BOUND_S
    first = _records(out)
    assert 1 <= len(first) < 4
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert f"{len(first)} of 4 runs already in" in r.stderr
    recs = _records(out)
    assert len(recs) == 4 and recs[: len(first)] == first
    assert len({(x["mode"], x["run"]) for x in recs}) == 4  # none repeated
    fp = recs[0]["fingerprint"]
    assert set(fp) == {"world", "genome", "params", "limit", "mode", "platform", "seed", "version"}
    # once complete, the same command runs nothing and rewrites the report
    again = run_cli(*cmd[3:], timeout=120)
    assert again.returncode == 0 and "4 of 4 runs already in" in again.stderr
    assert len(_records(out)) == 4
    _same_content_by_another_path_is_the_same_run(tmp_path, cmd)
    _anything_else_that_differs_is_refused(tmp_path, cmd)
    assert len(_records(out)) == 4


def _with(cmd: list[str], option: str, value: str) -> list[str]:
    """``cmd`` (after ``zenstage``) with ``option``'s value replaced, or the option added."""
    args = list(cmd[len(ZENSTAGE) :])
    if option in args:
        args[args.index(option) + 1] = value
    else:
        args += [option, value]
    return args


def _same_content_by_another_path_is_the_same_run(tmp_path: Path, cmd: list[str]) -> None:
    genome = tmp_path / "elsewhere" / "copy.genome"
    genome.parent.mkdir()
    genome.write_bytes(Path(PIONEER).read_bytes())
    r = run_cli(*_with(cmd, "--genome", str(genome)), timeout=120)
    assert r.returncode == 0 and "4 of 4 runs already in" in r.stderr, r.stderr
    wdir = tmp_path / "w"
    wdir.mkdir()
    for name in ("s1.world", "pioneer.inc", "map.inc"):
        (wdir / name).write_bytes((ROOT / "worlds" / name).read_bytes())
    r = run_cli(*_with(cmd, "--worlds", str(wdir / "s1.world")), timeout=120)
    assert r.returncode == 0 and "4 of 4 runs already in" in r.stderr, r.stderr


def _anything_else_that_differs_is_refused(tmp_path: Path, cmd: list[str]) -> None:
    genome = tmp_path / "changed.genome"
    text = Path(PIONEER).read_text()
    genome.write_text(text.replace("7 5 300 0 50 2 0 0 45\n", "7 5 300 0 50 2 0 0 44\n"))
    assert genome.read_text() != text
    params = tmp_path / "p.toml"
    params.write_text("[pioneer]\nsimilarity_tau = 9.5\n")
    inc = tmp_path / "w" / "pioneer.inc"
    inc.write_text(inc.read_text() + "\n# a changed include\n")
    cases = [
        (_with(cmd, "--limit", "100"), "another --limit: 120.0 there, 100.0 now"),
        (_with(cmd, "--genome", str(genome)), "another genome content"),
        (_with(cmd, "--params", str(params)), "another parameters"),
        (_with(cmd, "--worlds", str(tmp_path / "w" / "s1.world")), "another world content"),
    ]
    for args, message in cases:
        r = run_cli(*args, timeout=120)
        assert r.returncode == 2, (args, r.stderr)
        assert r.stderr.count("\n") == 1 and message in r.stderr, (args, r.stderr)
        assert "use a new --out" in r.stderr and "Traceback" not in r.stderr


def test_epuck_protocol_in_the_training_world(tmp_path):
    out = tmp_path / "ep"
    r = run_cli(
        "experiment", "--worlds", "training", "--runs", "1", "--limit", "10",
        "--genome", EPUCK, "--out", str(out), "--workers", "1", timeout=180,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    recs = _records(out)
    assert {x["platform"] for x in recs} == {"epuck"} and len(recs) == 4
    assert (out / "trails-training.png").exists()


def test_results_of_another_experiment_are_refused(tmp_path):
    out = tmp_path / "res"
    out.mkdir()
    rec = {"world": "s1", "platform": "pioneer", "mode": "idiotypic", "run": 0, "seed": 1}
    (out / "runs.jsonl").write_text(json.dumps({**rec, "genome": PIONEER}) + "\n")
    r = run_cli("experiment", "--worlds", "s1", *TINY, "--genome", PIONEER, "--out", str(out))
    assert r.returncode == 2 and "has no fingerprint" in r.stderr and "use a new --out" in r.stderr
    assert r.stderr.count("\n") == 1


def test_bad_options_are_one_line(tmp_path):
    r = run_cli("experiment", "--worlds", "s9", "--genome", PIONEER, "--out", str(tmp_path))
    assert r.returncode == 2 and "no bundled world of that name" in r.stderr
    r = run_cli("experiment", "--genome", str(tmp_path / "none.txt"), "--out", str(tmp_path))
    assert r.returncode == 2 and "none.txt: no such file" in r.stderr
    r = run_cli("experiment", "--runs", "0", "--genome", PIONEER, "--out", str(tmp_path))
    assert r.returncode == 2 and "--runs must be >= 1" in r.stderr


def test_dask_cluster_runs_the_experiment_and_leaves_no_server(tmp_path):
    distributed = pytest.importorskip("distributed")
    out = tmp_path / "dask"
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as cluster:
        r = run_cli(
            "experiment", "--worlds", "s1", "--runs", "1", "--limit", "10", "--genome", PIONEER,
            "--out", str(out), "--scheduler", cluster.scheduler_address, timeout=300,
        )  # fmt: skip
        assert r.returncode == 0, r.stderr
        assert "on 2 workers" in r.stdout
    assert len(_records(out)) == 4
    deadline = time.monotonic() + 60  # generous: the workers stop theirs as they exit
    while _servers(out) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not _servers(out)


def _servers(out: Path) -> list[str]:
    """`zenstage serve` processes still running that this test's workers started."""
    ps = subprocess.run(["ps", "-eo", "pid,args"], capture_output=True, text=True).stdout
    return [ln for ln in ps.splitlines() if "cli serve" in ln and "--quit-time 10.0" in ln]


def test_record_keeps_a_rerun_recording_per_run(tmp_path):
    pytest.importorskip("rerun")
    from collections import Counter

    from rerun.chunk import RrdReader

    out, rec = tmp_path / "res", tmp_path / "rec"
    r = run_cli("experiment", "--worlds", "s1", "--runs", "1", "--limit", "5", "--genome",
                PIONEER, "--out", str(out), "--record", str(rec), "--workers", "1",
                timeout=300)  # fmt: skip
    assert r.returncode == 0, r.stderr
    files = sorted(p.name for p in rec.iterdir())
    assert files == [f"s1-{m}-00.rrd" for m in ("idiotypic", "random", "rl", "single")]
    for f in files:
        rows = Counter()
        for ch in RrdReader(str(rec / f)).stream():
            rows[ch.entity_path] += ch.num_rows
        assert rows["/world/walls"] == 1 and rows["/mind/r0/antigen"] == 50, (f, rows)
        assert rows["/world/robots/r0/pose"] >= 45


def test_a_record_without_limit_keeps_the_worlds_quit_time():
    """Without --limit a run's limit is the world's quit_time (900 s in S1), also when the run
    reached the goal sooner (the box plots draw it as the time limit)."""
    job = {
        "world": "s1", "world_file": "worlds/s1.world", "platform": "pioneer",
        "mode": "idiotypic", "run": 0, "seed": 3, "genome": PIONEER, "limit": None,
        "params": None, "inprocess": True,
    }  # fmt: skip
    rec = experiment.run_job(job)
    assert rec["limit"] == 900.0
    assert rec["t"] <= 900.0 and (rec["outcome"] == "goal") == (rec["t"] < 900.0)
