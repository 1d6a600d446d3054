"""The option of ``zenstage worldgen`` (its code: ``families.py``), added by
``add_worldgen(command)`` (``cli.py`` lists it). The code is imported only when it runs.
"""

from __future__ import annotations

import argparse

from ...client.options import positive_int, seed_int
from ..common import Command


def cmd_worldgen(args: argparse.Namespace) -> int:
    from . import families

    return families.main(args)


def add_worldgen(command: Command) -> None:
    g = command("worldgen", "generate seeded Pioneer test worlds: room mazes or open arenas")
    g.add_argument("--family", required=True, choices=["maze", "arena"], help="which kind")
    g.add_argument("--seed", type=seed_int, required=True, help="the first world's seed (N)")
    g.add_argument("--count", type=positive_int, default=1, help="worlds, from seeds N, N + 1, ...")
    g.add_argument("--out", required=True, help="an existing folder for FAMILY-NN.world")
    g.set_defaults(func=cmd_worldgen)
