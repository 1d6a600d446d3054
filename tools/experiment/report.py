"""The transfer experiment's outputs from its run records: Table 2, box plots, Fig. 3's trails.

``write_table`` puts our Table 2 beside the paper's (``table2.md``, ``table2.csv``),
``write_boxplots`` shows t and phi per world and mode (``boxplots.png``) and ``write_trails``
draws an idiotypic and an rl run's path on each world (``trails-<world>.png``, as the paper's
Fig. 3; both in ``figures.py``). The numbers come from ``stats``; run records are the dicts of
``results/runs.jsonl``.
Records of the baselines (``single``, ``random``) add their columns, boxes and trail panels
beside the paper's two modes; without them every output is the two modes' alone.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path

from . import stats
from .figures import trail_pair, write_boxplots, write_trails
from .labels import MODE_HEADS, PAPER_MODES, modes_of, worlds_of

#: What ``report.X`` offers: Table 2 here, the figures from ``figures.py``, all in one call.
__all__ = [
    "CSV_FIELDS",
    "read_records",
    "trail_pair",
    "write_boxplots",
    "write_report",
    "write_table",
    "write_trails",
]

#: Table 2's per-mode columns: record key, markdown heading, number format.
MODE_COLUMNS = (
    ("t", "t̄ (s)", "{:.1f}"),
    ("c", "c̄", "{:.2f}"),
    ("phi", "φ̄ (s)", "{:.1f}"),
    ("G", "G %", "{:.0f}"),
    ("B", "B %", "{:.0f}"),
    ("F", "F %", "{:.0f}"),
)
TESTED = ("t", "c", "phi")
CSV_FIELDS = (
    "world",
    "mode",
    "source",
    "n",
    "t_mean_s",
    "c_mean",
    "phi_mean_s",
    "good_pct",
    "bad_pct",
    "fail_pct",
    "sigma_s_per_collision",
    "paired",
    "p_t",
    "p_c",
    "p_phi",
    "sig_t_pct",
    "sig_c_pct",
    "sig_phi_pct",
    "compared",
)


def read_records(path: str | Path) -> list[dict]:
    """Run records from a JSON-lines file (blank lines skipped)."""
    with open(path) as f:
        return [json.loads(line) for line in f if line.strip()]


def _fmt(x: float | None, spec: str) -> str:
    return "–" if x is None or (isinstance(x, float) and math.isnan(x)) else spec.format(x)


def _sig_ours(p: float) -> str:
    """'99.97* (p=0.0003)': our level 100 (1 - p), * if significant at 99%; 'n/a' for nan."""
    if math.isnan(p):
        return "n/a"
    star = "*" if stats.significant(p) else ""
    return f"{stats.confidence(p):.2f}{star} (p={p:.2g})"


def _sig_cell(p: float, paper: float | None) -> str:
    """'99.97* (p=0.0003) / 100': our level 100 (1 - p), * if significant at 99%, the paper's."""
    return f"{_sig_ours(p)} / {_fmt(paper, '{:g}')}"


