"""The checked option types every zenstage command uses (argparse ``type=``), defined once,
beside ``exitcodes.py``: the commands (``tools/``) and the STL runner (``client/stl/run.py``)
both parse with them.

Each checks its value where it is parsed and raises ``argparse.ArgumentTypeError`` with a
message that starts "must ...": the command's parser prints it as one line naming the option
(``zenstage sim: --seed must be in 0 .. 4294967295, got -1``, see :func:`said`) and exits 2
before any work starts. Numbers are finite (``nan`` and ``inf`` are refused: they hang timers
and poison the simulation); a seed is what numpy's ``SeedSequence`` takes, within 32 bits; an
output file must have the suffix the command writes and an existing folder to go in.
"""

from __future__ import annotations

import argparse
import math
import os
import re
from collections.abc import Callable
from pathlib import Path


def said(message: str) -> str:
    """argparse's error message as a command prints it: a checked option's "argument --seed:
    must be ..." reads "--seed must be ..."."""
    return re.sub(r"^argument (\S+): must ", r"\1 must ", message)


#: the largest seed (``SeedSequence`` takes any non-negative integer; worlds, pair seeds and the
#: experiment's records keep 32 bits)
SEED_MAX = 2**32 - 1


def _n(v: float) -> str:
    return str(int(v)) if float(v).is_integer() else f"{v:g}"


def number(
    kind: type = float,
    *,
    least: float | None = None,
    above: float | None = None,
    most: float | None = None,
    unit: str = "",
    what: str | None = None,
) -> Callable[[str], float | int]:
    """An argparse type: a finite ``kind`` (int or float) with ``least <= x``, ``above < x`` and
    ``x <= most`` as given; ``unit`` follows the bound in messages, ``what`` replaces the range."""
    bounds = []
    if least is not None and most is not None:
        bounds.append(f"in {_n(least)} .. {_n(most)}")
    elif least is not None:
        bounds.append(f">= {_n(least)}")
    elif most is not None:
        bounds.append(f"<= {_n(most)}")
    if above is not None:
        bounds.append(f"> {_n(above)}")
    span = (what or " and ".join(bounds)) + (unit if bounds and not what else "")
    noun = "an integer" if kind is int else ("a finite number" if not span else "a number")

    expected = what or " ".join(filter(None, [noun, span]))

    def check(text: str) -> float | int:
        try:
            x = kind(text)
        except (TypeError, ValueError):
            raise argparse.ArgumentTypeError(f"must be {expected}, got {text!r}") from None
        if kind is float and not math.isfinite(x):
            raise argparse.ArgumentTypeError(f"must be {expected}, got {text}")
        low = least is not None and x < least
        if low or (above is not None and x <= above) or (most is not None and x > most):
            raise argparse.ArgumentTypeError(f"must be {span}, got {text}")
        return x

    check.__name__ = f"{kind.__name__}_option"
    return check


#: any finite number (a speed, a speedup whose <= 0 means "as fast as possible")
finite_float = number(float)
#: a time span > 0 (s): timeouts, durations, limits
positive_seconds = number(float, above=0, unit=" s")
#: a time span >= 0 (s): 0 is "not at all" (a wait) or "at once" (a quit time)
seconds = number(float, least=0, unit=" s")
#: a count >= 1 (runs, workers, populations)
positive_int = number(int, least=1)
#: a count >= 0 (steps, where 0 says "until the episode ends" or "automatic")
count = number(int, least=0)
#: a seed: what numpy's SeedSequence takes, in 32 bits
seed_int = number(int, least=0, most=SEED_MAX)
#: a TCP port
port = number(int, least=1, most=65535)
#: a rate in 0..1
probability = number(float, least=0, most=1, what="a probability in 0..1")


def writable_output(*suffixes: str) -> Callable[[str], str]:
    """An argparse type: a file the command will write, with one of ``suffixes`` (none given:
    any), in a folder that exists and may be written, and not itself a folder."""

    def check(text: str) -> str:
        p = Path(text)
        if p.is_dir():
            raise argparse.ArgumentTypeError(f"must be a file to write, not the folder {text}")
        if suffixes and p.suffix.lower() not in suffixes:
            raise argparse.ArgumentTypeError(f"must be a {' or '.join(suffixes)} file, got {text}")
        parent = p.parent
        if not parent.is_dir():
            raise argparse.ArgumentTypeError(
                f"must be in an existing folder: {parent} does not exist (for {text})"
            )
        if not os.access(parent, os.W_OK):
            raise argparse.ArgumentTypeError(f"must be in a folder you can write: {parent}")
        return text

    check.__name__ = "output_file"
    return check


def output_folder(text: str) -> str:
    """An argparse type: a folder the command writes into (made if missing), not a file."""
    p = Path(text)
    if p.exists() and not p.is_dir():
        raise argparse.ArgumentTypeError(f"must be a folder, not the file {text}")
    return text


#: the schemes of Rerun's gRPC URLs (what ``zenstage view --web`` prints)
RERUN_SCHEMES = ("rerun://", "rerun+http://", "rerun+https://")


def rerun_url(text: str) -> str:
    """An argparse type: a Rerun viewer's gRPC URL (``rerun+http://HOST:PORT/proxy``)."""
    rest = next((text[len(s) :] for s in RERUN_SCHEMES if text.startswith(s)), None)
    if not rest or rest.startswith("/"):
        raise argparse.ArgumentTypeError(
            f"must be a Rerun gRPC URL such as rerun+http://127.0.0.1:9876/proxy (zenstage view "
            f"--web prints it; schemes {', '.join(RERUN_SCHEMES)}), got {text!r}"
        )
    return text


def dask_address(text: str) -> str:
    """An argparse type: a Dask scheduler's address, ``[PROTOCOL://]HOST:PORT``."""
    rest = text.split("://", 1)[1] if "://" in text else text
    host, _, p = rest.rpartition(":")
    if not host or not p.isdigit() or not 1 <= int(p) <= 65535:
        raise argparse.ArgumentTypeError(
            f"must be a Dask scheduler address such as tcp://HOST:8786, got {text!r}"
        )
    return text
