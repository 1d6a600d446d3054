"""``zenstage evolve``'s options checked before anything runs (``tools/evolve.py`` runs them):
the GA's numbers, the worlds (each must hold an e-puck r0 with a reachable goal), ``--start``,
``--vary`` and the specialists' ``--group``. Every bad one is one line for the user."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..client.ltl.evolve import DEFAULT_WORLDS
from ..client.ltl.population import Settings
from ..client.stl import genome as genome_mod
from ..client.stl import params as params_mod
from .common import UserError, resolve_world


class EvolveError(UserError):
    """A bad option, world, parameter file or checkpoint: one line for the user."""


def settings_from(args: argparse.Namespace) -> Settings:
    if args.populations < 1:
        raise EvolveError(f"--populations must be >= 1, got {args.populations}")
    if args.size < 2:
        raise EvolveError(f"--size must be >= 2 (two different parents), got {args.size}")
    if not 0.0 <= args.mutation <= 1.0:
        raise EvolveError(f"--mutation must be a probability in 0..1, got {args.mutation}")
    if args.workers is not None and args.workers < 1:
        raise EvolveError(f"--workers must be >= 1, got {args.workers}")
    worlds = tuple(resolve_world(w) for w in (args.world or DEFAULT_WORLDS))
    start = getattr(args, "start", None)
    if start is not None:
        out = Path(args.out).resolve()
        if Path(start).resolve() == out:
            raise EvolveError(f"--start {start} is --out: copy the set file to start from first")
        try:
            genome_mod.read(start, params_mod.load(args.params))  # a bad file: one line, now
        except genome_mod.GenomeError as e:
            raise EvolveError(f"--start: {e}") from None
    vary = getattr(args, "vary", "all")
    if vary != "all" and start is None:
        raise EvolveError(f"--vary {vary} needs --start: random robots have no skills to keep")
    groups = parse_groups(getattr(args, "group", None) or (), worlds, args.populations)
    return Settings(
        worlds,
        args.populations,
        args.size,
        args.mutation,
        args.seed,
        args.params,
        start,
        vary,
        groups,
    )


def parse_groups(
    specs: list[str], worlds: tuple[str, ...], populations: int
) -> tuple[tuple[tuple[int, ...], tuple[str, ...]], ...]:
    """``--group POPS=WORLDS`` (``0,1,2=worlds/a.world,worlds/b.world``): those populations
    evolve in those worlds alone, which must be among ``--world``; a population in no group
    evolves in all of them."""
    by_file = {Path(w).resolve(): w for w in worlds}
    seen: set[int] = set()
    out = []
    for spec in specs:
        pops_text, sep, worlds_text = spec.partition("=")
        try:
            pops = tuple(int(x) for x in pops_text.split(","))
        except ValueError:
            pops = ()
        if not sep or not pops or not worlds_text:
            raise EvolveError(
                f"--group {spec!r}: expected POPULATIONS=WORLDS, e.g. "
                "3,4=worlds/training-open.world"
            )
        bad = [k for k in pops if not 0 <= k < populations]
        if bad:
            raise EvolveError(
                f"--group {spec!r}: population {bad[0]} out of range 0..{populations - 1}"
            )
        again = sorted(seen.intersection(pops))
        if again or len(set(pops)) != len(pops):
            k = again[0] if again else next(x for x in pops if pops.count(x) > 1)
            raise EvolveError(f"--group {spec!r}: population {k} is in another group already")
        seen.update(pops)
        mine = []
        for w in worlds_text.split(","):
            file = by_file.get(Path(resolve_world(w)).resolve())
            if file is None:
                raise EvolveError(
                    f"--group {spec!r}: {w} is not one of --world (the sets are measured in all "
                    "of them)"
                )
            mine.append(file)
        out.append((pops, tuple(mine)))
    return tuple(out)


def check_world(world: str) -> None:
    """Load the world once here, so a bad file is one line now, not a worker's traceback: it
    must have an e-puck named r0 (the LTL phase evolves e-puck behaviours) and a goal zone
    its route can reach."""
    from ..client.ltl.route import Route
    from ..client.platforms.epuck import EpuckRobot
    from ..server.service.devices import DeviceServer
    from ..server.sim import world as world_mod
    from ..server.sim.worldfile import WorldFileError

    try:
        w = world_mod.load(world, 0)
    except WorldFileError as e:
        raise EvolveError(str(e)) from None
    names = [m.name for m in w.positions]
    if "r0" not in names:
        raise EvolveError(f"{world}: no robot named r0 (has: {', '.join(names) or 'none'})")
    have = {d.address for d in DeviceServer(w, "check").by_robot["r0"]}
    lacking = [d for d in EpuckRobot.needs if d not in have]
    if lacking:
        raise EvolveError(
            f"{world}: robot r0 is not an e-puck (it lacks {', '.join(lacking)}; the LTL phase "
            "evolves e-puck behaviours)"
        )
    try:
        Route(w)
    except ValueError as e:
        raise EvolveError(f"{world}: {e} (an evaluation measures the way to the goal)") from None
