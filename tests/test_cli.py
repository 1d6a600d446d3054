"""The command line as a user meets it: the README's sequence, help, and bad input.

Every subcommand gets a battery of bad arguments, missing files, wrong types and unreachable
endpoints: each must exit 2 with one line on stderr and no traceback (no Rust paths either).
"""

from __future__ import annotations

import threading

import pytest
from conftest import ROOT, STAGE_WORLDS, WORLDS, run_cli
from serverfix import server_fixture  # noqa: F401  (the "server" fixture)
from zenstage.proxies import (
    PLAYER_DATAMODE_PULL,
    PLAYER_DATAMODE_PUSH,
    PLAYER_MSGTYPE_DATA,
    PlayerClient,
    PlayerError,
    Position2dProxy,
)

S1 = str(WORLDS / "s1.world")
WANDER = str(ROOT / "client" / "examples" / "wander.py")
AVOID = str(ROOT / "client" / "examples" / "sonarobstacleavoid.py")
COMMANDS = ("render", "sim", "serve", "run", "demo", "evolve", "experiment", "analyze",
            "calibrate", "record", "replay", "view", "bench")  # fmt: skip


@pytest.mark.slow
def test_the_readmes_sequence_serve_then_two_controllers(server):
    srv = server(S1, "--quit-time", "20")
    first = run_cli("run", WANDER, "--connect", srv.endpoint, "--seed", "3", timeout=120)
    assert first.returncode == 0, first.stderr
    # the server stays after quit_time, and the next controller gets a fresh episode
    second = run_cli("run", AVOID, "--connect", srv.endpoint, timeout=120)
    assert second.returncode == 0, second.stderr
    assert "stopped at t = 20.0 s" in second.stdout and "episode timeout" in second.stdout
    assert srv.proc.alive()


@pytest.mark.slow
def test_a_ported_player_controller_sets_data_mode_and_replace_rule(server):
    srv = server(S1)
    c = PlayerClient(connect=srv.endpoint, timeout=10.0)
    holder = PlayerClient(connect=srv.endpoint, timeout=10.0)
    try:
        c.SetDataMode(PLAYER_DATAMODE_PULL)
        c.SetReplaceRule(True, PLAYER_MSGTYPE_DATA)
        assert c.GetDataMode() == PLAYER_DATAMODE_PULL
        pp = Position2dProxy(c)
        c.Read()
        holder.Read()
        both = threading.Thread(target=c.Read)  # step 1 needs both lockstep clients ready
        both.start()
        holder.Read()
        both.join(30)
        assert c.step == 1 and holder.step == 1
        # PUSH: a passive client; the clock runs on the holder alone
        c.SetDataMode(PLAYER_DATAMODE_PUSH)
        for _ in range(5):
            holder.Read()
        c.Read()
        assert c.step >= 5 and pp.IsFresh()
        with pytest.raises(PlayerError, match="PLAYER_DATAMODE_PULL"):
            c.SetDataMode(7)
        with pytest.raises(PlayerError, match="replace"):
            c.SetReplaceRule(False)
    finally:
        c.close()
        holder.close()


@pytest.mark.slow
@pytest.mark.parametrize("command", COMMANDS)
def test_every_command_has_help_with_defaults(command):
    r = run_cli(command, "--help")
    assert r.returncode == 0 and r.stdout.startswith("usage: zenstage " + command)
    assert "options:" in r.stdout


def test_version_and_top_level_help():
    r = run_cli("--version")
    assert r.returncode == 0 and r.stdout.startswith("zenstage ")
    r = run_cli("--help")
    assert "come later" not in r.stdout and "serve" in r.stdout and "calibrate" in r.stdout


def test_run_stl_help_lists_the_stl_options():
    r = run_cli("run", "stl", "--help")
    assert r.returncode == 0
    for opt in ("--genome", "--platform", "--mode", "--params", "--log", "--robot", "--connect"):
        assert opt in r.stdout


