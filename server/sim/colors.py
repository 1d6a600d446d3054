"""X11 colour names, as Stage resolves them (``libstage/color.cc`` reads ``rgb.txt``).

zenstage ships its own copy of the X11 table (``server/sim/rgb.txt``). Names are matched without
regard to case or spaces ("navy blue" == "NavyBlue"), as X11 does. A colour is an RGBA tuple
of floats in 0..1.
"""

from __future__ import annotations

from functools import cache
from pathlib import Path

RGBA = tuple[float, float, float, float]

_TABLE = Path(__file__).with_name("rgb.txt")


def _key(name: str) -> str:
    return name.replace(" ", "").lower()


@cache
def table() -> dict[str, tuple[int, int, int]]:
    """The colour table: normalised name -> (r, g, b) in 0..255."""
    out: dict[str, tuple[int, int, int]] = {}
    for line in _TABLE.read_text(encoding="ascii").splitlines():
        if not line.strip() or line.startswith("!"):
            continue
        parts = line.split(None, 3)
        r, g, b = (int(x) for x in parts[:3])
        out.setdefault(_key(parts[3]), (r, g, b))
    return out


def lookup(name: str) -> RGBA | None:
    """RGBA for an X11 colour name, or None if the name is unknown."""
    rgb = table().get(_key(name))
    if rgb is None:
        return None
    return (rgb[0] / 255.0, rgb[1] / 255.0, rgb[2] / 255.0, 1.0)


def pack_rgb(c: RGBA) -> int:
    """Player's packed 0x00RRGGBB form of a colour (as ``p_blobfinder.cc`` packs it)."""
    r, g, b = (int(round(x * 255)) for x in c[:3])
    return (r << 16) | (g << 8) | b
