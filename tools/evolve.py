"""``zenstage evolve``: the LTL phase's command (the GA itself: ``client/ltl/``).

    zenstage evolve [--world worlds/training.world] [--populations 5] [--size 10]
                    [--mutation 0.05] [--seed N] [--out FILE] [--params FILE]
                    [--workers K | --scheduler tcp://HOST:8786]

Checks the options and the worlds, refuses to redo a finished evolution (its file's header
holds the fingerprint of what made it), runs the driver (``client/ltl/evolve.py``) on local
processes or a Dask cluster with a progress bar, and writes the genetic sequence file, its
header and the fitness plot (``OUT``'s ``.png`` sibling). The options are in
``tools/commands.py``.
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..client.ltl.checkpoint import checkpoint_path, load_checkpoint
from ..client.ltl.evolve import Result, evolve
from ..client.ltl.ga import FITNESS_SCALE_S, fitness
from ..client.ltl.population import Settings
from ..client.stl import genome as genome_mod
from ..client.stl import params as params_mod
from .common import (
    EXIT_INTERRUPTED,
    EXIT_USER_ERROR,
    UserError,
    file_digest,
    params_digest,
    version,
    world_digest,
)
from .evolve_options import EvolveError, check_world, settings_from
from .jobs.executors import make_executor


def command_line(s: Settings, out: Path) -> str:
    """The canonical command that reproduces the file (the options that shape the result)."""
    args = [
        "zenstage",
        "evolve",
        "--world",
        *s.worlds,
        "--populations",
        str(s.populations),
        "--size",
        str(s.size),
        "--mutation",
        str(s.mutation),
        "--seed",
        str(s.seed),
        "--out",
        str(out),
    ]
    if s.params:
        args += ["--params", s.params]
    if s.start:
        args += ["--start", s.start]
    if s.vary != "all":
        args += ["--vary", s.vary]
    for pops, worlds in s.groups:
        args += ["--group", f"{','.join(map(str, pops))}={','.join(worlds)}"]
    return shlex.join(args)


#: Parameter sections the LTL phase never reads: they do not change an evolution's result.
#: ``reinforcement.target_unfound`` is the STL's: an evaluation reads it as 0
#: (``client/ltl/evaluation.py``'s ``ltl_params``).
LTL_UNREAD = ("pioneer", "idiotypic", "genome", "reinforcement.target_unfound")
FINGERPRINT_TAG = "fingerprint: "


def fingerprint(s: Settings) -> dict:
    """What determines an evolution's result, by content (the same world by another path is
    the same evolution): the file header keeps it, so a rerun knows it is done."""
    fp = {
        "worlds": [world_digest(w) for w in s.worlds],
        "populations": s.populations,
        "size": s.size,
        "mutation": s.mutation,
        "seed": s.seed,
        "params": params_digest(s.params, LTL_UNREAD),
        "version": version(),
    }
    if s.start:  # only then, so a file evolved from random robots keeps its fingerprint
        fp["start"] = file_digest(s.start)
    if s.vary != "all":
        fp["vary"] = s.vary
    if s.groups:
        digests = {w: world_digest(w) for w in s.worlds}
        fp["groups"] = [[list(pops), [digests[w] for w in worlds]] for pops, worlds in s.groups]
    return fp


def read_fingerprint(path: Path) -> dict | None:
    """The fingerprint in a genome file's header, or None (no such line, not ours)."""
    try:
        with open(path, encoding="utf-8") as fh:
            for line in fh:
                if not line.startswith("#"):
                    break
                text = line[1:].strip()
                if text.startswith(FINGERPRINT_TAG):
                    return json.loads(text[len(FINGERPRINT_TAG) :])
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return None
    return None


