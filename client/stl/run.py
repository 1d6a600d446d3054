"""``zenstage run stl``: the STL controller against a server, from the command line or Python.

    zenstage run stl --genome FILE --platform pioneer|epuck [--mode idiotypic|rl|single|random]
                     [--robot NAME] [--connect ENDPOINT] [--seed N] [--params FILE] [--log FILE]

runs until the episode ends (or ``--steps`` cycles) and prints one line: outcome, task time,
collisions. ``--log FILE`` writes one JSON object per cycle (time, pose, antigen, antibody,
wheel speeds, the chosen antibody's row of P, the concentrations). Tools call :func:`run`,
which returns the :class:`~zenstage.client.stl.loop.Outcome`. A malformed genome or parameter
file, or a bad option, is one line on stderr and exit code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TextIO

from ...proxies import PlayerClient, PlayerError
from ..exitcodes import EXIT_RUN_ERROR, EXIT_USER_ERROR, for_cli
from ..options import rerun_url, said, writable_output
from ..platforms.base import PlatformError
from ..platforms.epuck import EpuckRobot
from ..platforms.pioneer import PioneerRobot
from . import genome as genome_mod
from . import loop
from . import params as params_mod
from .network import IDIOTYPIC, MODES

PLATFORMS = {"pioneer": PioneerRobot, "epuck": EpuckRobot}


class UsageError(Exception):
    """A bad command-line option (argparse's message, kept to one line)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):
        raise UsageError(message)


def parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="zenstage run stl",
        add_help=False,
        description="the paper's STL controller: an idiotypic immune network choosing among "
        "the behaviour sets of a genetic sequence file (the run options above apply too)",
    )
    p.add_argument("--genome", required=True, help="the genetic sequence file (required)")
    p.add_argument(
        "--platform", required=True, choices=sorted(PLATFORMS), help="the robot (required)"
    )
    p.add_argument(
        "--mode",
        default=IDIOTYPIC,
        choices=MODES,
        help="idiotypic network, reinforcement learning only, or a baseline: the fittest set "
        f"alone (single) or a random set each cycle (random) (default: {IDIOTYPIC})",
    )
    p.add_argument(
        "--params", help="a TOML file overriding client/stl/defaults.toml (none: the defaults)"
    )
    p.add_argument(
        "--log", type=writable_output(), help="write one JSON line per control cycle to this file"
    )
    p.add_argument(
        "--view",
        type=rerun_url,
        metavar="URL",
        help="stream the controller's mind to a Rerun viewer (the gRPC URL zenstage view --web "
        "prints; needs zenstage[view])",
    )
    p.add_argument(
        "--save",
        type=writable_output(".rrd"),
        metavar="FILE.rrd",
        help="write the controller's mind to a recording",
    )
    return p


def run(
    genome: str | Path | genome_mod.Genome,
    platform: str,
    mode: str = IDIOTYPIC,
    *,
    client: PlayerClient | None = None,
    connect: str | None = None,
    robot: str | None = None,
    name: str | None = None,
    timeout: float = 2.0,
    seed: int = 0,
    params: params_mod.Params | str | Path | None = None,
    log: str | Path | TextIO | None = None,
    max_cycles: int = 0,
    trace: Callable[[loop.Cycle], None] | None = None,
) -> loop.Outcome:
    """Run the STL loop on ``platform`` for one episode and return its outcome.

    Give an open ``client`` (e.g. over ``InProcessTransport``) or let this connect to
    ``connect`` (a Zenoh endpoint). ``trace(cycle)`` sees every executed cycle (e.g. a
    :class:`~zenstage.client.stl.loop.PoseTrail`). Raises GenomeError/ParamsError for bad files,
    PlatformError for a robot that lacks the platform's devices, PlayerError for transport
    trouble.
    """
    if platform not in PLATFORMS:
        raise ValueError(f"platform must be one of {', '.join(sorted(PLATFORMS))}")
    p = params if isinstance(params, params_mod.Params) else params_mod.load(params)
    g = genome if isinstance(genome, genome_mod.Genome) else genome_mod.read(genome, p)
    own = client is None
    if own:
        client = PlayerClient(robot=robot, connect=connect, name=name, timeout=timeout)
    try:
        with contextlib.ExitStack() as stack:
            out: TextIO | None
            if log is None or hasattr(log, "write"):
                out = log  # type: ignore[assignment]
            else:
                out = stack.enter_context(open(log, "w", encoding="utf-8"))  # noqa: SIM115
            bot = PLATFORMS[platform](client, p)
            return loop.run(bot, g, p, mode, seed, out, max_cycles, trace=trace)
    finally:
        if own:
            client.close()


def main(args: argparse.Namespace) -> int:
    """The ``zenstage run stl`` entry: ``args`` from tools/commands.py, our options in
    args.extra."""
    try:
        opts = parser().parse_args(list(getattr(args, "extra", []) or []))
    except UsageError as e:
        print(f"zenstage run stl: {said(str(e))}", file=sys.stderr)
        return EXIT_USER_ERROR
    try:
        p = params_mod.load(opts.params)
        g = genome_mod.read(opts.genome, p)
    except (genome_mod.GenomeError, params_mod.ParamsError) as e:
        print(f"zenstage run stl: {e}", file=sys.stderr)
        return EXIT_USER_ERROR
    with contextlib.ExitStack() as stack:
        log = None
        if opts.log:
            try:
                log = stack.enter_context(open(opts.log, "w", encoding="utf-8"))  # noqa: SIM115
            except OSError as e:
                print(f"zenstage run stl: {opts.log}: {e.strerror or e}", file=sys.stderr)
                return EXIT_USER_ERROR
        try:
            client = PlayerClient(
                robot=getattr(args, "robot", None),
                connect=getattr(args, "connect", None),
                name=getattr(args, "name", None),
                timeout=getattr(args, "timeout", 2.0),
                zenoh_config=getattr(args, "zenoh_config", None),
            )
        except PlayerError as e:
            print(f"zenstage run stl: {for_cli(e.GetErrorStr())}", file=sys.stderr)
            return EXIT_USER_ERROR
        stack.callback(client.close)
        trace = None
        if opts.view or opts.save:
            try:
                from . import mindview
            except ImportError:
                print("zenstage run stl: --view/--save need Rerun: pip install 'zenstage[view]'",
                      file=sys.stderr)  # fmt: skip
                return EXIT_USER_ERROR
            rec = mindview.open_stream(client.prefix, opts.view, opts.save)
            stack.callback(rec.flush)
            trace = mindview.MindLog(rec, client.robot)
        try:
            outcome = run(
                g,
                opts.platform,
                opts.mode,
                client=client,
                seed=int(getattr(args, "seed", 0) or 0),
                params=p,
                log=log,
                max_cycles=int(getattr(args, "steps", 0) or 0),
                trace=trace,
            )
        except PlatformError as e:
            print(f"zenstage run stl: {e}", file=sys.stderr)
            return EXIT_USER_ERROR
        except PlayerError as e:
            print(f"zenstage run stl: {e}", file=sys.stderr)
            return EXIT_RUN_ERROR
    print(outcome.line(), flush=True)
    return 0