def write_table(records: Sequence[Mapping], out_dir: str | Path) -> tuple[Path, Path]:
    """Write ``table2.md`` and ``table2.csv`` in out_dir; returns their paths.

    The markdown has the paper's layout, one row per world, each cell "ours / paper's"; worlds
    the paper did not run (e.g. "training") get "–" for the paper. The baselines with runs
    (``single``, ``random``) add their own significance columns (idiotypic against each) and
    mode columns, ours only (the paper has no such runs). The csv has one row per world x mode
    x source ("ours", "paper"; the baselines "ours" only) with numeric columns (empty where
    unknown); a row's p and sig. columns are the test of idiotypic against its mode (the
    idiotypic row's: against rl), named in ``compared``.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    summaries = {w: stats.world_summary(records, w) for w in worlds_of(records)}
    modes = modes_of(records)
    extras = [m for m in modes if m not in PAPER_MODES]
    compared = [stats.RL, *extras]

    def sig_head(k: str, m: str) -> str:
        name = f"sig. {k.replace('phi', 'φ')}"
        return f"{name} vs {m}" if extras else name

    n_head = "/".join(["idio", "rl", *extras])
    head = ["World", f"n ({n_head})"] + [sig_head(k, m) for m in compared for k in TESTED]
    for m in modes:
        head += [f"{MODE_HEADS[m]} {h}" for _, h, _ in MODE_COLUMNS]
    head.append("σ_i (s)")
    lines = [
        "# Table 2: runs with and without idiotypic effects, ours / the paper's",
        "",
        "| " + " | ".join(head) + " |",
        "|" + "---|" * len(head),
    ]
    rows: list[dict] = []
    for w, s in summaries.items():
        paper = stats.PAPER_TABLE2.get(w)
        psig = paper["significance"] if paper else {}
        n_paper = stats.PAPER_RUNS_PER_MODE if paper else None
        n_ours = "/".join(str(s[m]["n"]) for m in modes)
        n_theirs = f"{n_paper}/{n_paper}" if paper else "–"
        n_cell = f"{n_ours} / {n_theirs}" + "/–" * (len(extras) if paper else 0)
        cells = [w.upper(), n_cell] + [_sig_cell(s["p"][k], psig.get(k)) for k in TESTED]
        cells += [_sig_ours(s["tests"][m]["p"][k]) for m in extras for k in TESTED]
        for m in modes:
            if m in PAPER_MODES:
                pm = paper[m] if paper else {}
                cells += [
                    f"{_fmt(s[m][k], spec)} / {_fmt(pm.get(k), '{:g}')}"
                    for k, _, spec in MODE_COLUMNS
                ]
            else:
                cells += [_fmt(s[m][k], spec) for k, _, spec in MODE_COLUMNS]
        cells.append(f"{s['sigma']:.1f}")
        lines.append("| " + " | ".join(cells) + " |")
        for m in modes:
            against = stats.RL if m == stats.IDIOTYPIC else m
            test = s["tests"][against]
            sig = {k: stats.confidence(test["p"][k]) for k in TESTED}
            rows.append(_csv_row(w, m, "ours", s[m], s, test["p"], sig, against))
            if m in PAPER_MODES:
                pm = paper[m] if paper else {}
                rows.append(_paper_csv_row(w, m, pm, psig, n_paper))
    lines += [
        "",
        "Each cell: ours / the paper's (– where the paper has no such world); idio. with "
        "idiotypic effects, non-idio. reinforcement learning only (rl). t̄ mean task time "
        "(a fail counts the time limit), c̄ mean collisions, φ̄ mean score of eq. (4) "
        "φ = (t + σ_i c) / 2 (lower is better), σ_i = t̄ / c̄ over all runs of the world "
        "(t̄ when c̄ = 0). G % good runs (φ below the world's mean φ), B % bad runs (the "
        f"ceil({stats.BAD_PERCENT}% of n) highest φ of the world, ties included), F % fails "
        "(no goal within the limit); G, B, F in percent of that mode's runs.",
        "",
        "sig.: two-tailed t-test of idiotypic against non-idiotypic, level 100 (1 − p) % and p "
        "(ours) / the paper's level; * significant at 99 % (p < 0.01). Paired by run index "
        f"(same seed, same layout) in {', '.join(sorted(w.upper() for w in stats.PAIRED_WORLDS))}"
        ", Student's pooled-variance test elsewhere; n/a where the test is undefined (zero "
        "variance).",
        "",
    ]
    if extras:
        lines[-1:] = [
            "",
            "Baselines (zenstage's, not the paper's, so their cells are ours only): single, the "
            "fittest set of eq. (1) alone for the whole run; random, a random set each control "
            "cycle; both reinforced as rl, without concentrations. sig. … vs single / random: "
            "idiotypic against that baseline, tested as against rl. σ_i and the bars of G and B "
            "are the paper's two modes' (idiotypic and rl), so the baselines move none of "
            "their figures.",
            "",
        ]
    md_path, csv_path = out / "table2.md", out / "table2.csv"
    md_path.write_text("\n".join(lines))
    with open(csv_path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=CSV_FIELDS)
        writer.writeheader()
        writer.writerows(rows)
    return md_path, csv_path


def _num(x: float | None) -> float | str:
    return "" if x is None or (isinstance(x, float) and math.isnan(x)) else x


def _csv_row(
    world: str,
    mode: str,
    source: str,
    m: Mapping,
    s: Mapping,
    p: Mapping,
    sig: Mapping,
    against: str,
) -> dict:
    return {
        "world": world,
        "mode": mode,
        "source": source,
        "n": m["n"],
        "t_mean_s": _num(m["t"]),
        "c_mean": _num(m["c"]),
        "phi_mean_s": _num(m["phi"]),
        "good_pct": _num(m["G"]),
        "bad_pct": _num(m["B"]),
        "fail_pct": _num(m["F"]),
        "sigma_s_per_collision": _num(s["sigma"]),
        "paired": int(s["paired"]),
        **{f"p_{k}": _num(p[k]) for k in TESTED},
        **{f"sig_{k}_pct": _num(sig[k]) for k in TESTED},
        "compared": f"{stats.IDIOTYPIC} vs {against}",
    }


def _paper_csv_row(world: str, mode: str, pm: Mapping, psig: Mapping, n: int | None) -> dict:
    row = dict.fromkeys(CSV_FIELDS, "")
    row.update(world=world, mode=mode, source="paper")
    if pm:
        row.update(
            n=n,
            t_mean_s=pm["t"],
            c_mean=pm["c"],
            phi_mean_s=pm["phi"],
            good_pct=pm["G"],
            bad_pct=pm["B"],
            fail_pct=pm["F"],
            paired=int(world in stats.PAIRED_WORLDS),
            **{f"sig_{k}_pct": psig[k] for k in TESTED},
            compared=f"{stats.IDIOTYPIC} vs {stats.RL}",
        )
    return row


def write_report(
    records: Sequence[Mapping], world_files: Mapping[str, str], out_dir: str | Path
) -> list[Path]:
    """All outputs into out_dir: table2.md, table2.csv, boxplots.png, trails-<world>.png."""
    md, csv_path = write_table(records, out_dir)
    box = write_boxplots(records, Path(out_dir) / "boxplots.png")
    return [md, csv_path, box, *write_trails(records, world_files, out_dir)]
