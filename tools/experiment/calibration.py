"""The calibration's runs (``zenstage calibrate``, ``calibrate.py``): the Pioneer's calibration
worlds, the e-puck's marks, and :class:`Calibration`, which runs every candidate of a step in
them, keeps each record in ``runs.jsonl`` (reused when the same parameters, world, genome and
version come again) and writes the report's tables.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import sys
from pathlib import Path

import numpy as np

from ...client.stl import genome as genome_mod
from ...client.stl import params as params_mod
from ...client.stl.network import RL
from ..common import file_digest, version, world_digest
from ..worldgen import derived as worldgen
from .candidates import COMPETENT_SHARE, MODES, Candidate, Step, merged, toml_text
from .runs import pair_seed, run_job, shown, world_path
from .transfer import RUNS_FILE, append, read_done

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
                    "world_file": shown(file),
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
                    if Path(rec["genome"]).is_absolute():  # a set-k.txt in an OUT elsewhere
                        rec["genome"] = shown(Path(rec["genome"]), self.out)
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
            of = shown(Path(genome), self.out)
            genome_mod.write(one, [dataclasses.replace(st, index=0)], f"set {k} of {of}")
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
