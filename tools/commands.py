"""The commands of ``tools/`` itself: render, sim and serve (their code is here), and the
options of run (its code: ``controller.py``), demo (``demo.py``) and evolve (``evolve.py``).

Each ``add_X(command)`` adds command X's parser to ``zenstage`` (``cli.py`` lists them in
order). A command's code is imported only when it runs, so ``zenstage --help`` loads none of it.
"""

from __future__ import annotations

import argparse
import sys

from ..client.options import (
    count,
    finite_float,
    number,
    positive_int,
    probability,
    seconds,
    seed_int,
)
from ..client.options import writable_output as output
from .common import EXIT_USER_ERROR, GENOME_HELP, Command, add_run_options
from .controller import add_controller_options

PROGRESS_HELP = (
    "show sim time, steps/s and x real time on stderr (default: when stderr is a terminal)"
)


def _load_world(path: str, seed: int = 0, quiet: bool = False):
    from ..server.sim import world

    w = world.load(path, seed)
    if not quiet:
        for warning in w.wf.warnings:
            print(warning, file=sys.stderr)
    return w


def cmd_render(args: argparse.Namespace) -> int:
    from ..server import render

    w = _load_world(args.world, args.seed, args.quiet)
    render.render(w, args.output, sensors=args.sensors)
    print(f"wrote {args.output}")
    return 0


def add_render(command: Command) -> None:
    r = command("render", "draw a world file to a PNG")
    r.add_argument("world", help="a Stage world file")
    r.add_argument("-o", "--output", type=output(".png"), default="world.png", help="the PNG")
    r.add_argument("--seed", type=seed_int, default=0, help="layout seed (place_random worlds)")
    r.add_argument("--sensors", action="store_true", help="draw rays, blobs and camera images")
    r.add_argument("-q", "--quiet", action="store_true", help="do not print warnings")
    r.set_defaults(func=cmd_render)


def cmd_info(args: argparse.Namespace) -> int:
    from . import info

    return info.main(args)


def add_info(command: Command) -> None:
    i = command("info", "each robot's devices, their indices and poses, from a world file")
    i.add_argument("world", help="a Stage world file")
    i.add_argument("--seed", type=seed_int, default=0, help="layout seed (place_random worlds)")
    i.set_defaults(func=cmd_info)


def cmd_sim(args: argparse.Namespace) -> int:
    w = _load_world(args.world, args.seed, args.quiet)
    vx, va = args.speed
    targets = args.robot or list(w.robots)
    for name in targets:
        w.set_speed(name, vx, 0.0, va)
    from .jobs.progress import RunProgress, wanted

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
        from ..server import render

        render.render(w, args.output)
        print(f"wrote {args.output}")
    return 0


def add_sim(command: Command) -> None:
    s = command("sim", "step a world headless with constant robot speeds")
    s.add_argument("world", help="a Stage world file")
    s.add_argument("--steps", type=count, default=100, help="steps of interval_sim to run")
    s.add_argument(
        "--speed",
        type=finite_float,
        nargs=2,
        default=(0.0, 0.0),
        metavar=("V", "W"),
        help="forward speed (m/s) and turn rate (rad/s) given to every robot",
    )
    s.add_argument("--robot", action="append", help="only drive this robot (repeatable)")
    s.add_argument("--seed", type=seed_int, default=0, help="seed of every random choice")
    s.add_argument("-o", "--output", type=output(".png"), help="also write a PNG of the end")
    s.add_argument("-q", "--quiet", action="store_true", help="do not print warnings")
    s.add_argument("--progress", action=argparse.BooleanOptionalAction, help=PROGRESS_HELP)
    s.set_defaults(func=cmd_sim)


