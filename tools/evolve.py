"""``zenstage evolve``: the LTL phase, a reinforcement-learning-assisted GA on the e-puck.

    zenstage evolve [--world worlds/training.world] [--populations 5] [--size 10]
                    [--mutation 0.05] [--seed N] [--out FILE] [--params FILE]
                    [--workers K | --scheduler tcp://HOST:8786]

The transfer paper's sec. 3.2 and ais-spec sec. 4. Each of ``--populations`` populations of
``--size`` robots evolves on its own (they never interbreed); a robot is one behaviour set, one
behaviour per antigen. A generation:

1. every new robot is evaluated: the real e-puck platform module and STL loop drive it through
   the in-process transport until it reaches the goal or ``[ltl] time_limit_s`` passes (a
   time-out scores that time). During the run the STL reinforcement scores each behaviour it
   uses, and one whose score falls below ``[ltl] replace_below`` is replaced at once by a random
   new behaviour (the "RL-assisted" part); the robot keeps what the run left it (behaviours and
   final scores);
2. eq. (1) with ``[ltl] rho`` (the paper's rho = 1) gives each robot's relative fitness mu;
3. the ``[ltl] elite`` fittest robots pass unchanged; every other child has two different
   parents drawn by roulette wheel on mu. For each antigen the child takes one parent's
   behaviour, or, when both parents' behaviours have the same type T, their average (numeric
   attributes and score averaged, D from either); then each attribute is set to a random legal
   value with probability ``--mutation``;
4. a population stops when one of its robots has reached the goal in every world in each of
   its last ``[ltl] converge_runs`` evaluations, or after ``[ltl] max_generations``; an attempt
   that has not reached the goal within ``[ltl] restart_generations`` starts again from new
   random robots.

That robot (or, at the generation limit, the one with the longest such run, else the fittest)
of each population becomes one set of the genetic sequence file, its header
holding the task time and collisions of that robot's evaluation. Evaluations fan out to local
processes (``--workers``, default all cores) or a Dask cluster (``--scheduler``). After each
generation the whole state (robots, generators, history) is checkpointed to ``OUT.checkpoint``;
the same command resumes from it and writes the same file as an uninterrupted run.
``OUT``'s ``.png`` sibling plots best and mean fitness per generation for each population.

Every random choice comes from ``--seed``: the GA of population p draws from its own generator,
and the evaluation of robot k of generation g of population p from a seed of its own, so the
result does not depend on the number of workers or the order in which evaluations finish.
"""

from __future__ import annotations

import argparse
import json
import math
import shlex
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..client.stl import genome as genome_mod
from ..client.stl import params as params_mod
from ..client.stl.genome import BehaviourSet
from .checkpoint import checkpoint_path, load_checkpoint, save_checkpoint
from .common import (
    EXIT_INTERRUPTED,
    EXIT_USER_ERROR,
    UserError,
    params_digest,
    resolve_world,
    version,
    world_digest,
)
from .evaluation import evaluate, make_task
from .executors import Executor, make_executor
from .ga import (
    FITNESS_SCALE_S,
    Population,
    Settings,
    close_generation,
    eval_seed,
    fitness,
    initial_populations,
)

#: Every robot runs in all three (chosen): the training world and its mirror image, whose
#: route runs the other way round, so a one-direction wall follower cannot win; and the open
#: room, whose block among obstacles must be searched for (issue 23: the room chain never asks
#: for a search of open space, so no set had one).
DEFAULT_WORLDS = (
    "worlds/training.world",
    "worlds/training-mirror.world",
    "worlds/training-open.world",
)


class EvolveError(UserError):
    """A bad option, world, parameter file or checkpoint: one line for the user."""


# -- the GA driver --------------------------------------------------------------------------
@dataclass
class Result:
    sets: list[BehaviourSet]
    populations: list[Population]
    evaluations: int  # evaluations run by this invocation (not those before a resume)
    wall_s: float


