"""Derived worlds: the training world mirrored (LTL) and scaled to the Pioneer (calibration).

``zenstage calibrate --make-worlds`` writes them from ``worlds/training.world``; a test checks
that the bundled files are what this makes, so the derived worlds never drift from their source.

- ``worlds/training-mirror.world``: training.world mirrored left to right (x -> W - x, heading
  a -> 180 - a), so its route runs clockwise. The LTL phase evaluates every robot in both, so a
  one-direction wall follower cannot win (the issue's "one competent set").
- ``worlds/calibration/training-pioneer.world``: every length of training.world times
  ``PIONEER_SCALE``, the robot a ``p3dx``: the Pioneer's version of the e-puck's task.

The transformation only touches ``pose [x y z a]`` and ``size [x y z]`` tuples of the model
lines below the ``# ---- outer walls`` marker, which is all the training world uses.
"""

from __future__ import annotations

import re
from pathlib import Path

from .common import WORLDS

TRAINING = WORLDS / "training.world"
MIRROR = WORLDS / "training-mirror.world"
PIONEER = WORLDS / "calibration" / "training-pioneer.world"
#: The training world's width (m): its outer walls run from x = 0 to x = 1.5.
TRAINING_WIDTH_M = 1.5
#: Chosen: the length scale from the e-puck to the Pioneer, the P3-DX's body length over the
#: e-puck's diameter (0.44 / 0.07 m, the transfer paper's Table 1), rounded.
PIONEER_SCALE = 6.3
#: Where the model lines of the training world begin.
BODY_MARK = "# ---- outer walls"
_TUPLE = re.compile(r"(pose|size) \[ ([^\]]+) \]")


def _fmt(v: float) -> str:
    return f"{v:.4g}" if v != 0 else "0"


def _body(text: str) -> str:
    return text[text.index(BODY_MARK) :]


def _transform(body: str, fn) -> str:
    def sub(m: re.Match) -> str:
        vals = fn(m.group(1), [float(v) for v in m.group(2).split()])
        return f"{m.group(1)} [ " + " ".join(_fmt(v) for v in vals) + " ]"

    return _TUPLE.sub(sub, body)


def mirrored(text: str, width: float = TRAINING_WIDTH_M) -> str:
    """training.world's models mirrored left to right, with a header of its own."""

    def flip(kind: str, v: list[float]) -> list[float]:
        if kind == "pose":
            return [width - v[0], v[1], v[2], (180.0 - v[3]) if v[3] else 0.0]
        return v

    head = text[: text.index(BODY_MARK)]
    head = head.replace(
        "# training.world - the e-puck training world",
        "# training-mirror.world - training.world mirrored left to right (made by `zenstage\n"
        "# calibrate --make-worlds`; do not edit): its route runs clockwise. The LTL phase\n"
        "# evaluates every robot here and in training.world. What follows is training.world's\n"
        "# own description; read x as 1.5 - x.\n#\n# training.world - the e-puck training world",
        1,
    )
    return head + _transform(_body(text), flip)


def scaled(text: str, k: float = PIONEER_SCALE) -> str:
    """training.world at k times its size with a P3-DX for the e-puck (comments dropped)."""

    def grow(kind: str, v: list[float]) -> list[float]:
        if kind == "pose":
            return [v[0] * k, v[1] * k, v[2] * k, v[3]]
        return [x * k for x in v]

    lines: list[str] = []
    for line in _transform(_body(text), grow).replace("epuck( ", "p3dx( ").splitlines():
        if line.startswith("# ----"):
            lines.append(line)
            continue
        line = re.sub(r"\s*#.*", "", line).rstrip()
        if line or (lines and lines[-1]):
            lines.append(line)
    head = f"""# training-pioneer.world - calibration world: training.world at the Pioneer's scale.
#
# Every length of the e-puck's training world times k = {k:g} (the P3-DX's body length over the
# e-puck's diameter, 0.44 / 0.07 m, the transfer paper's Table 1), angles kept: five
# {0.5 * k:.3g} m rooms and a finish room in a U, {1.5 * k:.4g} x {1.0 * k:.3g} m in all, walls
# {0.02 * k:.3g} m thick and {0.1 * k:.3g} m high, {0.25 * k:.4g} m doors, {0.1 * k:.3g} m blue
# markers {0.06 * k:.3g} m from their doors. The same route as training.world (R1 -> d1 east
# low -> ... -> d5 west low -> finish). Made by `zenstage calibrate --make-worlds` from
# training.world (do not edit); a test checks that this file is what it makes.
#
# A calibration world: the Pioneer-side constants are chosen here and in clutter.world
# (tools/calibrate.py), never on the test worlds S1-S3.

include "../pioneer.inc"
include "../map.inc"

quit_time 900        # the transfer paper's fail limit (s)
interval_sim 100     # ms per step
resolution 0.02
speedup -1           # as fast as possible
paused 0

window
(
  size [ 900 640 ]
  scale {520 / k:.0f}            # pixels per metre
  center [ {0.75 * k:.4g} {0.5 * k:.4g} ]
  rotate [ 0 0 ]
  show_data 1
)

"""
    return head + "\n".join(lines).rstrip() + "\n"


def derived() -> dict[Path, str]:
    """Each derived world file and the text it should hold."""
    text = TRAINING.read_text(encoding="utf-8")
    return {MIRROR: mirrored(text), PIONEER: scaled(text)}


def write_all() -> list[Path]:
    """Write every derived world; returns the files written."""
    out = []
    for path, text in derived().items():
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
        out.append(path)
    return out
