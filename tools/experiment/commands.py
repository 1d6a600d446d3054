"""The options of the experiment's commands: experiment (``transfer.py``), analyze
(``analyze.py``) and calibrate (``calibrate.py``), each added by ``add_X(command)`` (``cli.py``
lists them). A command's code is imported only when it runs.
"""

from __future__ import annotations

import argparse

from ...client.options import output_folder, positive_int, positive_seconds, seed_int
from ..common import GENOME_HELP, Command, add_run_options

#: Where the runs go unless --out says: folders git ignores (``/out/``), never the shipped
#: ``results/``, which only a command naming it writes.
EXPERIMENT_OUT = "out/experiment"
CALIBRATE_OUT = "out/calibration"


def cmd_experiment(args: argparse.Namespace) -> int:
    from . import transfer

    return transfer.main(args)


def add_experiment(command: Command) -> None:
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
    x.add_argument("--runs", type=positive_int, default=30, help="runs per world and mode")
    x.add_argument("--genome", help=GENOME_HELP)
    x.add_argument(
        "--out",
        type=output_folder,
        default=EXPERIMENT_OUT,
        help="directory for runs.jsonl and the report; git ignores the default (out/), and "
        "--out results/ adds to the shipped results",
    )
    x.add_argument(
        "--platform", choices=["pioneer", "epuck"], help="robot (none given: by the worlds)"
    )
    x.add_argument("--seed", type=seed_int, default=0, help="seed of every pair seed")
    x.add_argument(
        "--limit", type=positive_seconds, help="fail limit in s (none given: the world's)"
    )
    x.add_argument(
        "--modes",
        nargs="+",
        metavar="MODE",
        help="only these of idiotypic, rl, single, random (none given: all four)",
    )
    x.add_argument(
        "--record",
        type=output_folder,
        metavar="DIR",
        help="also a Rerun recording per run (world and mind) in DIR",
    )
    add_run_options(x)
    x.set_defaults(func=cmd_experiment)


def cmd_analyze(args: argparse.Namespace) -> int:
    from . import analyze

    return analyze.main(args)


def add_analyze(command: Command) -> None:
    a = command("analyze", "diagnostics of an experiment's runs, per world and mode")
    a.add_argument("runs", help="a runs.jsonl (or the folder that holds it)")
    a.set_defaults(func=cmd_analyze)


def cmd_calibrate(args: argparse.Namespace) -> int:
    from . import calibrate

    return calibrate.main(args)


def add_calibrate(command: Command) -> None:
    c = command("calibrate", "choose the Pioneer-side constants on the calibration worlds")
    c.add_argument(
        "--runs", type=positive_int, default=20, help="runs per world, mode and candidate"
    )
    c.add_argument("--genome", help=GENOME_HELP)
    c.add_argument(
        "--out",
        type=output_folder,
        default=CALIBRATE_OUT,
        help="directory for its records; git ignores the default (out/), and --out "
        "results/calibration adds to the shipped calibration",
    )
    c.add_argument("--seed", type=seed_int, default=1000, help="seed of every pair seed")
    c.add_argument("--step", action="append", help="only this step (repeatable)")
    c.add_argument(
        "--limit", type=positive_seconds, help="fail limit in s (none given: the worlds' 900 s)"
    )
    c.add_argument("--make-worlds", action="store_true", help="rewrite the derived worlds, stop")
    add_run_options(c)
    c.set_defaults(func=cmd_calibrate)
