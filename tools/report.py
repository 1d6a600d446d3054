"""The transfer experiment's outputs from its run records: Table 2, box plots, Fig. 3's trails.

``write_table`` puts our Table 2 beside the paper's (``table2.md``, ``table2.csv``),
``write_boxplots`` shows t and phi per world and mode (``boxplots.png``) and ``write_trails``
draws an idiotypic and an rl run's path on each world (``trails-<world>.png``, as the paper's
Fig. 3). The numbers come from ``stats``; run records are the dicts of ``results/runs.jsonl``.
Records of the baselines (``single``, ``random``) add their columns, boxes and trail panels
beside the paper's two modes; without them every output is the two modes' alone.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..server import world as world_mod  # noqa: E402
from . import render, stats  # noqa: E402

#: How the modes are named in tables and figures (the paper says "nonidiotypic" for rl).
MODE_LABELS = {
    stats.IDIOTYPIC: "idiotypic",
    stats.RL: "non-idiotypic (rl)",
    stats.SINGLE: "fittest set alone (single)",
    stats.RANDOM: "random set (random)",
}
#: Table 2's column-group headings per mode.
MODE_HEADS = {stats.IDIOTYPIC: "idio.", stats.RL: "non-idio.", stats.SINGLE: "single",
              stats.RANDOM: "random"}  # fmt: skip
MODE_COLORS = {stats.IDIOTYPIC: "tab:blue", stats.RL: "tab:orange", stats.SINGLE: "tab:green",
               stats.RANDOM: "tab:red"}  # fmt: skip
#: The modes every table and figure shows (the paper's), whether or not they have runs.
PAPER_MODES = (stats.IDIOTYPIC, stats.RL)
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
FIGURE_DPI = 120
#: Width of one trail panel, inches.
TRAIL_PANEL_IN = 6.0


def read_records(path: str | Path) -> list[dict]:
    """Run records from a JSON-lines file (blank lines skipped)."""
    with open(path) as f:
        return [json.loads(line) for line in f if line.strip()]


def worlds_of(records: Iterable[Mapping]) -> list[str]:
    """The worlds in the records, the paper's (S1, S2, S3) first, then the others by name."""
    names = {r["world"] for r in records}
    return sorted(names, key=lambda w: (w not in stats.PAPER_TABLE2, w))


def modes_of(records: Iterable[Mapping]) -> list[str]:
    """The modes to show: the paper's two, then the baselines that have runs, in MODES' order."""
    have = {r["mode"] for r in records}
    return [m for m in stats.MODES if m in PAPER_MODES or m in have]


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


def _by_mode(rs: Sequence[Mapping], values: np.ndarray) -> dict[str, np.ndarray]:
    modes = np.array([r["mode"] for r in rs])
    return {m: values[modes == m] for m in stats.MODES}


def write_boxplots(records: Sequence[Mapping], path: str | Path) -> Path:
    """Write box plots of t (top row) and phi (bottom row) per world (column) and mode."""
    worlds = worlds_of(records)
    width = 1.6 * len(modes_of(records))  # 3.2 in a world for the paper's two modes
    fig, axes = plt.subplots(
        2, len(worlds), figsize=(width * len(worlds) + 0.8, 7.0), squeeze=False
    )
    jitter = np.random.default_rng(0)  # fixed: the same records give the same picture
    for col, w in enumerate(worlds):
        rs = [r for r in records if r["world"] == w]
        t = np.array([float(r["t"]) for r in rs])
        c = np.array([float(r["c"]) for r in rs])
        s = stats.sigma(t, c)
        for row, (values, label) in enumerate(
            ((t, "task time t (s)"), (stats.phi(t, c, s), "score φ = (t + σ c) / 2 (s)"))
        ):
            ax = axes[row][col]
            groups = _by_mode(rs, values)
            present = [m for m in stats.MODES if groups[m].size]
            pos = list(range(1, len(present) + 1))
            if present:
                box = ax.boxplot(
                    [groups[m] for m in present], positions=pos, widths=0.5, patch_artist=True
                )
                for patch, m in zip(box["boxes"], present, strict=True):
                    patch.set_facecolor(MODE_COLORS[m])
                    patch.set_alpha(0.35)
                for p, m in zip(pos, present, strict=True):
                    v = groups[m]
                    ax.scatter(
                        p + jitter.uniform(-0.12, 0.12, v.size),
                        v,
                        s=9,
                        alpha=0.7,
                        color=MODE_COLORS[m],
                        zorder=3,
                    )
            ax.set_xticks(pos, [MODE_LABELS[m] for m in present], fontsize=8)
            ax.set_ylabel(label)
            if row == 0:
                limit = max(float(r.get("limit") or math.nan) for r in rs)
                if math.isfinite(limit):
                    if any(float(r["t"]) >= limit for r in rs):
                        ax.axhline(limit, color="gray", ls="--", lw=0.8)
                        at = (limit, "bottom", ax.get_yaxis_transform(), "")
                    else:  # a line up there would squash the boxes
                        at = (0.97, "top", ax.transAxes, " (no run reached it)")
                    y, va, where, note = at
                    ax.text(0.02, y, f"limit {limit:g} s{note}", fontsize=7, color="gray",
                            va=va, transform=where)  # fmt: skip
                ax.set_title(f"{w.upper()}: task time", fontsize=10)
            else:
                ax.set_title(f"{w.upper()}: score (σ = {s:.1f} s)", fontsize=10)
            ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=FIGURE_DPI)
    plt.close(fig)
    return out


