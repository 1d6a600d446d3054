"""The command line as a user meets it: the README's sequence, help, and bad input.

Every subcommand gets a battery of bad arguments, missing files, wrong types and unreachable
endpoints: each must exit 2 with one line on stderr and no traceback (no Rust paths either).
"""

from __future__ import annotations

import subprocess
import threading
import time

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
GENOME = str(ROOT / "genomes" / "epuck-evolved.txt")
STL = ("run", "stl", "--genome", GENOME, "--platform", "pioneer")
COMMANDS = ("render", "sim", "serve", "run", "demo", "evolve", "experiment", "analyze",
            "calibrate", "record", "replay", "view", "bench", "worldgen", "info")  # fmt: skip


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
    ("serve", S1, "--ros2", "--ros-domain-id", "233"),
    ("serve", S1, "--ros2", "--ros-domain-id", "x"),
    ("serve", S1, "--connect", "localhost:7447"),
    ("record", "--ros2", "--ros-domain-id", "-1", "-o", "bag"),
    ("record", "--ros2", "-o", "nowhere/bag"),
    ("record", "--ros2", "--connect", "tcp/127.0.0.1:99999", "-o", "bag"),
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
    # issue 25: every option checked where it is parsed (tools/options.py), before any work
    ("sim", S1, "--seed", "-1"),
    ("render", S1, "--seed", "-1"),
    ("serve", S1, "--seed", "-1"),
    ("demo", "--seed", "-1"),
    ("run", WANDER, "--seed", "-1"),
    ("experiment", "--seed", "-1"),
    ("evolve", "--seed", "-1"),
    ("calibrate", "--seed", "-1"),
    ("worldgen", "--family", "maze", "--seed", "-1", "--out", "."),
    ("info", S1, "--seed", "-1"),
    ("render", S1, "--seed", "4294967296"),
    ("sim", S1, "--speed", "nan", "0"),
    ("sim", S1, "--speed", "0", "inf"),
    ("sim", S1, "--steps", "-5"),
    ("sim", S1, "-o", "/nonexistent-dir/x.png"),
    ("sim", S1, "-o", "x.txt"),
    ("render", S1, "-o", "/nonexistent-dir/x.png"),
    ("render", S1, "-o", "x.txt"),
    ("demo", "-o", "/nonexistent-dir/x.png"),
    ("demo", "-o", "x.txt"),
    ("demo", "--record", "/nonexistent-dir/d.rrd"),
    ("demo", "--record", "d.txt"),
    ("demo", "--steps", "-1"),
    ("serve", S1, "--speedup", "nan"),
    ("serve", S1, "--quit-time", "nan"),
    ("run", WANDER, "--timeout", "-1"),
    ("run", WANDER, "--steps", "-1"),
    ("run", WANDER, "--robbot", "r0", "--sed", "3"),  # options nobody declares
    ("run", "badmain.py"),  # main() with the wrong signature
    ("run", "syntax.py"),
    ("run", "hooked.py", "--gain", "x"),  # an option its add_arguments hook declares
    ("run", "hooked.py", "--gian", "1"),
    (*STL, "--view", "garbage"),
    (*STL, "--save", "/nonexistent-dir/m.rrd"),
    (*STL, "--save", "m.txt"),
    (*STL, "--log", "/nonexistent-dir/l.jsonl"),
    ("evolve", "--scheduler", "garbage"),
    ("evolve", "--mutation", "nan"),
    ("evolve", "--populations", "0"),
    ("evolve", "--workers", "0"),
    ("evolve", "--out", "/nonexistent-dir/g.txt"),
    ("evolve", "--out", "g.png"),  # its plot goes to g.png
    ("experiment", "--worlds", "empty.world"),  # refused before any worker starts
    ("experiment", "--limit", "nan"),
    ("experiment", "--workers", "0"),
    ("experiment", "--record", "empty.jsonl"),  # a file, not a folder
    ("experiment", "--scheduler", "nohost"),
    ("calibrate", "--limit", "inf"),
    ("worldgen", "--family", "arena", "--seed", "1", "--count", "0", "--out", "."),
    ("analyze", "empty.jsonl"),  # says the file is empty
    ("record", "-o", "."),  # a folder
    ("record", "-o", "run.txt"),
    ("record", "--duration", "-1", "-o", "r.mcap"),
    ("view", "--web-port", "99999"),
    ("view", "--grpc-port", "0"),
    ("view", "--save", "/nonexistent-dir/v.rrd"),
    ("view", "--save", "v.txt"),
    ("view", "--timeout", "-1"),
    ("replay", "r.mcap", "--speedup", "nan"),
    ("replay", "r.mcap", "--wait", "-1"),
    ("bench", "step", "--steps", "-1"),
    ("bench", "loop", "--steps", "x"),
]
#: Cases that hung before issue 25 (nan as a time): each must end within HANG_TIMEOUT s.
HANGS = [
    ("run", WANDER, "--timeout", "nan"),
    ("record", "--duration", "nan", "-o", "r.mcap"),
    ("replay", "r.mcap", "--wait", "nan"),
    ("view", "--duration", "nan"),
    ("view", "--timeout", "nan"),
]
HANG_TIMEOUT = 20
#: The files the battery's cases name, written into each case's working folder.
FILES = {
    "empty.world": "",
    "empty.jsonl": "",
    "badmain.py": "def main():\n    return 0\n",
    "syntax.py": "def main(client, args)\n    return 0\n",
    "hooked.py": (
        "def add_arguments(parser):\n    parser.add_argument('--gain', type=float, default=1.0)\n"
        "\n\ndef main(client, args):\n    return 0\n"
    ),
}


