"""``zenstage calibrate``: choose the Pioneer-side constants on calibration worlds, by evidence.

    zenstage calibrate [--runs 20] [--genome FILE] [--out results/calibration] [--seed 1000]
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
the choices, and ``OUT/<step>-<candidate>.toml`` each candidate's parameters. The last line
says whether ``client/stl/defaults.toml`` holds the choices. The same command resumes an
interrupted calibration, and a candidate whose parameters an earlier step already ran reuses
those runs.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..client.stl import genome as genome_mod
from ..client.stl import params as params_mod
from ..client.stl.network import IDIOTYPIC, RL
from . import worldgen
from .common import (
    EXIT_INTERRUPTED,
    EXIT_USER_ERROR,
    GENOME,
    UserError,
    file_digest,
    version,
    world_digest,
)
from .executors import make_executor
from .experiment import RUNS_FILE, _shown, append, pair_seed, read_done, run_job, world_path

CALIBRATION = worldgen.WORLDS / "calibration"
#: The Pioneer's calibration worlds (short name -> file).
WORLDS = {
    "training-pioneer": CALIBRATION / "training-pioneer.world",
    "clutter": CALIBRATION / "clutter.world",
    "open-pioneer": worldgen.OPEN_PIONEER,
}
#: The e-puck's own worlds, the rooms and the open room, run with the defaults as the mark to
#: compare with (the whole genome, and each set alone).
EPUCK_WORLDS = {"training": worldgen.TRAINING, "training-open": worldgen.OPEN}
MODES = (IDIOTYPIC, RL)
REPORT_FILE = "calibration.md"


class CalibrateError(UserError):
    """A bad option or file: one line for the user."""


@dataclass(frozen=True)
class Candidate:
    name: str
    values: dict  # section -> key -> value, written over what earlier steps chose


@dataclass(frozen=True)
class Step:
    name: str
    question: str
    candidates: tuple[Candidate, ...]
    #: the modes the step's knobs act on (and its runs use)
    modes: tuple[str, ...] = MODES


def _similar(tau: float) -> Candidate:
    return Candidate(
        f"similar-tau{tau:g}", {"pioneer": {"kinematics": "similar", "similarity_tau": tau}}
    )


#: The paper's reading of every knob the steps turn (the start of the first step).
PAPER = {
    "pioneer": {
        "hull_relative": False,
        "stall_is_collision": False,
        "sonar_sides": "paper",
        "obstacle_m": 0.15,
        "collision_m": 0.04,
        "kinematics": "paper",
    },
    "selection": {"min_score": 0.0, "keep_current": False},
    "reinforcement": {"restore": 0.0},
    "genome": {"unfinished_weight": 0.0},
}
#: tau1 and tau2 of the e-puck (IR 250 and 2400: 2.90 and 0.43 cm from the sensor by Webots'
#: table, 2.56 and 0.09 cm from the hull, the sensors sitting 3.4 mm inside it) times k = 6.3.
SCALED_THRESHOLDS = {"obstacle_m": 0.16, "collision_m": 0.006}

#: The sensing step's candidates: (hull_relative, stall_is_collision, sonar_sides).
SENSING_KEYS = ("hull_relative", "stall_is_collision", "sonar_sides")
SENSING = {
    "paper": (False, False, "paper"),
    "hull": (True, False, "paper"),
    "hull+stall": (True, True, "paper"),
    "axle": (False, False, "axle"),
    "axle+hull+stall": (True, True, "axle"),
}
#: A set is competent when it reaches the e-puck's goal alone in at least this share of its
#: runs (the issue's "most seeded runs"); each competent set is then run alone on the Pioneer.
COMPETENT_SHARE = 0.5

STEPS = (
    Step(
        "fitness",
        "eq. (1)'s t for a set that never reached the goal in the LTL phase: its time limit "
        "(the paper's t), or t e^w, the LTL's cost of a time-out that covered none of the route",
        tuple(
            Candidate(name, {"genome": {"unfinished_weight": w}})
            for name, w in (("paper", 0.0), ("w=1.5", 1.5), ("w=3", 3.0))
        ),
    ),
    Step(
        "sensing",
        "what the sonars read (blocks 4 and 7): raw ranges or ranges from the hull, a stall "
        "read as a collision, and each sonar's side by the paper's grouping or by the axle",
        tuple(
            Candidate(name, {"pioneer": dict(zip(SENSING_KEYS, values, strict=True))})
            for name, values in SENSING.items()
        ),
    ),
    Step(
        "thresholds",
        "tau1 and tau2: the paper's 0.15 and 0.04 m, or the e-puck's scaled by k = 6.3",
        (
            Candidate("paper", {"pioneer": {"obstacle_m": 0.15, "collision_m": 0.04}}),
            Candidate("scaled", {"pioneer": SCALED_THRESHOLDS}),
        ),
    ),
    Step(
        "selection",
        "whether an antibody that scores about 0 for the antigen may run, ties keep the "
        "running antibody, and an exhausted antigen's scores are restored",
        (
            Candidate(
                "spec",
                {
                    "selection": {"min_score": 0.0, "keep_current": False},
                    "reinforcement": {"restore": 0.0},
                },
            ),
            Candidate(
                "gated",
                {
                    "selection": {"min_score": 1.0, "keep_current": True},
                    "reinforcement": {"restore": 0.5},
                },
            ),
        ),
    ),
    Step(
        "kinematics",
        "the paper's eq. (2)/(3), or the e-puck scaled by k = 6.3 and slowed by tau",
        (
            Candidate("paper", {"pioneer": {"kinematics": "paper"}}),
            _similar(1.5),
            _similar(2.0),
            _similar(3.0),
            _similar(4.0),
        ),
    ),
    Step(
        "network",
        "the idiotypic constants k1 (stimulation) and b (concentration growth), which were "
        "chosen on the e-puck; idiotypic runs only",
        tuple(
            Candidate(f"k1={k1:g},b={b:g}", {"idiotypic": {"k1": k1, "b": b}})
            for k1 in (0.01, 0.05, 0.2)
            for b in (0.0005, 0.002, 0.008)
        ),
        modes=(IDIOTYPIC,),
    ),
)


def merged(base: dict, over: dict) -> dict:
    out = {s: dict(v) for s, v in base.items()}
    for s, v in over.items():
        out.setdefault(s, {}).update(v)
    return out


def _toml_value(v: bool | int | float | str) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v)
    return repr(v)


def toml_text(values: dict) -> str:
    """A parameter file holding ``values`` (sections of keys)."""
    lines = []
    for section in sorted(values):
        lines.append(f"[{section}]")
        lines += [f"{k} = {_toml_value(values[section][k])}" for k in sorted(values[section])]
        lines.append("")
    return "\n".join(lines)


def _jobs(
    world: str, file: Path, platform: str, genome: str, params: str, args, modes=MODES
) -> list[dict]:
    jobs = []
    for k in range(args.runs):
        seed = pair_seed(args.seed, world, k)
        for mode in modes:
            jobs.append(
                {
                    "world": world,
                    "world_file": _shown(file),
                    "platform": platform,
                    "mode": mode,
                    "run": k,
                    "seed": seed,
                    "genome": genome,
                    "limit": args.limit,
                    "params": params,
                    "inprocess": True,
                }
            )
    return jobs


def _key(rec: dict) -> tuple:
    """What determines a run: the same parameters in another step are the same run. The
    genome and the world count by content (a genome evolved again into the same file, or a
    rewritten set-k.txt, is another run), and so does zenstage's version."""
    return (
        rec.get("params_sha"),
        rec["world"],
        rec.get("world_sha"),
        rec["mode"],
        int(rec["run"]),
        int(rec["seed"]),
        rec.get("genome_sha"),
        rec.get("version"),
    )


