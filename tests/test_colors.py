"""The X11 colour table: every name in Stage's rgb.txt resolves to its RGB, however it is spelt."""

from __future__ import annotations

import pytest
from conftest import STAGE_WORLDS
from zenstage.server.sim import colors


def stage_table() -> list[tuple[str, tuple[int, int, int]]]:
    """(name, rgb) for every entry of Stage's libstage/rgb.txt, in file order."""
    out = []
    for line in (STAGE_WORLDS / "rgb.txt").read_text(encoding="ascii").splitlines():
        if not line.strip() or line.startswith("!"):
            continue
        r, g, b, name = line.split(None, 3)
        out.append((name.strip(), (int(r), int(g), int(b))))
    return out


ENTRIES = stage_table()


def rgba(rgb: tuple[int, int, int]) -> colors.RGBA:
    return (rgb[0] / 255.0, rgb[1] / 255.0, rgb[2] / 255.0, 1.0)


def test_table_is_complete() -> None:
    assert len(ENTRIES) > 700
    names = {n.replace(" ", "").lower() for n, _ in ENTRIES}
    assert len(colors.table()) == len(names)


def test_every_entry_resolves() -> None:
    wrong = []
    for name, rgb in ENTRIES:
        variants = {
            name,
            name.lower(),
            name.upper(),
            name.replace(" ", ""),
            name.replace(" ", "").upper(),
            " ".join(name),  # a space between every letter
        }
        for v in variants:
            if colors.lookup(v) != rgba(rgb):
                wrong.append((v, colors.lookup(v), rgb))
    assert wrong == []


@pytest.mark.parametrize(
    ("name", "rgb"),
    [
        ("gray30", (77, 77, 77)),
        ("NavyBlue", (0, 0, 128)),
        ("navy blue", (0, 0, 128)),
        ("DarkBlue", (0, 0, 139)),
        ("orange", (255, 165, 0)),
        ("red", (255, 0, 0)),
        ("white", (255, 255, 255)),
        ("grey100", (255, 255, 255)),
    ],
)
def test_names_used_by_stage_worlds(name: str, rgb: tuple[int, int, int]) -> None:
    assert colors.lookup(name) == rgba(rgb)


@pytest.mark.parametrize("name", ["", " ", "bluish", "gray101", "grey-30", "red2x", "#ff0000"])
def test_unknown_names_give_none(name: str) -> None:
    assert colors.lookup(name) is None


def test_pack_rgb() -> None:
    assert colors.pack_rgb(colors.lookup("orange")) == 0xFFA500