def cmd_serve(args: argparse.Namespace) -> int:
    import signal
    import threading

    from ..server.service.zenoh_service import ServeOptions, Service, ServiceError

    w = _load_world(args.world, args.seed, args.quiet)
    if args.quit_time is not None:
        if not args.quit_time >= 0:
            print(f"zenstage: --quit-time must be >= 0 s, got {args.quit_time}", file=sys.stderr)
            return EXIT_USER_ERROR
        w.quit_time = args.quit_time
    speedup = args.speedup if args.speedup is not None else w.speedup
    ros2 = None
    if args.ros2:
        from ..server.service.ros2.node import Ros2Options

        domain = ros_domain(args.ros_domain_id)
        if domain is None:
            return EXIT_USER_ERROR
        ros2 = Ros2Options(domain=domain)
    opts = ServeOptions(
        listen=args.listen,
        name=args.name,
        # ROS 2 nodes hold no lockstep clock: with --ros2 the world runs free unless --sync
        sync=args.sync or (args.speedup is None and not args.ros2),
        speedup=speedup,
        zenoh_config=args.zenoh_config,
        stay=args.stay,
        connect=args.connect,
        ros2=ros2,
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
    # what quit_time does: Stage quits there; a lockstep server stays, as a Player server does
    mode += ", stays after quit_time" if opts.sync or opts.stay else ", stops at quit_time"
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
    if svc.ros is not None:
        for line in svc.ros.describe():
            print(f"  {line}")
    print("zenstage serve: ready", flush=True)

    def on_signal(signum, frame):
        svc.stop()

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    from .jobs.progress import wanted, watch

    shown = threading.Event()
    if wanted(args.progress):
        watch(w, shown, True, lambda: f"lockstep clients: {len(svc.sync_clients)}")
    try:
        return svc.run()
    finally:
        shown.set()


def ros_domain(given: str | None) -> int | None:
    """The ROS 2 domain id from --ros-domain-id or $ROS_DOMAIN_ID (None: said why)."""
    import os

    from ..server.service.ros2.formats import MAX_DOMAIN_ID

    what, raw = (
        ("--ros-domain-id", given)
        if given is not None
        else ("ROS_DOMAIN_ID", os.environ.get("ROS_DOMAIN_ID", "").strip() or "0")
    )
    if raw.isdigit() and int(raw) <= MAX_DOMAIN_ID:
        return int(raw)
    print(f"zenstage: {what} must be an integer 0-{MAX_DOMAIN_ID}, got {raw!r}", file=sys.stderr)
    return None


def add_serve(command: Command) -> None:
    v = command("serve", "serve a world's devices over Zenoh")
    v.add_argument("world", help="a Stage world file")
    v.add_argument(
        "--listen",
        help="Zenoh endpoint to listen on (none given: the --zenoh-config file's, else "
        "tcp/127.0.0.1:7447)",
    )
    v.add_argument("--name", help="key prefix (none given: the world file's stem)")
    v.add_argument(
        "--connect",
        action="append",
        help="also connect to this Zenoh endpoint, e.g. ROS 2's rmw_zenohd at "
        "tcp/127.0.0.1:7447 (repeatable)",
    )
    v.add_argument(
        "--ros2",
        action="store_true",
        help="also serve every robot as ROS 2 topics over rmw_zenoh (odom, scan, image, "
        "cmd_vel, /tf, /clock); free-running unless --sync (README: Using zenstage from ROS 2)",
    )
    v.add_argument(
        "--ros-domain-id",
        help="the ROS 2 domain (0-232; none given: $ROS_DOMAIN_ID, else 0)",
    )
    mode = v.add_mutually_exclusive_group()
    mode.add_argument("--sync", action="store_true", help="lockstep with the clients (the default)")
    mode.add_argument(
        "--speedup",
        type=finite_float,
        help="free-running at this multiple of real time (<= 0: max)",
    )
    v.add_argument("--seed", type=seed_int, default=0, help="seed of every random choice")
    v.add_argument("--zenoh-config", help="a Zenoh JSON5 config file (routers, TLS, ACL)")
    v.add_argument(
        "--stay",
        action="store_true",
        help="free-running: keep serving after quit_time, where Stage quits (a lockstep server "
        "always stays, as a Player server does: the next client starts a fresh episode)",
    )
    v.add_argument("--quit-time", type=seconds, help="episode limit in s (none given: the world's)")
    v.add_argument("-q", "--quiet", action="store_true", help="do not print warnings")
    v.add_argument("--progress", action=argparse.BooleanOptionalAction, help=PROGRESS_HELP)
    v.set_defaults(func=cmd_serve)


def cmd_run(args: argparse.Namespace) -> int:
    from . import controller

    return controller.main(args)


def add_run(command: Command) -> None:
    u = command(
        "run",
        "run a controller file defining main(client, args), or stl",
        add_help=False,
        epilog="A controller file may declare its own options with a function "
        "add_arguments(parser) (argparse); zenstage run FILE.py --help lists them, and an option "
        "neither it nor zenstage run declares is refused.",
    )
    u.add_argument(
        "controller",
        nargs="?",
        help="PATH.py, or stl for the paper's immune-network controller (zenstage run stl --help)",
    )
    add_controller_options(u)
    u.set_defaults(func=cmd_run, parser=u)


def cmd_demo(args: argparse.Namespace) -> int:
    from . import demo

    return demo.main(args)


def add_demo(command: Command) -> None:
    d = command("demo", "server + the STL Pioneer over Zenoh on a bundled world, with a picture")
    d.add_argument("--world", help="world file (none given: worlds/s1.world)")
    d.add_argument("--genome", help=GENOME_HELP)
    d.add_argument("--mode", default="idiotypic", help="idiotypic, rl, single or random")
    d.add_argument(
        "--steps", type=count, default=0, help="stop after this many cycles (0: episode)"
    )
    d.add_argument("--seed", type=seed_int, default=1, help="seed of the world and the controller")
    d.add_argument(
        "-o", "--output", type=output(".png"), default="demo-trail.png", help="the trail (PNG)"
    )
    d.add_argument(
        "--record",
        type=output(".rrd"),
        metavar="FILE.rrd",
        help="also a Rerun recording of the world and the mind",
    )
    d.set_defaults(func=cmd_demo)


def cmd_evolve(args: argparse.Namespace) -> int:
    from . import evolve

    return evolve.main(args)


def add_evolve(command: Command) -> None:
    e = command("evolve", "the LTL phase: evolve e-puck behaviour sets (a GA)")
    e.add_argument(
        "--world",
        nargs="+",
        help="the training worlds; every robot runs in each (none given: worlds/training.world "
        "worlds/training-mirror.world worlds/training-open.world)",
    )
    e.add_argument(
        "--start",
        metavar="GENOME",
        help="grow population k from set k of this genetic sequence file (the set, and variants "
        "with a new 'target unseen' behaviour) instead of random robots",
    )
    e.add_argument(
        "--vary",
        choices=("all", "unseen"),
        default="all",
        help="the behaviours mutation redraws: all, or (with --start) only 'target unseen', so "
        "every robot keeps its start set's other seven",
    )
    e.add_argument(
        "--group",
        action="append",
        metavar="POPS=WORLDS",
        help="specialists: populations POPS (0,1,2) evolve in WORLDS alone (comma-separated, "
        "among --world); then every set is measured in all --world ([ltl] measure_runs) for "
        "the file's t, c and scores. Repeat for more groups",
    )
    e.add_argument(
        "--populations", type=positive_int, default=5, help="n, populations (one set each)"
    )
    e.add_argument("--size", type=number(int, least=2), default=10, help="x, robots per population")
    e.add_argument("--mutation", type=probability, default=0.05, help="per-attribute mutation rate")
    e.add_argument("--seed", type=seed_int, default=0, help="seed of every random choice")
    e.add_argument(
        "--out",
        type=output(".txt"),
        default="epuck-evolved.txt",
        help="the genetic sequence file (and its plot beside it, .png)",
    )
    e.add_argument(
        "--force",
        action="store_true",
        help="evolve again even if --out holds this evolution's finished result, or another's",
    )
    add_run_options(e)
    e.set_defaults(func=cmd_evolve)