def _content(job: dict) -> dict:
    """The content digests (and version) a job's record is kept under."""
    return {
        "world_sha": world_digest(str(world_path(job["world_file"]))),
        "genome_sha": file_digest(job["genome"]),
        "version": version(),
    }


def score(rs: list[dict]) -> tuple[int, float]:
    """Goals (more is better) and mean task time (less is better) of a candidate's runs."""
    return sum(r["outcome"] == "goal" for r in rs), float(np.mean([r["t"] for r in rs]))


def _cell(rs: list[dict]) -> str:
    if not rs:
        return "–"
    g = sum(r["outcome"] == "goal" for r in rs)
    t = np.mean([r["t"] for r in rs])
    c = np.mean([r["c"] for r in rs])
    return f"{g}/{len(rs)}, {t:.0f} s, {c:.1f} c"


class Calibration:
    """Runs the steps, keeps every record, remembers the choices."""

    def __init__(self, args: argparse.Namespace, out: Path, executor) -> None:
        self.args, self.out, self.executor = args, out, executor
        self.runs_path = out / RUNS_FILE
        self.done = {_key(r): r for r in read_done(self.runs_path)}
        self.lines: list[str] = []
        self.ran = 0

    def _run(self, jobs: list[dict], tag: dict) -> list[dict]:
        """Every job's record (from runs.jsonl when it is there already)."""
        contents: dict[tuple[str, str], dict] = {}  # one digest per world and genome file

        def content(job: dict) -> dict:
            at = (job["world_file"], job["genome"])
            if at not in contents:
                contents[at] = _content(job)
            return contents[at]

        recs, todo, keys = {}, [], []
        for j in jobs:
            k = _key({**j, **content(j), **tag})
            keys.append(k)
            if k in self.done:
                recs[k] = self.done[k]
            else:
                todo.append(j)
        if todo:
            from tqdm import tqdm

            bar = tqdm(
                total=len(todo),
                unit="run",
                file=sys.stderr,
                mininterval=0.5,
                desc=f"{tag['step']} {tag['candidate']}",
                dynamic_ncols=True,
            )
            with open(self.runs_path, "a", encoding="utf-8") as fh:
                for rec in self.executor.imap(run_job, todo):
                    rec.update(content(rec))
                    rec.update(tag)
                    rec.pop("path", None)  # calibration keeps figures, not trails
                    append(fh, rec)
                    self.done[_key(rec)] = rec
                    recs[_key(rec)] = rec
                    self.ran += 1
                    bar.update(1)
            bar.close()
        return [recs[k] for k in keys]

    def _params_file(self, name: str, values: dict) -> tuple[str, str]:
        """Write a candidate's parameter file; returns it and the hash of every parameter it
        gives the controller (defaults included: a changed default is a different run)."""
        text = toml_text(values)
        path = self.out / f"{name}.toml"
        path.write_text(text, encoding="utf-8")
        effective = dataclasses.asdict(params_mod.load(path))  # refused: a bug here
        blob = json.dumps(effective, sort_keys=True).encode()
        return str(path), hashlib.sha256(blob).hexdigest()[:16]

    def reference(self, genome: str) -> list[dict]:
        """The e-puck in its training worlds with the defaults (the mark to compare with)."""
        path, sha = self._params_file("reference-epuck", {})
        tag = {"step": "reference", "candidate": "epuck", "params_sha": sha}
        recs = []
        for name, file in EPUCK_WORLDS.items():
            recs += self._run(_jobs(name, file, "epuck", genome, path, self.args), tag)
        self.lines += [
            "## Reference: the e-puck in its training worlds (defaults)",
            "",
            "| mode | " + " | ".join(EPUCK_WORLDS) + " |",
            "|---|" + "---|" * len(EPUCK_WORLDS),
            *[
                f"| {m} | "
                + " | ".join(
                    _cell([r for r in recs if r["mode"] == m and r["world"] == w])
                    for w in EPUCK_WORLDS
                )
                + " |"
                for m in MODES
            ],
            "",
        ]
        return recs

    def sets_alone(self, genome: str) -> list[dict]:
        """Each behaviour set alone (RL, no network) on the e-puck in its training worlds (the
        rooms and the open room): how competent the LTL phase made every set, not only the
        best one."""
        g = genome_mod.read(genome)
        path, sha = self._params_file("reference-epuck", {})
        rows = []
        every = []
        for k, st in enumerate(g.sets):
            one = self.out / f"set-{k}.txt"
            genome_mod.write(one, [dataclasses.replace(st, index=0)], f"set {k} of {genome}")
            tag = {"step": "sets-alone", "candidate": f"set-{k}", "params_sha": sha}
            cells = []
            for name, file in EPUCK_WORLDS.items():
                recs = self._run(_jobs(name, file, "epuck", str(one), path, self.args, (RL,)), tag)
                cells.append(_cell(recs))
                every += recs
            rows.append(f"| {k} | " + " | ".join(cells) + " |")
        self.lines += [
            "## Each set alone: the e-puck in its training worlds, RL only (no network)",
            "",
            "| set | " + " | ".join(EPUCK_WORLDS) + " |",
            "|---|" + "---|" * len(EPUCK_WORLDS),
            *rows,
            "",
        ]
        return every

    def transfer_alone(self, genome: str, alone: list[dict], values: dict) -> list[dict]:
        """Each competent set alone (RL, no network) on the Pioneer in the calibration worlds,
        under ``values`` (the constants the steps chose): the translation of one behaviour
        set, apart from the network's mixing of sets. A mark to read, not a choice."""
        g = genome_mod.read(genome)
        competent = [
            k
            for k in range(g.n)
            if (rs := [r for r in alone if r["candidate"] == f"set-{k}"])
            and sum(r["outcome"] == "goal" for r in rs) >= COMPETENT_SHARE * len(rs)
        ]
        self.lines += [
            "## Each competent set alone on the Pioneer, RL only, under the chosen constants",
            "",
            f"Competent: the sets that reached the e-puck's goal alone in at least "
            f"{COMPETENT_SHARE:.0%} of their runs above ({', '.join(map(str, competent)) or 'none'}"
            "). The cells are the translation of one set, without the network's mixing of sets.",
            "",
        ]
        if not competent:
            return []
        self.lines += [
            "| set | " + " | ".join(WORLDS) + " |",
            "|---|" + "---|" * len(WORLDS),
        ]
        path, sha = self._params_file("transfer-alone", values)
        every = []
        for k in competent:
            one = self.out / f"set-{k}.txt"
            tag = {"step": "transfer-alone", "candidate": f"set-{k}", "params_sha": sha}
            cells = []
            for world, file in WORLDS.items():
                jobs = _jobs(world, file, "pioneer", str(one), path, self.args, (RL,))
                recs = self._run(jobs, tag)
                cells.append(_cell(recs))
                every += recs
            self.lines.append(f"| {k} | " + " | ".join(cells) + " |")
        self.lines.append("")
        return every

    def step(self, step: Step, base: dict, genome: str) -> tuple[dict, Candidate]:
        """Try each candidate of ``step`` on ``base``; returns the new base and the winner."""
        rows, best = [], None
        for cand in step.candidates:
            values = merged(base, cand.values)
            path, sha = self._params_file(f"{step.name}-{cand.name}", values)
            tag = {"step": step.name, "candidate": cand.name, "params_sha": sha}
            recs = []
            for world, file in WORLDS.items():
                jobs = _jobs(world, file, "pioneer", genome, path, self.args, step.modes)
                recs += self._run(jobs, tag)
            g, t = score(recs)
            cells = [
                _cell([r for r in recs if r["world"] == w and r["mode"] == m])
                for w in WORLDS
                for m in step.modes
            ]
            rows.append((cand, g, t, cells))
            if best is None or (g, -t) > (best[1], -best[2]):
                best = (cand, g, t)
        heads = [f"{w} {m}" for w in WORLDS for m in step.modes]
        self.lines += [
            f"## Step {step.name}: {step.question}",
            "",
            "| candidate | goals | mean t (s) | " + " | ".join(heads) + " |",
            "|---|---|---|" + "---|" * len(heads),
        ]
        for cand, g, t, cells in rows:
            mark = " **(chosen)**" if cand is best[0] else ""
            self.lines.append(f"| {cand.name}{mark} | {g} | {t:.0f} | " + " | ".join(cells) + " |")
        self.lines.append("")
        return merged(base, best[0].values), best[0]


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
    """The ``zenstage calibrate`` entry (arguments from tools/cli.py)."""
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
        f"`zenstage calibrate --runs {args.runs} --seed {args.seed} --genome {genome}"
        + (f" --limit {args.limit:g}" if args.limit is not None else "")
        + "`: "
        f"{args.runs} pair seeds per world from seed {args.seed}, both modes, in "
        + ", ".join(f"`{_shown(f)}`" for f in WORLDS.values())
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
