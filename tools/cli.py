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

from ..client.options import said
from ..server.sim.worldfile import WorldFileError
from . import commands
from .bench import commands as bench
from .common import EXIT_USER_ERROR, UserError, version
from .experiment import commands as experiment
from .viewing import commands as viewing
from .worldgen import commands as worldgen

#: Every command in the order ``zenstage --help`` lists them: each adds its own parser (its
#: options are beside its code, in the ``commands`` module of its folder).
COMMANDS = (
    commands.add_render,
    commands.add_info,
    commands.add_sim,
    commands.add_serve,
    commands.add_run,
    commands.add_demo,
    commands.add_evolve,
    experiment.add_experiment,
    worldgen.add_worldgen,
    experiment.add_analyze,
    experiment.add_calibrate,
    viewing.add_record,
    viewing.add_view,
    viewing.add_replay,
    bench.add_bench,
)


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
        print(f"{self.prog}: {said(message)} (see {self.prog} --help)", file=sys.stderr)
        raise SystemExit(EXIT_USER_ERROR)


def build_parser() -> argparse.ArgumentParser:
    p = Parser(prog="zenstage", description=__doc__, formatter_class=Formatter)
    p.add_argument("--version", action="version", version=f"zenstage {version()}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=Parser)

    def command(name: str, text: str, **kw) -> argparse.ArgumentParser:
        return sub.add_parser(name, help=text, description=text, formatter_class=Formatter, **kw)

    for add in COMMANDS:
        add(command)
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
    except UserError as e:  # a command's one line that its own code did not print
        print(f"zenstage {args.command}: {e}", file=sys.stderr)
        return EXIT_USER_ERROR
    except KeyError as e:
        print(f"zenstage: {e.args[0]}", file=sys.stderr)
        return EXIT_USER_ERROR
    except KeyboardInterrupt:  # Ctrl-C before the command's own handling (e.g. while importing)
        print(f"zenstage {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
