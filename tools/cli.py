"""zenstage: Player/Stage on Eclipse Zenoh, and the idiotypic immune-network controller.

Serve a Stage world's robots over Zenoh (serve), connect controllers to them (run, demo),
draw and step worlds (render, sim), evolve e-puck behaviours (evolve), run the transfer
experiment and look into it (experiment, analyze, calibrate), generate test worlds
(worldgen), keep a run at the wire and play it again (record, replay), measure it all
(bench), and compile the simulation's kernels ahead of time (compile).
``zenstage COMMAND --help`` describes each command and its options, with their defaults.
"""

from __future__ import annotations

import argparse
import sys
from importlib import import_module

from ..client.options import said
from ..server.sim.worldfile import WorldFileError
from .common import EXIT_USER_ERROR, UserError, version

#: Every command in the order ``zenstage --help`` lists them, and the ``commands`` module of
#: its folder, whose ``add_<command>`` adds its parser (its options are beside its code). A
#: command's run loads only its own module's options (``zenstage sim`` not the viewer's).
COMMANDS = {
    "render": "commands",
    "info": "commands",
    "sim": "commands",
    "serve": "commands",
    "run": "commands",
    "demo": "commands",
    "evolve": "commands",
    "experiment": "experiment.commands",
    "worldgen": "worldgen.commands",
    "analyze": "experiment.commands",
    "calibrate": "experiment.commands",
    "record": "viewing.commands",
    "view": "viewing.commands",
    "replay": "viewing.commands",
    "bench": "bench.commands",
    "compile": "kernels",
}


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


class Version(argparse.Action):
    """``--version``: looks the installed version up only when asked (importlib.metadata)."""

    def __init__(self, option_strings: list[str], dest: str, **kw) -> None:
        super().__init__(option_strings, dest, nargs=0, default=argparse.SUPPRESS, **kw)

    def __call__(self, parser, namespace, values, option_string=None) -> None:
        print(f"zenstage {version()}")
        parser.exit()


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The ``zenstage`` parser: every command's, or only command ``only``'s."""
    p = Parser(prog="zenstage", description=__doc__, formatter_class=Formatter)
    p.add_argument("--version", action=Version, help="show zenstage's version and exit")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=Parser)

    def command(name: str, text: str, **kw) -> argparse.ArgumentParser:
        return sub.add_parser(name, help=text, description=text, formatter_class=Formatter, **kw)

    for name, module in COMMANDS.items():
        if only is None or name == only:
            getattr(import_module(f".{module}", __package__), f"add_{name}")(command)
    return p


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    parser = build_parser(argv[0] if argv and argv[0] in COMMANDS else None)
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
