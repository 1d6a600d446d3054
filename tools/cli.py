"""The ``zenstage`` command: render, sim, bench (serve, run, evolve, experiment come later)."""

from __future__ import annotations

import argparse
import sys

from ..server.worldfile import WorldFileError

EXIT_USER_ERROR = 2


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
    steps = 0
    for _ in range(args.steps):
        if w.done:
            break
        w.step()
        steps += 1
    print(f"world {w.name}: {steps} steps, sim time {w.time:.2f} s, seed {w.seed}")
    for r in w.positions:
        x, y, a = w.poses[r.slot]
        stall = "stalled" if w.drive.stall[r.slot] else "moving"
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


def cmd_bench(args: argparse.Namespace) -> int:
    from . import bench

    return bench.main(args)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="zenstage", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)

    r = sub.add_parser("render", help="draw a world file to a PNG")
    r.add_argument("world")
    r.add_argument("-o", "--output", default="world.png")
    r.add_argument("--seed", type=int, default=0)
    r.add_argument("--sensors", action="store_true", help="draw rays, blobs and camera images")
    r.add_argument("-q", "--quiet", action="store_true", help="do not print warnings")
    r.set_defaults(func=cmd_render)

    s = sub.add_parser("sim", help="step a world headless with constant robot speeds")
    s.add_argument("world")
    s.add_argument("--steps", type=int, default=100)
    s.add_argument(
        "--speed",
        type=float,
        nargs=2,
        default=(0.0, 0.0),
        metavar=("V", "W"),
        help="forward speed (m/s) and turn rate (rad/s) given to every robot",
    )
    s.add_argument("--robot", action="append", help="only drive this robot (repeatable)")
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("-o", "--output", help="also write a PNG of the final state")
    s.add_argument("-q", "--quiet", action="store_true")
    s.set_defaults(func=cmd_sim)

    b = sub.add_parser("bench", help="benchmarks (print figures and ratios)")
    b.add_argument("what", choices=["step", "sensors"])
    b.add_argument("--json", action="store_true", help="print one JSON object")
    b.add_argument("--steps", type=int, default=0, help="steps per case (0: automatic)")
    b.set_defaults(func=cmd_bench)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except WorldFileError as e:
        print(str(e), file=sys.stderr)
        return EXIT_USER_ERROR
    except KeyError as e:
        print(f"zenstage: {e.args[0]}", file=sys.stderr)
        return EXIT_USER_ERROR
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