def check_output(out: Path, fp: dict) -> bool:
    """True if ``out`` already holds this evolution's result; an error if it holds another's."""
    if not out.exists():
        return False
    old = read_fingerprint(out)
    if old is None:
        raise EvolveError(
            f"--out {out} exists and is not a finished zenstage evolution; --force overwrites it"
        )
    keys = [*fp, *(k for k in old if k not in fp)]  # a start the file had and the run has not
    diff = [f"{k} {old.get(k)!r} (now {fp.get(k)!r})" for k in keys if old.get(k) != fp.get(k)]
    if diff:
        raise EvolveError(
            f"--out {out} holds another evolution ({', '.join(diff)}); --force overwrites it, "
            "or choose another --out"
        )
    return True


def header(s: Settings, out: Path, res: Result, p: params_mod.Params) -> str:
    lines = [
        "zenstage genetic sequence file: the LTL phase's evolved e-puck behaviours",
        f"command: {command_line(s, out)}",
        f"zenstage {version()}",
        FINGERPRINT_TAG + json.dumps(fingerprint(s), sort_keys=True),
        f"{s.populations} populations x {s.size} robots, mutation {s.mutation}, rho "
        f"{p.ltl.rho} (eq. (1)); one set per population: its fittest robot",
    ]
    if res.measured is not None:
        lines.append(
            "specialists: "
            + "; ".join(
                f"populations {','.join(map(str, pops))} in {', '.join(Path(w).name for w in ws)}"
                for pops, ws in s.groups
            )
            + f"; the others in every world. Each set's t, c and scores: the means of "
            f"{p.ltl.measure_runs} evaluations in every world once all converged"
        )
    for q in res.populations:
        h = q.history[-1]
        if p.ltl.converge_failures < 0:
            record = f"its set did in its last {h['best_streak']} evaluations in a row"
        else:
            best = q.chosen(p.ltl)
            fails = ", ".join(f"{w} {n}" for w, n in sorted(best.fails.items()))
            record = f"its set ran {best.evaluations} evaluations, failures: {fails}"
        if res.measured is not None:
            goals = ", ".join(f"{w} {n}" for w, n in res.measured[q.index].items())
            record += f"; measured, goals of {p.ltl.measure_runs}: {goals}"
        lines.append(
            f"population {q.index}: {q.generation + 1} generations ({q.restarts} restarts), "
            f"best fitness {h['best']:.3f} ({FITNESS_SCALE_S:g} / (t + rho c)), "
            f"{h['goals']}/{s.size} robots reached the goal in the last; {record}"
        )
    return "\n".join(lines)