def trail_pair(rs: Sequence[Mapping]) -> dict[str, Mapping | None]:
    """The runs Fig. 3 draws for one world, per mode of ``modes_of`` (idiotypic and rl, and
    the baselines with runs): the lowest run index every such mode has (in paired worlds, the
    same layout); without one, each mode's lowest run (None for a mode without runs)."""
    modes = modes_of(rs)
    by_mode: dict[str, dict[int, Mapping]] = {m: {} for m in modes}
    for r in rs:
        by_mode.setdefault(r["mode"], {}).setdefault(int(r["run"]), r)
    ran = [by_mode[m].keys() for m in modes if by_mode[m]]
    common = sorted(set.intersection(*map(set, ran))) if len(ran) == len(modes) else []
    if common:
        return {m: by_mode[m][common[0]] for m in modes}
    return {m: by_mode[m][min(by_mode[m])] if by_mode[m] else None for m in modes}


def _draw_run(ax, world_file: str, mode: str, r: Mapping | None) -> None:
    if r is None:
        w = world_mod.load(world_file)
        box = render.draw_world(ax, w, robots=False)
        render.draw_scale_bar(ax, box)
        ax.set_title(f"{MODE_LABELS[mode]}: no run", fontsize=10)
        return
    w = world_mod.load(world_file, int(r.get("seed", 0)))
    raw = r.get("path") or []
    path = np.asarray(raw, dtype=float) if raw else np.zeros((0, 2))
    has_yaw = path.shape[0] > 0 and path.shape[1] >= 3
    if has_yaw:
        name = r.get("robot") or w.positions[0].name
        w.set_pose(name, *path[-1, :3])  # the robot where the run ended
    box = render.draw_world(ax, w, robots=has_yaw)
    render.draw_scale_bar(ax, box)
    if path.shape[0]:
        render.draw_trail(ax, path, MODE_COLORS[mode], lw=1.2)
        ax.legend(loc="upper right", fontsize=7)
    ax.set_title(
        f"{MODE_LABELS[mode]} (run {r['run']}): {r['outcome']}, "
        f"t = {float(r['t']):.1f} s, c = {int(r['c'])}",
        fontsize=9,
    )
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def write_trails(
    records: Sequence[Mapping], world_files: Mapping[str, str], out_dir: str | Path
) -> list[Path]:
    """Write ``trails-<world>.png`` per world: an idiotypic run's path (left) and an rl run's
    (right) on the world loaded with that run's seed, as the paper's Fig. 3; the baselines with
    runs in that world add a row of panels below (single, random).

    The runs are ``trail_pair``'s: the lowest run index every mode has. The robot is drawn at
    the run's last pose when the path has a yaw column. Worlds missing from world_files (a
    world name -> world file map) are skipped.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for w in worlds_of(records):
        if w not in world_files:
            continue
        pair = trail_pair([r for r in records if r["world"] == w])
        x0, y0, x1, y1 = world_mod.load(world_files[w]).bounds()
        aspect = (y1 - y0) / (x1 - x0) if x1 > x0 else 1.0
        n_rows = -(-len(pair) // 2)
        fig, axes = plt.subplots(
            n_rows,
            2,
            figsize=(2 * TRAIL_PANEL_IN, n_rows * (max(2.5, TRAIL_PANEL_IN * aspect) + 0.8)),
            layout="constrained",
            squeeze=False,
        )
        panels = list(axes.flat)
        for ax, m in zip(panels, pair, strict=False):
            _draw_run(ax, world_files[w], m, pair[m])
        for ax in panels[len(pair) :]:
            ax.set_axis_off()
        if len(pair) == 2:
            fig.suptitle(
                f"{w.upper()}: trails of an idiotypic (left) and a non-idiotypic (right) run"
            )
        else:
            fig.suptitle(f"{w.upper()}: trails of a run of each mode")
        p = out / f"trails-{w}.png"
        fig.savefig(p, dpi=FIGURE_DPI)
        plt.close(fig)
        written.append(p)
    return written


def write_report(
    records: Sequence[Mapping], world_files: Mapping[str, str], out_dir: str | Path
) -> list[Path]:
    """All outputs into out_dir: table2.md, table2.csv, boxplots.png, trails-<world>.png."""
    md, csv_path = write_table(records, out_dir)
    box = write_boxplots(records, Path(out_dir) / "boxplots.png")
    return [md, csv_path, box, *write_trails(records, world_files, out_dir)]
