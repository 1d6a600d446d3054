"""The transfer experiment on a suite of generated worlds (``zenstage experiment --suite DIR``).

A suite is a folder of world files named ``FAMILY-NN.world`` (``zenstage worldgen`` makes
them; ``worlds/suite/`` is the fixed test suite). ``--runs R`` gives each family R pair seeds,
spread over its worlds in turn (run k of a family with W worlds goes to its world k mod W, so
30 runs over 10 worlds are 3 a world). Every mode of run k shares its pair seed,
``pair_seed(--seed, FAMILY, k)``, so the modes meet the same world, layout (an arena re-places
its models from the seed) and noise: the data are paired by pair seed, and a record's run
index is its family's k, unique in the family.

The report (``write_report``) gives Table 2's statistics per family, pooled over its worlds
(sigma, good and bad over the family's runs), then per world, every t-test paired by pair
seed: ``table2.md``/``table2.csv``, box plots per family (``boxplots.png``) and Fig. 3's
trails per world (``trails-<world>.png``).
"""

from __future__ import annotations

import csv
import math
import re
from collections.abc import Mapping, Sequence
from pathlib import Path

from ..common import UserError
from . import stats

#: A suite world's file name: its family, a dash and its number.
_NAME = re.compile(r"^(?P<family>.+)-(?P<number>\d+)$")
#: The families in the order tables show them (others after, by name).
FAMILY_ORDER = ("maze", "arena")
CSV_FIELDS = (
    "group",
    "kind",
    "family",
    "worlds",
    "mode",
    "n",
    "t_mean_s",
    "c_mean",
    "phi_mean_s",
    "good_pct",
    "bad_pct",
    "fail_pct",
    "sigma_s_per_collision",
    "compared",
    "n_pairs",
    "p_t",
    "p_c",
    "p_phi",
)


def family_of(world: str) -> str:
    """The family of a suite world (``maze-03`` -> ``maze``); a name without a number is its
    own family."""
    m = _NAME.match(world)
    return m.group("family") if m else world


def world_files(folder: str | Path) -> list[str]:
    """The suite's world files, by name; a missing or empty folder is a UserError."""
    d = Path(folder)
    if not d.is_dir():
        raise UserError(f"--suite {folder}: no such folder")
    files = sorted(d.glob("*.world"))
    if not files:
        raise UserError(f"--suite {folder}: no .world files in it")
    return [str(f) for f in files]


def families(worlds: Sequence[str]) -> dict[str, list[str]]:
    """Family -> its worlds' short names (sorted), families in FAMILY_ORDER then by name."""
    out: dict[str, list[str]] = {}
    for w in sorted(worlds):
        out.setdefault(family_of(w), []).append(w)
    order = [f for f in FAMILY_ORDER if f in out] + sorted(f for f in out if f not in FAMILY_ORDER)
    return {f: out[f] for f in order}


def pooled(records: Sequence[Mapping]) -> list[dict]:
    """The records with their family for their world (suite worlds only: named FAMILY-NN)."""
    return [{**r, "world": family_of(r["world"])} for r in records if _NAME.match(r["world"])]


def _modes(rs: Sequence[Mapping]) -> list[str]:
    have = {r["mode"] for r in rs}
    return [m for m in stats.MODES if m in have]


def _tests(s: Mapping) -> dict[str, Mapping]:
    """Idiotypic's tests against each other mode: stats' ``tests``, or its one against rl."""
    if "tests" in s:
        return s["tests"]
    return {stats.MODES[1]: {"p": s["p"], "n_pairs": s["n_pairs"]}}


def _fmt(x: float | None, spec: str) -> str:
    return "–" if x is None or (isinstance(x, float) and math.isnan(x)) else spec.format(x)


def _sig(p: float) -> str:
    if math.isnan(p):
        return "n/a"
    star = "*" if stats.significant(p) else ""
    return f"{stats.confidence(p):.2f}{star} (p={p:.2g})"


def _num(x):
    return "" if x is None or (isinstance(x, float) and math.isnan(x)) else x


#: Per-mode columns: summary key, heading, format.
COLUMNS = (
    ("t", "t̄ (s)", "{:.1f}"),
    ("c", "c̄", "{:.2f}"),
    ("phi", "φ̄ (s)", "{:.1f}"),
    ("G", "G %", "{:.0f}"),
    ("B", "B %", "{:.0f}"),
    ("F", "F %", "{:.0f}"),
)
TESTED = ("t", "c", "phi")


