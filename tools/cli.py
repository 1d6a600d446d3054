"""zenstage: Player/Stage on Eclipse Zenoh, and the idiotypic immune-network controller.

Serve a Stage world's robots over Zenoh (serve), connect controllers to them (run, demo),
draw and step worlds (render, sim), evolve e-puck behaviours (evolve), run the transfer
experiment and look into it (experiment, analyze, calibrate), generate test worlds
(worldgen), keep a run at the wire and play it again (record, replay), and measure it all
(bench).
``zenstage COMMAND --help`` describes each command and its options, with their defaults.
"""

from __future__ import annotations

import argparse
import sys

from ..client.exitcodes import for_cli
from ..proxies import wire
from ..server.worldfile import WorldFileError
from .common import EXIT_USER_ERROR, version


class Formatter(argparse.RawDescriptionHelpFormatter):
    """Help with every option's default (an option without one says what happens instead),
    and descriptions as written."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        d = action.default
        quiet = d is None or d is False or d == argparse.SUPPRESS
        if "%(default)" in text or quiet or not action.option_strings:
            return text
        shown = " ".join(map(str, d)) if isinstance(d, (list, tuple)) else d
        return f"{text} (default: {shown})"


class Parser(argparse.ArgumentParser):
    """argparse with a one-line error: ``zenstage COMMAND: what is wrong`` and exit 2."""

    def error(self, message: str):  # noqa: D401 - argparse's hook
        print(f"{self.prog}: {message} (see {self.prog} --help)", file=sys.stderr)
        raise SystemExit(EXIT_USER_ERROR)


def _load_world(path: str, seed: int = 0, quiet: bool = False):
    from ..server import world

    w = world.load(path, seed)
    if not quiet:
        for warning in w.wf.warnings:
            print(warning, file=sys.stderr)
    return w


def cmd_render(args: argparse.Namespace) -> int:
    from . import render

    w = _load_world(args.world, args.seed, args.quiet)
    render.render(w, args.output, sensors=args.sensors)
    print(f"wrote {args.output}")
    return 0


def cmd_sim(args: argparse.Namespace) -> int:
    w = _load_world(args.world, args.seed, args.quiet)
    vx, va = args.speed
    targets = args.robot or list(w.robots)
    for name in targets:
        w.set_speed(name, vx, 0.0, va)
    from .progress import RunProgress, wanted

    bar = RunProgress(w.interval_sim, args.steps, wanted(args.progress))
    steps = 0
    for _ in range(args.steps):
        if w.done:
            break
        w.step()
        steps += 1
        bar.update(steps, w.time)
    bar.close(steps, w.time)
    print(f"world {w.name}: {steps} steps, sim time {w.time:.2f} s, seed {w.seed}")
    for r in w.positions:
        x, y, a = w.poses[r.slot]
        if w.drive.stall[r.slot]:
            stall = "stalled"
        else:
            stall = "moving" if abs(w.drive.vel[r.slot]).max() > 0 else "still"
        print(
            f"  {r.name:12s} x {x:8.3f}  y {y:8.3f}  a {a * 57.29577951308232:7.1f} deg  "
            f"{stall:7s}  collisions {int(w.drive.collisions[r.slot])}"
        )
    ep = w.episode
    if ep.status == "goal":
        print(f"episode: goal reached by {ep.robot} at {ep.time:.1f} s")
    elif ep.status == "timeout":
        print(f"episode: timed out at {ep.time:.1f} s (quit_time)")
    else:
        print("episode: running")
    if args.output:
        from . import render

        render.render(w, args.output)
        print(f"wrote {args.output}")
    return 0


def cmd_serve(args: argparse.Namespace) -> int:
    import signal
    import threading

    from ..server.service import ServeOptions, Service, ServiceError

    w = _load_world(args.world, args.seed, args.quiet)
    if args.quit_time is not None:
        if not args.quit_time >= 0:
            print(f"zenstage: --quit-time must be >= 0 s, got {args.quit_time}", file=sys.stderr)
            return EXIT_USER_ERROR
        w.quit_time = args.quit_time
    speedup = args.speedup if args.speedup is not None else w.speedup
    opts = ServeOptions(
        listen=args.listen,
        name=args.name,
        sync=args.speedup is None,
        speedup=speedup,
        zenoh_config=args.zenoh_config,
        stay=args.stay,
    )
    try:
        svc = Service(w, opts)
    except ServiceError as e:
        print(f"zenstage: {e}", file=sys.stderr)
        return EXIT_USER_ERROR
    mode = (
        "lockstep"
        if opts.sync
        else (
            f"free-running at {speedup:g}x real time"
            if speedup > 0
            else "free-running, as fast as possible"
        )
    )
    print(
        f'zenstage serve: world {w.path} as "{svc.prefix}" on {svc.endpoints} ({mode}, '
        f"seed {w.seed})"
    )
    from ..proxies import zconfig

    open_eps = zconfig.listens_openly(svc.settings)
    if open_eps and not zconfig.authenticates(svc.settings):
        print(
            f"zenstage serve: warning: listening on {', '.join(open_eps)}, which other hosts "
            "can reach, with no authentication: anyone there can drive the robots (give a "
            "--zenoh-config with user/password or mutual TLS; README: Running on a network)",
            file=sys.stderr,
        )
    for name, devs in svc.dev.by_robot.items():
        print(f"  robot {name}: " + ", ".join(f"{d.address} ({d.model.name})" for d in devs))
    print("zenstage serve: ready", flush=True)

    def on_signal(signum, frame):
        svc.stop()

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    from .progress import wanted, watch

    shown = threading.Event()
    if wanted(args.progress):
        watch(w, shown, True, lambda: f"lockstep clients: {len(svc.sync_clients)}")
    try:
        return svc.run()
    finally:
        shown.set()


def cmd_run(args: argparse.Namespace) -> int:
    import importlib.util

    from ..proxies import PlayerClient, PlayerError

    path = args.controller
    if args.show_help:  # the STL controller's options follow the run options
        args.parser.print_help()
        if path == "stl":
            from ..client.stl.run import _parser as stl_parser

            print()
            stl_parser().print_help()
        return 0
    if path is None:
        print(
            "zenstage run: give a controller (PATH.py or stl; see zenstage run --help)",
            file=sys.stderr,
        )
        return EXIT_USER_ERROR
    if path == "stl":  # the paper's controller: zenstage run stl --genome FILE ...
        from ..client.stl.run import main as stl_main

        return stl_main(args)
    spec = importlib.util.spec_from_file_location("zenstage_controller", path)
    if spec is None or not path.endswith(".py"):
        print(
            f"zenstage: {path}: expected a Python file defining main(client, args)", file=sys.stderr
        )
        return EXIT_USER_ERROR
    try:
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
    except FileNotFoundError:
        print(f"zenstage: {path}: no such file", file=sys.stderr)
        return EXIT_USER_ERROR
    if not callable(getattr(module, "main", None)):
        print(f"zenstage: {path}: defines no main(client, args)", file=sys.stderr)
        return EXIT_USER_ERROR
    try:
        client = PlayerClient(
            robot=args.robot,
            connect=args.connect,
            name=args.name,
            timeout=args.timeout,
            zenoh_config=args.zenoh_config,
        )
    except PlayerError as e:
        print(f"zenstage: {for_cli(e.GetErrorStr())}", file=sys.stderr)
        return EXIT_USER_ERROR
    try:
        rc = module.main(client, args)
    except PlayerError as e:
        print(f"zenstage: {e}", file=sys.stderr)
        return 1
    finally:
        client.close()
    return int(rc or 0)


def cmd_demo(args: argparse.Namespace) -> int:
    from . import demo

    return demo.main(args)


def cmd_evolve(args: argparse.Namespace) -> int:
    from . import evolve

    return evolve.main(args)


def cmd_experiment(args: argparse.Namespace) -> int:
    from . import experiment

    return experiment.main(args)


def cmd_worldgen(args: argparse.Namespace) -> int:
    from . import families

    return families.main(args)


def cmd_analyze(args: argparse.Namespace) -> int:
    from . import analyze

    return analyze.main(args)


def cmd_calibrate(args: argparse.Namespace) -> int:
    from . import calibrate

    return calibrate.main(args)


def cmd_record(args: argparse.Namespace) -> int:
    from . import recording

    return recording.main_record(args)


def cmd_replay(args: argparse.Namespace) -> int:
    from . import recording

    return recording.main_replay(args)


def cmd_view(args: argparse.Namespace) -> int:
    try:
        from . import view
    except ImportError:
        print("zenstage view: needs Rerun: pip install 'zenstage[view]'", file=sys.stderr)
        return EXIT_USER_ERROR
    return view.main(args)


def cmd_bench(args: argparse.Namespace) -> int:
    from . import bench

    return bench.main(args)


def _add_run_options(p: argparse.ArgumentParser) -> None:
    """The options evolve, experiment and calibrate share: parameters, where the runs go."""
    p.add_argument("--params", help="a TOML file overriding client/stl/defaults.toml")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, help="local processes (none given: all cores)")
    where.add_argument("--scheduler", help="a Dask scheduler, e.g. tcp://HOST:8786")


GENOME_HELP = "genetic sequence file (none given: genomes/epuck-evolved.txt)"


def build_parser() -> argparse.ArgumentParser:
    p = Parser(prog="zenstage", description=__doc__, formatter_class=Formatter)
    p.add_argument("--version", action="version", version=f"zenstage {version()}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=Parser)

    def command(name: str, text: str, **kw) -> argparse.ArgumentParser:
        return sub.add_parser(name, help=text, description=text, formatter_class=Formatter, **kw)

    r = command("render", "draw a world file to a PNG")
    r.add_argument("world", help="a Stage world file")
    r.add_argument("-o", "--output", default="world.png", help="the PNG to write")
    r.add_argument("--seed", type=int, default=0, help="layout seed (place_random worlds)")
    r.add_argument("--sensors", action="store_true", help="draw rays, blobs and camera images")
    r.add_argument("-q", "--quiet", action="store_true", help="do not print warnings")
    r.set_defaults(func=cmd_render)

    PROGRESS_HELP = (
        "show sim time, steps/s and x real time on stderr (default: when stderr is a terminal)"
    )
    s = command("sim", "step a world headless with constant robot speeds")
    s.add_argument("world", help="a Stage world file")
    s.add_argument("--steps", type=int, default=100, help="steps of interval_sim to run")
    s.add_argument(
        "--speed",
        type=float,
        nargs=2,
        default=(0.0, 0.0),
        metavar=("V", "W"),
        help="forward speed (m/s) and turn rate (rad/s) given to every robot",
    )
    s.add_argument("--robot", action="append", help="only drive this robot (repeatable)")
    s.add_argument("--seed", type=int, default=0, help="seed of every random choice")
    s.add_argument("-o", "--output", help="also write a PNG of the final state")
    s.add_argument("-q", "--quiet", action="store_true", help="do not print warnings")
    s.add_argument("--progress", action=argparse.BooleanOptionalAction, help=PROGRESS_HELP)
    s.set_defaults(func=cmd_sim)

    v = command("serve", "serve a world's devices over Zenoh")
    v.add_argument("world", help="a Stage world file")
    v.add_argument(
        "--listen",
        help="Zenoh endpoint to listen on (none given: the --zenoh-config file's, else "
        "tcp/127.0.0.1:7447)",
    )
    v.add_argument("--name", help="key prefix (none given: the world file's stem)")
    mode = v.add_mutually_exclusive_group()
    mode.add_argument("--sync", action="store_true", help="lockstep with the clients (the default)")
    mode.add_argument(
        "--speedup", type=float, help="free-running at this multiple of real time (<= 0: max)"
    )
    v.add_argument("--seed", type=int, default=0, help="seed of every random choice")
    v.add_argument("--zenoh-config", help="a Zenoh JSON5 config file (routers, TLS, ACL)")
    v.add_argument("--stay", action="store_true", help="free-running: keep serving after quit_time")
    v.add_argument("--quit-time", type=float, help="episode limit in s (none given: the world's)")
    v.add_argument("-q", "--quiet", action="store_true", help="do not print warnings")
    v.add_argument("--progress", action=argparse.BooleanOptionalAction, help=PROGRESS_HELP)
    v.set_defaults(func=cmd_serve)

    u = command("run", "run a controller file defining main(client, args), or stl", add_help=False)
    u.add_argument(
        "controller",
        nargs="?",
        help="PATH.py, or stl for the paper's immune-network controller (zenstage run stl --help)",
    )
    u.add_argument(
        "-h", "--help", action="store_true", dest="show_help", help="show this help and exit"
    )
    u.add_argument("--robot", help="robot name (none given: the only robot)")
    u.add_argument("--connect", help="server endpoint (none given: tcp/127.0.0.1:7447)")
    u.add_argument("--name", help="server name (key prefix) if several share the endpoint")
    u.add_argument("--timeout", type=float, default=2.0, help="seconds to find the server")
    u.add_argument("--zenoh-config", help="a Zenoh JSON5 config file (credentials, TLS)")
    u.add_argument("--steps", type=int, default=0, help="stop after this many steps (0: episode)")
    u.add_argument("--seed", type=int, default=0, help="seed for the controller's own choices")
    u.set_defaults(func=cmd_run, parser=u)

    d = command("demo", "server + the STL Pioneer over Zenoh on a bundled world, with a picture")
    d.add_argument("--world", help="world file (none given: worlds/s1.world)")
    d.add_argument("--genome", help=GENOME_HELP)
    d.add_argument("--mode", default="idiotypic", help="idiotypic, rl, single or random")
    d.add_argument("--steps", type=int, default=0, help="stop after this many cycles (0: episode)")
    d.add_argument("--seed", type=int, default=1, help="seed of the world and the controller")
    d.add_argument("-o", "--output", default="demo-trail.png", help="the trail picture (PNG)")
    d.add_argument(
        "--record", metavar="FILE.rrd", help="also a Rerun recording of the world and the mind"
    )
    d.set_defaults(func=cmd_demo)

    e = command("evolve", "the LTL phase: evolve e-puck behaviour sets (a GA)")
    e.add_argument(
        "--world",
        nargs="+",
        help="the training worlds; every robot runs in each (none given: worlds/training.world "
        "worlds/training-mirror.world)",
    )
    e.add_argument("--populations", type=int, default=5, help="n, populations (one set each)")
    e.add_argument("--size", type=int, default=10, help="x, robots per population")
    e.add_argument("--mutation", type=float, default=0.05, help="per-attribute mutation rate")
    e.add_argument("--seed", type=int, default=0, help="seed of every random choice")
    e.add_argument("--out", default="epuck-evolved.txt", help="the genetic sequence file")
    e.add_argument(
        "--force",
        action="store_true",
        help="evolve again even if --out holds this evolution's finished result, or another's",
    )
    _add_run_options(e)
    e.set_defaults(func=cmd_evolve)

    x = command("experiment", "the transfer experiment: Table 2, trails, box plots")
    xw = x.add_mutually_exclusive_group()
    xw.add_argument(
        "--worlds", nargs="+", default=["s1", "s2", "s3"], help="bundled names or files"
    )
    xw.add_argument(
        "--suite",
        metavar="DIR",
        help="a folder of generated worlds (FAMILY-NN.world, zenstage worldgen): --runs pair "
        "seeds per family, spread over its worlds, instead of --runs per world",
    )
    x.add_argument("--runs", type=int, default=30, help="runs per world and mode")
    x.add_argument("--genome", help=GENOME_HELP)
    x.add_argument("--out", default="results", help="directory for runs.jsonl and the report")
    x.add_argument(
        "--platform", choices=["pioneer", "epuck"], help="robot (none given: by the worlds)"
    )
    x.add_argument("--seed", type=int, default=0, help="seed of every pair seed")
    x.add_argument("--limit", type=float, help="fail limit in s (none given: the world's)")
    x.add_argument(
        "--modes",
        nargs="+",
        metavar="MODE",
        help="only these of idiotypic, rl, single, random (none given: all four)",
    )
    x.add_argument(
        "--record", metavar="DIR", help="also a Rerun recording per run (world and mind) in DIR"
    )
    _add_run_options(x)
    x.set_defaults(func=cmd_experiment)

    g = command("worldgen", "generate seeded Pioneer test worlds: room mazes or open arenas")
    g.add_argument("--family", required=True, choices=["maze", "arena"], help="which kind")
    g.add_argument("--seed", type=int, required=True, help="the first world's seed (N)")
    g.add_argument("--count", type=int, default=1, help="worlds, from seeds N, N + 1, ...")
    g.add_argument("--out", required=True, help="an existing folder for FAMILY-NN.world")
    g.set_defaults(func=cmd_worldgen)

    a = command("analyze", "diagnostics of an experiment's runs, per world and mode")
    a.add_argument("runs", help="a runs.jsonl (or the folder that holds it)")
    a.set_defaults(func=cmd_analyze)

    c = command("calibrate", "choose the Pioneer-side constants on the calibration worlds")
    c.add_argument("--runs", type=int, default=20, help="runs per world, mode and candidate")
    c.add_argument("--genome", help=GENOME_HELP)
    c.add_argument("--out", default="results/calibration", help="directory for its records")
    c.add_argument("--seed", type=int, default=1000, help="seed of every pair seed")
    c.add_argument("--step", action="append", help="only this step (repeatable)")
    c.add_argument("--limit", type=float, help="fail limit in s (none given: the worlds' 900 s)")
    c.add_argument("--make-worlds", action="store_true", help="rewrite the derived worlds, stop")
    _add_run_options(c)
    c.set_defaults(func=cmd_calibrate)

    rec = command("record", "record every sample of a server (bundles, data, commands) to MCAP")
    rec.add_argument("--connect", default=wire.endpoint(), help="the server's Zenoh endpoint")
    rec.add_argument("--name", help="only this server's keys (its prefix; none given: all)")
    rec.add_argument("-o", "--output", required=True, help="the MCAP file to write")
    rec.add_argument(
        "--duration",
        type=float,
        help="stop after this many s of wall time (none given: at the episode's end or Ctrl-C)",
    )
    rec.add_argument("--zenoh-config", help="a Zenoh JSON5 config file (credentials, TLS)")
    rec.set_defaults(func=cmd_record)

    vw = command("view", "watch a world live in Rerun (a passive client), or save a recording")
    vw.add_argument("--connect", default=wire.endpoint(), help="the server's Zenoh endpoint")
    vw.add_argument("--name", help="the server's prefix (none given: the first that answers)")
    vw.add_argument("--robot", action="append", help="only this robot (repeatable)")
    vw.add_argument("--web", action="store_true", help="serve Rerun's web viewer on 127.0.0.1")
    vw.add_argument("--web-port", type=int, default=9090, help="the web viewer's port")
    vw.add_argument(
        "--grpc-port", type=int, default=9876, help="the port the web viewer reads the data from"
    )
    vw.add_argument("--save", help="write a Rerun recording (.rrd) instead of showing it")
    vw.add_argument(
        "--duration", type=float, help="stop after this many s of wall time (none given: Ctrl-C)"
    )
    vw.add_argument("--timeout", type=float, default=10.0, help="wait this long for the server")
    vw.add_argument("--zenoh-config", help="a Zenoh JSON5 config file (credentials, TLS)")
    vw.set_defaults(func=cmd_view)

    rep = command("replay", "publish a recording again under its keys, for passive clients")
    rep.add_argument("recording", help="an MCAP file from zenstage record")
    rep.add_argument("--listen", default=wire.endpoint(), help="Zenoh endpoint to listen on")
    rep.add_argument(
        "--speedup", type=float, default=1.0, help="multiple of the recorded sim time (<= 0: max)"
    )
    rep.add_argument(
        "--wait", type=float, default=10.0, help="wait this long (s) for a first subscriber"
    )
    rep.add_argument("--zenoh-config", help="a Zenoh JSON5 config file (routers, TLS, ACL)")
    rep.set_defaults(func=cmd_replay)

    b = command("bench", "benchmarks: figures and ratios against a baseline of the same run")
    b.add_argument(
        "what",
        choices=["step", "sensors", "loop", "soak", "view", "gym", "stl", "evolve", "experiment"],
        help="what to measure",
    )
    b.add_argument("--json", action="store_true", help="print one JSON object")
    b.add_argument("--steps", type=int, default=0, help="steps per case (0: automatic)")
    b.set_defaults(func=cmd_bench)
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    if extra and args.command != "run":
        sub = f"zenstage {args.command}"
        print(
            f"{sub}: unrecognized arguments: {' '.join(extra)} (see {sub} --help)", file=sys.stderr
        )
        return EXIT_USER_ERROR
    args.extra = extra  # a controller's own arguments (zenstage run)
    try:
        return args.func(args)
    except WorldFileError as e:
        print(str(e), file=sys.stderr)
        return EXIT_USER_ERROR
    except KeyError as e:
        print(f"zenstage: {e.args[0]}", file=sys.stderr)
        return EXIT_USER_ERROR
    except KeyboardInterrupt:  # Ctrl-C before the command's own handling (e.g. while importing)
        print(f"zenstage {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