def _tasks(s: Settings, pops: list[Population], p: params_mod.Params) -> list[dict]:
    """The evaluations the active populations' new robots need. A robot's first run may
    replace behaviours (the RL-assisted part); an elite's re-run, unless ``[ltl]
    elite_replaces``, runs its set as it is, so its goals certify the set the file stores."""
    return [
        make_task(
            [q.index, k],
            s.worlds,
            s.params,
            eval_seed(s.seed, q.index, q.generation, k),
            r,
            replace=r.evaluations == 0 or p.ltl.elite_replaces,
        )
        for q in pops
        if not q.done
        for k, r in enumerate(q.robots)
        if not r.evaluated
    ]


def evolve(
    s: Settings,
    out: Path,
    executor: Executor,
    progress: Callable[[dict], None] | None = None,
) -> Result:
    """Run (or resume) the evolution to the end; checkpoints after each generation."""
    p = params_mod.load(s.params)
    ckpt = checkpoint_path(out)
    pops = load_checkpoint(ckpt, s) or initial_populations(s, p)
    t0 = time.perf_counter()
    n_eval = 0
    while not all(q.done for q in pops):
        tasks = _tasks(s, pops, p)
        for res in executor.imap(evaluate, tasks):
            qi, k = res["key"]
            pops[qi].robots[k].absorb(res)
            n_eval += 1
            if progress is not None:
                progress({"result": res, "populations": pops, "evaluations": n_eval})
        for q in pops:
            if not q.done:
                close_generation(q, s, p)
        save_checkpoint(ckpt, s, pops)
        if progress is not None:
            progress({"generation_done": True, "populations": pops, "evaluations": n_eval})
    sets = []
    for q in pops:
        best = q.chosen(p.ltl.rho)
        sets.append(
            BehaviourSet(
                q.index,
                float(best.task_time),
                int(math.floor(float(best.collisions) + 0.5)),
                tuple(best.behaviours),
            )
        )
    return Result(sets, pops, n_eval, time.perf_counter() - t0)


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
    return shlex.join(args)


#: Parameter sections the LTL phase never reads: they do not change an evolution's result.
LTL_UNREAD = ("pioneer", "idiotypic", "genome")
FINGERPRINT_TAG = "fingerprint: "


def fingerprint(s: Settings) -> dict:
    """What determines an evolution's result, by content (the same world by another path is
    the same evolution): the file header keeps it, so a rerun knows it is done."""
    return {
        "worlds": [world_digest(w) for w in s.worlds],
        "populations": s.populations,
        "size": s.size,
        "mutation": s.mutation,
        "seed": s.seed,
        "params": params_digest(s.params, LTL_UNREAD),
        "version": version(),
    }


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
    diff = [f"{k} {old.get(k)!r} (now {v!r})" for k, v in fp.items() if old.get(k) != v]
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
    for q in res.populations:
        h = q.history[-1]
        lines.append(
            f"population {q.index}: {q.generation + 1} generations ({q.restarts} restarts), "
            f"best fitness {h['best']:.3f} ({FITNESS_SCALE_S:g} / (t + rho c)), "
            f"{h['goals']}/{s.size} robots reached the goal in the last; its set did in its "
            f"last {h['best_streak']} evaluations in a row"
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
    return Settings(worlds, args.populations, args.size, args.mutation, args.seed, args.params)


def _check_world(world: str) -> None:
    """Load the world once here, so a bad file is one line now, not a worker's traceback: it
    must have an e-puck named r0 (the LTL phase evolves e-puck behaviours) and a goal zone
    its route can reach."""
    from ..client.platforms.epuck import EpuckRobot
    from ..server import world as world_mod
    from ..server.devices import DeviceServer
    from ..server.worldfile import WorldFileError
    from .route import Route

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


def main(args: argparse.Namespace) -> int:
    """The ``zenstage evolve`` entry (arguments from tools/cli.py)."""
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
            _check_world(world)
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
