"""The experiment's figures from its run records: box plots of t and phi per world and mode
(``boxplots.png``) and the paper's Fig. 3, each mode's trail on each world (``trails-<world>.png``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ...server import render  # noqa: E402
from ...server.sim import world as world_mod  # noqa: E402
from . import stats  # noqa: E402
from .labels import MODE_COLORS, MODE_LABELS, modes_of, worlds_of  # noqa: E402

FIGURE_DPI = 120
#: Width of one trail panel, inches.
TRAIL_PANEL_IN = 6.0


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