def plot(res: Result, path: Path, title: str) -> None:
    """Best and mean fitness per generation, one colour per population."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4.5))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for q in res.populations:
        c = colours[q.index % len(colours)]
        g = [h["generation"] for h in q.history]
        ax.plot(g, [h["best"] for h in q.history], "-o", color=c, ms=3, label=f"pop {q.index} best")
        ax.plot(
            g, [h["mean"] for h in q.history], "--", color=c, alpha=0.7, label=f"pop {q.index} mean"
        )
    ax.set_yscale("log")
    ax.set_xlabel("generation")
    ax.set_ylabel(f"fitness {FITNESS_SCALE_S:g} s / (t + ρc)")
    ax.set_title(title, fontsize=8, wrap=True)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7, ncol=2, loc="upper left")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


# -- command line ---------------------------------------------------------------------------
def _bar(s: Settings, p: params_mod.Params):
    from tqdm import tqdm

    total = s.populations * s.size * p.ltl.max_generations
    return tqdm(total=total, unit="eval", file=sys.stderr, dynamic_ncols=True, mininterval=0.5)


def _progress(bar, s: Settings, p: params_mod.Params) -> Callable[[dict], None]:
    rho = p.ltl.rho
    t0 = time.perf_counter()

    def update(ev: dict) -> None:
        pops = ev["populations"]
        if "result" in ev:
            bar.update(1)
        active = [q for q in pops if not q.done]
        # the bar's total: done, plus at most what the active populations have left
        kept = 0 if p.ltl.reevaluate_elite else min(p.ltl.elite, s.size)
        bred = s.size - kept  # evaluations a later generation needs
        bar.total = bar.n + sum(
            sum(not r.evaluated for r in q.robots)
            + (p.ltl.max_generations - q.generation - 1) * bred
            for q in active
        )
        shown = active or pops
        fits = [fitness(r, rho) for q in shown for r in q.robots if r.evaluated]
        rate = ev["evaluations"] / max(time.perf_counter() - t0, 1e-9)
        gens = sorted({q.generation for q in shown})
        bar.set_description(
            f"pops {len(active)}/{len(pops)} gen {gens[0]}"
            + (f"-{gens[-1]}" if len(gens) > 1 else ""),
            refresh=False,
        )
        if fits:
            bar.set_postfix(
                best=f"{max(fits):.2f}",
                mean=f"{np.mean(fits):.2f}",
                evals_s=f"{rate:.1f}",
                refresh=False,
            )

    return update


def main(args: argparse.Namespace) -> int:
    """The ``zenstage evolve`` entry (options from tools/commands.py)."""
    try:
        return _main(args)
    except KeyboardInterrupt:  # before the first generation (later ones are caught inside)
        ckpt = checkpoint_path(Path(args.out))
        print(_interrupted(ckpt), file=sys.stderr)
        return EXIT_INTERRUPTED


def _interrupted(ckpt: Path) -> str:
    if ckpt.exists():
        return f"zenstage evolve: interrupted; the same command resumes from {ckpt}"
    return "zenstage evolve: interrupted before the first checkpoint; the same command starts again"


def _main(args: argparse.Namespace) -> int:
    try:
        s = settings_from(args)
        p = params_mod.load(s.params)
        for world in s.worlds:
            check_world(world)
        out = Path(args.out)
        if not out.parent.exists():
            raise EvolveError(f"--out {out}: no such directory {out.parent}")
        ckpt = checkpoint_path(out)
        resumed = load_checkpoint(ckpt, s) is not None  # refuse another evolution's now
        if not resumed and not getattr(args, "force", False) and check_output(out, fingerprint(s)):
            print(
                f"zenstage evolve: {out} is done (this evolution's result); --force evolves "
                "it again",
                file=sys.stderr,
            )
            return 0
        executor = make_executor(args.workers, args.scheduler)
    except (UserError, params_mod.ParamsError) as e:
        print(f"zenstage evolve: {e}", file=sys.stderr)
        return EXIT_USER_ERROR
    if resumed:
        print(f"zenstage evolve: resuming from {ckpt}", file=sys.stderr)
    bar = _bar(s, p)
    try:
        res = evolve(s, out, executor, _progress(bar, s, p))
    except UserError as e:
        bar.close()
        print(f"zenstage evolve: {e}", file=sys.stderr)
        return EXIT_USER_ERROR
    except KeyboardInterrupt:
        executor.interrupt()
        bar.close()
        print(_interrupted(ckpt), file=sys.stderr)
        return EXIT_INTERRUPTED
    finally:
        executor.close()
    bar.close()
    genome_mod.write(out, res.sets, header(s, out, res, p))
    png = out.with_suffix(".png")
    plot(res, png, "best (solid) and mean (dashed) fitness per generation\n" + command_line(s, out))
    ckpt.unlink(missing_ok=True)
    for q, st in zip(res.populations, res.sets, strict=True):
        print(
            f"evolve: population {q.index}: best t {st.task_time:g} s, {st.collisions} "
            f"collisions after {q.generation + 1} generations"
        )
    print(
        f"evolve: {res.evaluations} evaluations in {res.wall_s:.1f} s "
        f"({res.evaluations / max(res.wall_s, 1e-9):.1f}/s on {executor.workers} workers); "
        f"wrote {out} and {png}"
    )
    return 0
