"""How the experiment's outputs name, colour and order the worlds and modes (the tables, the
figures and the diagnostics share them)."""

from __future__ import annotations

from collections.abc import Iterable, Mapping

from . import stats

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


def worlds_of(records: Iterable[Mapping]) -> list[str]:
    """The worlds in the records, the paper's (S1, S2, S3) first, then the others by name."""
    names = {r["world"] for r in records}
    return sorted(names, key=lambda w: (w not in stats.PAPER_TABLE2, w))


def modes_of(records: Iterable[Mapping]) -> list[str]:
    """The modes to show: the paper's two, then the baselines that have runs, in MODES' order."""
    have = {r["mode"] for r in records}
    return [m for m in stats.MODES if m in PAPER_MODES or m in have]
