"""``zenstage calibrate``: choose the Pioneer-side constants on calibration worlds, by evidence.

    zenstage calibrate [--runs 20] [--genome FILE] [--out out/calibration] [--seed 1000]
                       [--step NAME ...] [--limit S] [--workers K | --scheduler tcp://HOST:8786]
    zenstage calibrate --make-worlds

The transfer paper tuned its Pioneer "by empirical observation of navigation through cluttered
environments". zenstage does the same, in the open and never on the test worlds S1-S3: the
Pioneer runs the STL controller (both modes, in-process, the same trajectories as over Zenoh)
in ``worlds/calibration/training-pioneer.world`` (the e-puck's training world at the Pioneer's
scale), ``worlds/calibration/clutter.world`` (three cluttered rooms) and
``worlds/calibration/open-pioneer.world`` (the e-puck's open room at the Pioneer's scale: a blue
block to search for among obstacles, re-placed per seed), from pair seeds drawn from ``--seed``
(1000: apart from the experiment's 0 and the suite's).

Three marks to compare with, read and not used to choose: before the steps, the e-puck in its
own training worlds (the rooms and the open room) with the defaults (both modes) and each
behaviour set of the genome alone on the e-puck there (RL only, no network), which says how
competent the LTL phase made every set; after them, each competent set alone on the Pioneer
in the calibration worlds under the chosen constants, which says how well one set translates
apart from the network's mixing of sets.

The choices are made one after another (``STEPS``). A step tries each of its candidates on top
of what the steps before it chose, starting from the paper's reading of everything; the
candidate whose runs reach the goal most often (both modes and both worlds counted alike; ties
go to the lower mean task time) is kept. ``OUT/runs.jsonl`` holds every run (with its
diagnostics: ``zenstage analyze OUT``), ``OUT/calibration.md`` the table of every candidate and
the choices, and ``OUT/<step>-<candidate>.toml`` each candidate's parameters; the paths they
record are relative to the project (or to OUT). The last line
says whether ``client/stl/defaults.toml`` holds the choices. The same command resumes an
interrupted calibration, and a candidate whose parameters an earlier step already ran reuses
those runs.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from ...client.stl import genome as genome_mod
from ...client.stl import params as params_mod
from ..common import EXIT_INTERRUPTED, EXIT_USER_ERROR, GENOME, UserError
from ..jobs.executors import make_executor
from ..worldgen import derived as worldgen
from .calibration import EPUCK_WORLDS, WORLDS, Calibration
from .candidates import PAPER, SENSING, STEPS, Step, merged, toml_text
from .runs import shown

#: What ``calibrate.X`` offers: the command, and the steps, worlds and runner it is made of.
__all__ = [
    "GENOME",
    "PAPER",
    "SENSING",
    "STEPS",
    "EPUCK_WORLDS",
    "WORLDS",
    "CalibrateError",
    "Calibration",
    "defaults_disagree",
    "main",
    "merged",
]


REPORT_FILE = "calibration.md"


class CalibrateError(UserError):
    """A bad option or file: one line for the user."""


def _defaults_for(step: Step) -> dict:
    """defaults.toml's values of the keys ``step`` turns."""
    d = params_mod.defaults()
    out: dict = {}
    for cand in step.candidates:
        for section, kv in cand.values.items():
            for k in kv:
                out.setdefault(section, {})[k] = getattr(getattr(d, section), k)
    return out


def defaults_disagree(chosen: dict) -> list[str]:
    """The keys whose value in defaults.toml differs from the calibration's choice."""
    d = params_mod.defaults()
    out = []
    for section, kv in chosen.items():
        for k, v in kv.items():
            have = getattr(getattr(d, section), k)
            if have != v:
                out.append(f"[{section}] {k} = {have!r} (calibration: {v!r})")
    return out


def main(args: argparse.Namespace) -> int:
    """The ``zenstage calibrate`` entry (options from commands.py)."""
    if args.make_worlds:
        for path in worldgen.write_all():
            print(f"calibrate: wrote {path}")
        return 0
    genome = args.genome or str(GENOME)
    out = Path(args.out)
    try:
        if args.runs < 1:
            raise CalibrateError(f"--runs must be >= 1, got {args.runs}")
        if args.limit is not None and not args.limit > 0:
            raise CalibrateError(f"--limit must be > 0 s, got {args.limit}")
        steps = [s for s in STEPS if not args.step or s.name in args.step]
        unknown = set(args.step or ()) - {s.name for s in STEPS}
        if unknown:
            known = ", ".join(s.name for s in STEPS)
            raise CalibrateError(f"--step {', '.join(sorted(unknown))}: unknown (known: {known})")
        genome_mod.read(genome)
        out.mkdir(parents=True, exist_ok=True)
        executor = make_executor(args.workers, args.scheduler)
    except (CalibrateError, genome_mod.GenomeError) as e:
        print(f"zenstage calibrate: {e}", file=sys.stderr)
        return EXIT_USER_ERROR
    except OSError as e:
        print(f"zenstage calibrate: {out}: {e.strerror or e}", file=sys.stderr)
        return EXIT_USER_ERROR
    cal = Calibration(args, out, executor)
    cal.lines = [
        "# Calibration of the Pioneer-side constants",
        "",
        f"`zenstage calibrate --runs {args.runs} --seed {args.seed} --genome "
        f"{shown(Path(genome), out)}"
        + (f" --limit {args.limit:g}" if args.limit is not None else "")
        + "`: "
        f"{args.runs} pair seeds per world from seed {args.seed}, both modes, in "
        + ", ".join(f"`{shown(f)}`" for f in WORLDS.values())
        + ". Each cell: goals / runs, mean task time (900 s for a fail), mean collisions.",
        "",
    ]
    t0 = time.perf_counter()
    base = dict(PAPER)
    chosen: dict = {}
    try:
        cal.reference(genome)
        alone = cal.sets_alone(genome)
        for s in STEPS:
            if s not in steps:  # a step not run keeps what defaults.toml says
                base = merged(base, _defaults_for(s))
                continue
            base, winner = cal.step(s, base, genome)
            chosen = merged(chosen, winner.values)
            print(f"calibrate: {s.name}: {winner.name}")
        cal.transfer_alone(genome, alone, base)
    except KeyboardInterrupt:
        print(
            f"zenstage calibrate: interrupted; {cal.runs_path} keeps every finished run and the "
            "same command runs the rest",
            file=sys.stderr,
        )
        return EXIT_INTERRUPTED
    finally:
        executor.close()
    disagree = defaults_disagree(chosen)
    verdict = (
        "client/stl/defaults.toml holds these choices."
        if not disagree
        else "client/stl/defaults.toml differs: " + "; ".join(disagree)
    )
    cal.lines += ["## Chosen", "", "```toml", toml_text(chosen).rstrip(), "```", "", verdict, ""]
    report = out / REPORT_FILE
    report.write_text("\n".join(cal.lines), encoding="utf-8")
    print(f"calibrate: {cal.ran} runs in {time.perf_counter() - t0:.0f} s; wrote {report}")
    print(f"calibrate: {verdict}")
    return 0