@pytest.mark.slow
@pytest.mark.parametrize("args", BAD + HANGS, ids=[" ".join(a)[:60] for a in BAD + HANGS])
def test_bad_input_is_one_line_and_exit_2(args, tmp_path):
    for name, text in FILES.items():
        (tmp_path / name).write_text(text)
    timeout = HANG_TIMEOUT if args in HANGS else 120
    try:
        r = run_cli(*args, timeout=timeout, cwd=tmp_path)
    except subprocess.TimeoutExpired:
        pytest.fail(f"zenstage {' '.join(args)} did not end within {timeout} s")
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    err = r.stderr.strip()
    assert err and "\n" not in err, r.stderr
    assert "Traceback" not in r.stderr and ".rs:" not in r.stderr and "robot=" not in r.stderr


def test_the_battery_holds_the_cases_of_issue_25():
    assert len(BAD) + len(HANGS) >= 60


@pytest.mark.slow
def test_a_checked_option_says_which_and_what_was_expected(tmp_path):
    for args, said in [
        (("sim", S1, "--seed", "-1"), "zenstage sim: --seed must be in 0 .. 4294967295, got -1"),
        (("sim", S1, "-o", "x.txt"), "-o/--output must be a .png file, got x.txt"),
        (("record", "-o", "."), "-o/--output must be a file to write, not the folder ."),
        (("analyze", "empty.jsonl"), "empty.jsonl: holds no run records (the file is empty)"),
        (("run", "badmain.py"), "badmain.py: main() must take (client, args)"),
        (("run", "hooked.py", "--gian", "1"), "unrecognized arguments: --gian 1"),
        (("experiment", "--worlds", "empty.world"), "empty.world: no robot named r0"),
    ]:
        for name, text in FILES.items():
            (tmp_path / name).write_text(text)
        r = run_cli(*args, timeout=120, cwd=tmp_path)
        assert r.returncode == 2 and said in r.stderr, (args, r.stderr)


@pytest.mark.slow
def test_a_controller_declares_its_own_options_through_add_arguments(tmp_path, server):
    (tmp_path / "hooked.py").write_text(
        "def add_arguments(parser):\n"
        "    parser.add_argument('--gain', type=float, default=1.0, help='how hard to turn')\n"
        "\n\ndef main(client, args):\n"
        "    print(f'gain {args.gain} seed {args.seed}')\n    return 0\n"
    )
    shown = run_cli("run", "hooked.py", "--help", cwd=tmp_path)
    assert shown.returncode == 0 and "--gain" in shown.stdout and "--robot" in shown.stdout
    srv = server(S1)
    r = run_cli("run", "hooked.py", "--gain", "0.5", "--connect", srv.endpoint, "--seed", "3",
                cwd=tmp_path, timeout=60)  # fmt: skip
    assert r.returncode == 0 and "gain 0.5 seed 3" in r.stdout, r.stderr


@pytest.mark.slow
def test_view_names_the_known_robots_and_stops_after_its_duration(server):
    from serverfix import free_port

    srv = server(S1)
    r = run_cli("view", "--connect", srv.endpoint, "--robot", "nosuchbot", "--save", "v.rrd",
                timeout=60)  # fmt: skip
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert "--robot nosuchbot" in r.stderr and "known: r0" in r.stderr
    t0 = time.monotonic()
    r = run_cli("view", "--connect", srv.endpoint, "--web", "--duration", "2", "--web-port",
                str(free_port()), "--grpc-port", str(free_port()), timeout=60)  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert time.monotonic() - t0 < 30  # the viewer starts, watches 2 s, and everything stops


def test_serve_says_what_quit_time_does_in_each_mode():
    r = run_cli("serve", "--help")
    assert "a lockstep server always stays" in " ".join(r.stdout.split())


def test_bench_step_prints_the_target_it_checks(capsys):
    from zenstage.tools.bench.commands import _print_step

    _print_step({"cases": [], "target": {"robots": 1000, "x_real_time_min": 200, "met": False}})
    assert "1000 robots >= 200x real time: NOT met" in capsys.readouterr().out


@pytest.mark.slow
def test_a_server_with_two_robots_asks_for_robot_in_cli_words(server):
    srv = server(str(WORLDS / "duo.world"))
    for cmd in (("run", WANDER), ("run", "stl", "--genome", str(ROOT / "genomes" /
                "epuck-evolved.txt"), "--platform", "pioneer")):  # fmt: skip
        r = run_cli(*cmd, "--connect", srv.endpoint, timeout=60)
        assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
        assert "choose one with --robot NAME" in r.stderr and "robot=NAME" not in r.stderr