@pytest.mark.slow
def test_sim_calls_a_robot_at_speed_zero_still():
    r = run_cli("sim", S1, "--steps", "3")
    assert r.returncode == 0
    line = next(s for s in r.stdout.splitlines() if s.strip().startswith("r0"))
    assert "still" in line and "moving" not in line


@pytest.mark.slow
def test_sim_shows_progress_on_request_and_not_in_a_pipe():
    r = run_cli("sim", S1, "--steps", "2000", "--speed", "0.3", "0.2", "--progress")
    assert r.returncode == 0, r.stderr
    last = r.stderr.replace("\r", "\n").strip().splitlines()[-1]
    assert "2000/2000" in last and "sim " in last and "x real time" in last, last
    quiet = run_cli("sim", S1, "--steps", "50")  # stderr is a pipe here: no progress line
    assert "real time" not in quiet.stderr


BAD = [
    ("render",),
    ("render", "nowhere.world"),
    ("render", S1, "--seed", "x"),
    ("sim", S1, "--steps", "many"),
    ("sim", S1, "--speed", "1"),
    ("sim", S1, "--robot", "nobody", "--steps", "1"),
    ("serve", S1, "--listen", "localhost:7447"),
    ("serve", S1, "--listen", "tcp/127.0.0.1:99999"),
    ("serve", S1, "--zenoh-config", "nowhere.json5"),
    ("serve", S1, "--quit-time", "-3"),
    ("run",),
    ("run", "nowhere.py"),
    ("run", WANDER, "--connect", "localhost:7447"),
    ("run", WANDER, "--connect", "tcp/127.0.0.1:99999"),
    ("run", WANDER, "--connect", "tcp/127.0.0.1:9", "--timeout", "0.3"),
    ("run", WANDER, "--timeout", "soon"),
    ("run", "stl"),
    ("run", "stl", "--genome", "nowhere.txt", "--platform", "pioneer"),
    ("run", "stl", "--genome", str(ROOT / "genomes" / "epuck-evolved.txt"), "--platform", "car"),
    ("demo", "--world", "nowhere.world"),
    ("demo", "--world", str(STAGE_WORLDS / "simple.world")),  # no blobfinder
    ("demo", "--mode", "greedy"),
    ("evolve", "--world", "nowhere.world"),
    ("evolve", "--world", str(WORLDS / "s3.world"), str(STAGE_WORLDS / "simple.world")),
    ("evolve", "--size", "1"),
    ("evolve", "--mutation", "lots"),
    ("experiment", "--worlds", "s9"),
    ("experiment", "--runs", "0"),
    ("experiment", "--scheduler", "tcp://127.0.0.1:9"),
    ("analyze", "nowhere.jsonl"),
    ("calibrate", "--runs", "-1"),
    ("record",),  # no -o
    ("record", "-o", "nowhere/run.mcap"),
    ("record", "--connect", "tcp/127.0.0.1:99999", "-o", "run.mcap"),
    ("replay", "nowhere.mcap"),
    ("replay", str(WORLDS / "s1.world")),  # not a recording
    ("bench", "everything"),
    ("no-such-command",),
]


@pytest.mark.slow
@pytest.mark.parametrize("args", BAD, ids=[" ".join(a)[:60] for a in BAD])
def test_bad_input_is_one_line_and_exit_2(args, tmp_path):
    r = run_cli(*args, timeout=120, cwd=tmp_path)
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    err = r.stderr.strip()
    assert err and "\n" not in err, r.stderr
    assert "Traceback" not in r.stderr and ".rs:" not in r.stderr and "robot=" not in r.stderr


@pytest.mark.slow
def test_a_server_with_two_robots_asks_for_robot_in_cli_words(server):
    srv = server(str(WORLDS / "duo.world"))
    for cmd in (("run", WANDER), ("run", "stl", "--genome", str(ROOT / "genomes" /
                "epuck-evolved.txt"), "--platform", "pioneer")):  # fmt: skip
        r = run_cli(*cmd, "--connect", srv.endpoint, timeout=60)
        assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
        assert "choose one with --robot NAME" in r.stderr and "robot=NAME" not in r.stderr
