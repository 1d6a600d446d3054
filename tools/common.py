"""What the zenstage tools share: where the bundled files are, world names, exit codes, options.

One place for the paths (the bundled worlds, the shipped genome), the one way a world is named
on the command line (a file, else a bundled world of that name), the exit codes every command
uses and the user-error type whose message is the one line a command prints (both from
``client/exitcodes.py``), the content digests that fingerprint a result, and the options
several commands share.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import hashlib
import json
from collections.abc import Callable
from pathlib import Path

from ..client.exitcodes import (  # noqa: F401  (re-exported: every command's one import)
    EXIT_INTERRUPTED,
    EXIT_RUN_ERROR,
    EXIT_USER_ERROR,
    UserError,
)
from ..client.options import dask_address, positive_int

ROOT = Path(__file__).resolve().parents[1]
WORLDS = ROOT / "worlds"
GENOMES = ROOT / "genomes"
GENOME = GENOMES / "epuck-evolved.txt"

#: How a command adds its parser to ``zenstage`` (``cli.py``): ``command(name, help, **kw)``
#: makes the sub-parser, with every option's default in its help.
Command = Callable[..., argparse.ArgumentParser]
GENOME_HELP = "genetic sequence file (none given: genomes/epuck-evolved.txt)"


def add_run_options(p: argparse.ArgumentParser) -> None:
    """The options evolve, experiment and calibrate share: parameters, where the runs go."""
    p.add_argument("--params", help="a TOML file overriding client/stl/defaults.toml")
    where = p.add_mutually_exclusive_group()
    where.add_argument(
        "--workers", type=positive_int, help="local processes (none given: all cores)"
    )
    where.add_argument(
        "--scheduler", type=dask_address, help="a Dask scheduler, e.g. tcp://HOST:8786"
    )


def resolve_world(name: str) -> str:
    """A world file as given on the command line: the file if it exists, else the bundled world
    of that name (``s1``, ``s1.world`` or ``worlds/s1.world``)."""
    p = Path(name)
    if p.is_file():
        return str(p)
    if not p.is_absolute():
        for cand in (WORLDS / p.name, WORLDS / f"{p.name}.world"):
            if cand.is_file():
                return str(cand)
    known = ", ".join(sorted(q.stem for q in WORLDS.glob("*.world")))
    raise UserError(
        f"{name}: no such world file, and no bundled world of that name (known: {known})"
    )


def version() -> str:
    """zenstage's installed version."""
    from importlib import metadata  # 20 ms: only --version and the run records need it

    try:
        return metadata.version("zenstage")
    except metadata.PackageNotFoundError:  # pragma: no cover - run from a bare checkout
        return "unknown"


def file_digest(*paths: str | Path) -> str:
    """SHA-256 of the files' contents (in order): the same content by any path is the same."""
    h = hashlib.sha256()
    for p in paths:
        h.update(Path(p).read_bytes())
        h.update(b"\0")
    return h.hexdigest()[:16]


@functools.cache
def world_digest(file: str) -> str:
    """Content hash of a world: the file, its includes and bitmaps (by any path to them)."""
    from ..server.sim import worldfile

    try:
        return file_digest(*worldfile.load(file).sources())
    except worldfile.WorldFileError as e:
        raise UserError(str(e)) from None


#: Keys added after results were made with them in effect implicitly: at this value a key does
#: what the code did before it existed, so it leaves a digest as it was (a genome evolved before
#: the key keeps its fingerprint). (section, key) -> that value.
BEFORE_KEY = {
    ("ltl", "elite_replaces"): True,
    ("ltl", "converge_failures"): -1,
    ("reinforcement", "target_unfound"): 0.0,
    # read only with --group, which no evolution before it had
    ("ltl", "measure_runs"): 5,
}


@functools.cache
def params_digest(params: str | None, skip: tuple[str, ...] = ()) -> str:
    """Content hash of the parameters in effect (defaults.toml with ``params`` over it),
    leaving out the sections (or ``section.key`` names) in ``skip`` (those a phase never
    reads) and any key of
    ``BEFORE_KEY`` at its before-the-key value."""
    from ..client.stl import params as params_mod

    d = {k: v for k, v in dataclasses.asdict(params_mod.load(params)).items() if k not in skip}
    for name in skip:  # "section.key": one key the phase does not read
        section, _, key = name.partition(".")
        if key and section in d:
            d[section].pop(key, None)
    for (section, key), value in BEFORE_KEY.items():
        if section in d and d[section].get(key, value) == value:
            d[section].pop(key, None)
    return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()[:16]