def write_table(records: Sequence[Mapping], out_dir: str | Path) -> tuple[Path, Path]:
    """``table2.md`` and ``table2.csv``: each family pooled over its worlds, then each of its
    worlds, one row per mode; a mode's sig. cells test idiotypic against it."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    mine = [r for r in records if _NAME.match(r["world"])]
    if not mine:
        raise ValueError("no suite records (worlds named FAMILY-NN)")
    fams = families(sorted({r["world"] for r in mine}))
    pool = pooled(mine)
    modes = _modes(mine)
    first = stats.MODES[0]
    groups: list[tuple[str, str, str, int, Sequence[Mapping]]] = []
    for fam, worlds in fams.items():
        groups.append((fam, "family", fam, len(worlds), pool))
        groups += [(w, "world", fam, 1, mine) for w in worlds]
    head = ["family / world", "worlds", "mode", "n"]
    head += [h for _, h, _ in COLUMNS]
    head += [f"sig. {k.replace('phi', 'φ')}" for k in TESTED] + ["pairs", "σ (s)"]
    lines = [
        "# Table 2 on the test suite: each family pooled over its worlds, then each world",
        "",
        "| " + " | ".join(head) + " |",
        "|" + "---|" * len(head),
    ]
    rows = []
    for name, kind, fam, nw, rs in groups:
        s = stats.world_summary(rs, name, paired=True)
        tests = _tests(s)
        label = f"**{name.upper()}**" if kind == "family" else name
        for i, m in enumerate(modes):
            test = tests.get(m, {}) if m != first else {}
            p = test.get("p", {})
            cells = [label if i == 0 else "", str(nw) if i == 0 else "", m, str(s[m]["n"])]
            cells += [_fmt(s[m][k], spec) for k, _, spec in COLUMNS]
            cells += [_sig(p[k]) if test else "–" for k in TESTED]
            cells += [str(test.get("n_pairs")) if test else "–", f"{s['sigma']:.1f}"]
            lines.append("| " + " | ".join(cells) + " |")
            rows.append(
                {
                    "group": name,
                    "kind": kind,
                    "family": fam,
                    "worlds": nw,
                    "mode": m,
                    "n": s[m]["n"],
                    "t_mean_s": _num(s[m]["t"]),
                    "c_mean": _num(s[m]["c"]),
                    "phi_mean_s": _num(s[m]["phi"]),
                    "good_pct": _num(s[m]["G"]),
                    "bad_pct": _num(s[m]["B"]),
                    "fail_pct": _num(s[m]["F"]),
                    "sigma_s_per_collision": _num(s["sigma"]),
                    "compared": f"{first} vs {m}" if test else "",
                    "n_pairs": _num(test.get("n_pairs")),
                    **{f"p_{k}": _num(p.get(k)) for k in TESTED},
                }
            )
    lines += [
        "",
        "A family's rows pool the runs of all its worlds; a world's rows have its own runs. t̄ "
        "mean task time (s; a fail counts the time limit), c̄ mean collisions, φ̄ mean score of "
        "eq. (4) φ = (t + σ c) / 2 (lower is better), G % good, B % bad and F % failed runs "
        "(no goal within the limit), in percent of that mode's runs; σ, good and bad by "
        "tools/stats.py's rules (those of the S1-S3 Table 2), over the family's or the world's "
        "runs.",
        "",
        f"sig.: two-tailed t-test of {first} against the row's mode, paired by pair seed (run k "
        "of every mode shares its seed, so its world, layout and noise; pairs: how many), level "
        "100 (1 − p) % and p; * significant at 99 % (p < 0.01); n/a where the test is "
        "undefined (zero variance, fewer than 2 pairs).",
        "",
    ]
    md, cv = out / "table2.md", out / "table2.csv"
    md.write_text("\n".join(lines))
    with open(cv, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=CSV_FIELDS)
        w.writeheader()
        w.writerows(rows)
    return md, cv


def write_report(
    records: Sequence[Mapping], world_files: Mapping[str, str], out_dir: str | Path
) -> list[Path]:
    """The suite's report: table2.md/.csv (families, then worlds), boxplots.png per family,
    trails-<world>.png per world."""
    from . import figures

    md, cv = write_table(records, out_dir)
    box = figures.write_boxplots(pooled(records), Path(out_dir) / "boxplots.png")
    return [md, cv, box, *figures.write_trails(records, world_files, out_dir)]


def summaries(records: Sequence[Mapping]) -> dict[str, dict]:
    """Family -> its pooled summary (paired by pair seed), for the command's last lines."""
    pool = pooled(records)
    fams = families(sorted({r["world"] for r in records if _NAME.match(r["world"])}))
    return {f: stats.world_summary(pool, f, paired=True) for f in fams}
