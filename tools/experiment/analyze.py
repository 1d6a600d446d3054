"""``zenstage analyze RUNS.jsonl``: why runs went as they did, per world and mode.

Each run record of ``zenstage experiment`` (and of ``zenstage calibrate``) carries the
diagnostics of :mod:`zenstage.client.stl.diagnostics` under ``diag`` and its route progress
under ``progress``. This prints, and the experiment's report writes to ``diagnostics.md``, per
world and mode:

- goals, mean route progress (1 = at the goal), mean time stalled and the runs that ended
  pinned against something;
- antibody switches per minute, the share of cycles with the target in view and of cycles that
  ran an antibody whose score for the antigen was about zero;
- which sets ran (share of cycles per set);
- the share of cycles per antigen and per behaviour type.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from ...client.stl.antigens import NAMES as ANTIGEN_NAMES
from ...client.stl.behaviours import NAMES as TYPE_NAMES
from ..common import EXIT_USER_ERROR, UserError
from .labels import MODE_LABELS, worlds_of

#: Short column headings for the eight antigens (file codes 0..7).
ANTIGEN_HEADS = ("unseen", "seen", "obst R", "obst B", "obst L", "coll R", "coll B", "coll L")
TYPE_HEADS = ("wander 1", "wander 2", "turn fwd", "spot", "turn back", "track")


class AnalyzeError(UserError):
    """A missing or unreadable run file: one line for the user."""


def read(path: Path) -> list[dict]:
    """The run records of a JSON-lines file; a line that is not a record is file:line."""
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as e:
        raise AnalyzeError(f"{path}: cannot read ({getattr(e, 'strerror', None) or e})") from None
    out = []
    for n, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            rec = json.loads(line)
        except json.JSONDecodeError:
            if n == len(lines):  # a run cut short mid-write
                break
            raise AnalyzeError(f"{path}:{n}: not a JSON run record") from None
        if not isinstance(rec, dict) or not {"world", "mode", "outcome"} <= rec.keys():
            raise AnalyzeError(f"{path}:{n}: expected a run record with world, mode, outcome")
        out.append(rec)
    return out


def _mean(rs: Sequence[Mapping], key: str) -> float:
    vals = [r["diag"][key] for r in rs]
    return float(np.mean(vals)) if vals else float("nan")


def group(records: Sequence[Mapping]) -> dict[tuple[str, str], list[Mapping]]:
    """Records with diagnostics by (world, mode), worlds in first-seen order."""
    out: dict[tuple[str, str], list[Mapping]] = {}
    for w in worlds_of(records):
        for mode in MODE_LABELS:
            rs = [r for r in records if r["world"] == w and r["mode"] == mode and "diag" in r]
            if rs:
                out[(w, mode)] = rs
    return out


def summary(rs: Sequence[Mapping]) -> dict:
    """The figures of one (world, mode) group (shares in 0..1)."""
    n_sets = max(len(r["diag"]["sets"]) for r in rs)
    sets = np.zeros(n_sets)
    for r in rs:
        s = r["diag"]["sets"]
        sets[: len(s)] += s
    return {
        "runs": len(rs),
        "goals": sum(r["outcome"] == "goal" for r in rs),
        "progress": float(np.mean([r.get("progress", np.nan) for r in rs])),
        "stalled_s": _mean(rs, "stalled_s"),
        "pinned": sum(bool(r["diag"]["pinned"]) for r in rs),
        "switches_per_min": _mean(rs, "switches_per_min"),
        "seen": _mean(rs, "seen"),
        "zero_match": _mean(rs, "zero_match"),
        "sets": (sets / len(rs)).tolist(),
        "antigens": np.mean([r["diag"]["antigens"] for r in rs], axis=0).tolist(),
        "types": np.mean([r["diag"]["types"] for r in rs], axis=0).tolist(),
    }


def _pct(x: float) -> str:
    return f"{100 * x:.0f}"


def tables(records: Sequence[Mapping]) -> str:
    """The diagnostics as markdown: one table of run figures, one of antigens and types."""
    groups = group(records)
    if not groups:
        return "No run carries diagnostics (records from before zenstage recorded them).\n"
    head = (
        "| world | mode | goals | progress | stalled (s) | ended pinned | switches/min "
        "| target seen % | zero-match % | sets used % |\n"
        "|---|---|---|---|---|---|---|---|---|---|\n"
    )
    rows = []
    for (w, mode), rs in groups.items():
        s = summary(rs)
        sets = " / ".join(_pct(x) for x in s["sets"])
        rows.append(
            f"| {w} | {mode} | {s['goals']}/{s['runs']} | {s['progress']:.2f} "
            f"| {s['stalled_s']:.0f} | {s['pinned']}/{s['runs']} | {s['switches_per_min']:.0f} "
            f"| {_pct(s['seen'])} | {_pct(s['zero_match'])} | {sets} |"
        )
    shares_head = (
        "| world | mode | "
        + " | ".join(ANTIGEN_HEADS)
        + " | "
        + " | ".join(TYPE_HEADS)
        + " |\n|---|---|"
        + "---|" * (len(ANTIGEN_HEADS) + len(TYPE_HEADS))
        + "\n"
    )
    shares = []
    for (w, mode), rs in groups.items():
        s = summary(rs)
        cells = [_pct(x) for x in s["antigens"]] + [_pct(x) for x in s["types"]]
        shares.append(f"| {w} | {mode} | " + " | ".join(cells) + " |")
    legend = (
        "Antigens (% of cycles): "
        + ", ".join(f"{h} = {n}" for h, n in zip(ANTIGEN_HEADS, ANTIGEN_NAMES, strict=True))
        + ". Behaviour types (% of cycles): "
        + ", ".join(f"{h} = {TYPE_NAMES[k + 1]}" for k, h in enumerate(TYPE_HEADS))
        + ". Sets used: % of cycles per behaviour set, set 0 first. Progress: share of the "
        "shortest route to the goal covered at best. Ended pinned: stalled in at least half "
        "of the last 30 s. Zero-match: cycles whose antibody scored below 1 for the antigen."
    )
    return (
        head + "\n".join(rows) + "\n\n" + shares_head + "\n".join(shares) + "\n\n" + legend + "\n"
    )


def write(records: Sequence[Mapping], path: str | Path) -> Path:
    """``diagnostics.md`` for the report."""
    p = Path(path)
    p.write_text("# Diagnostics per world and mode\n\n" + tables(records), encoding="utf-8")
    return p


def main(args: argparse.Namespace) -> int:
    """The ``zenstage analyze`` entry."""
    path = Path(args.runs)
    if path.is_dir():
        path = path / "runs.jsonl"
    try:
        if not path.exists():
            raise AnalyzeError(f"{path}: no such file (give a runs.jsonl or its folder)")
        records = read(path)
        if not records:  # (a lone torn line is dropped by read)
            empty = not path.read_text(encoding="utf-8").strip()
            what = "the file is empty" if empty else "its one line is cut short"
            raise AnalyzeError(f"{path}: holds no run records ({what})")
    except AnalyzeError as e:
        print(f"zenstage analyze: {e}", file=sys.stderr)
        return EXIT_USER_ERROR
    sys.stdout.write(tables(records))
    return 0
