"""Derived worlds: the training world mirrored (LTL) and scaled to the Pioneer (calibration).

``zenstage calibrate --make-worlds`` writes them from ``worlds/training.world``; a test checks
that the bundled files are what this makes, so the derived worlds never drift from their source.

- ``worlds/training-mirror.world``: training.world mirrored left to right (x -> W - x, heading
  a -> 180 - a), so its route runs clockwise. The LTL phase evaluates every robot in both, so a
  one-direction wall follower cannot win (the issue's "one competent set").
- ``worlds/calibration/training-pioneer.world``: every length of training.world times
  ``PIONEER_SCALE``, the robot a ``p3dx``: the Pioneer's version of the e-puck's task.
- ``worlds/calibration/open-pioneer.world``: the same for ``worlds/training-open.world``, the
  open room whose block must be searched for (its re-placement boxes and clearance scale too).

The transformation only touches ``pose [x y z a]`` and ``size [x y z]`` tuples of the model
lines below the ``# ---- outer walls`` marker, which is all the training world uses.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ..common import WORLDS

TRAINING = WORLDS / "training.world"
MIRROR = WORLDS / "training-mirror.world"
PIONEER = WORLDS / "calibration" / "training-pioneer.world"
OPEN = WORLDS / "training-open.world"
OPEN_PIONEER = WORLDS / "calibration" / "open-pioneer.world"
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


def _without_comments(body: str) -> list[str]:
    """``body``'s lines with comments dropped (section rules kept), no run of blank lines."""
    lines: list[str] = []
    for line in body.splitlines():
        if line.startswith("# ----"):
            lines.append(line)
            continue
        line = re.sub(r"\s*#.*", "", line).rstrip()
        if line or (lines and lines[-1]):
            lines.append(line)
    return lines


def scaled(text: str, k: float = PIONEER_SCALE) -> str:
    """training.world at k times its size with a P3-DX for the e-puck (comments dropped)."""

    def grow(kind: str, v: list[float]) -> list[float]:
        if kind == "pose":
            return [v[0] * k, v[1] * k, v[2] * k, v[3]]
        return [x * k for x in v]

    lines = _without_comments(_transform(_body(text), grow).replace("epuck( ", "p3dx( "))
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
# (tools/experiment/calibration.py), never on the test worlds S1-S3.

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


#: Where the open room's models begin (its obstacle kinds: their sizes scale too).
OPEN_MARK = "# ---- obstacle kinds"
_OPEN_TUPLE = re.compile(r"(pose|size|place_random) \[ ([^\]]+) \]")


def scaled_open(text: str, k: float = PIONEER_SCALE) -> str:
    """training-open.world at k times its size with a P3-DX for the e-puck (comments dropped):
    the Pioneer's calibration arena, open and cluttered, with the block re-placed per seed."""

    def grow(m: re.Match) -> str:
        v = [float(x) for x in m.group(2).split()]
        v = [*(x * k for x in v[:3]), v[3]] if m.group(1) == "pose" else [x * k for x in v]
        return f"{m.group(1)} [ " + " ".join(_fmt(x) for x in v) + " ]"

    clearance = float(re.search(r"^place_clearance ([0-9.]+)", text, re.M).group(1))
    body = _OPEN_TUPLE.sub(grow, text[text.index(OPEN_MARK) :]).replace("epuck( ", "p3dx( ")
    lines = _without_comments(body)
    head = f"""# open-pioneer.world - calibration arena: training-open.world at the Pioneer's scale.
#
# Every length of the e-puck's open room times k = {k:g} (the P3-DX's body length over the
# e-puck's diameter, 0.44 / 0.07 m, the transfer paper's Table 1), angles kept: a
# {1.8 * k:.4g} x {1.4 * k:.4g} m room with ten obstacles {0.1 * k:.3g} m high and a blue block
# ({0.05 * k:.3g} m, its goal zone {0.16 * k:.3g} m square), obstacles, block and robot re-placed
# from the seed. Made by `zenstage calibrate --make-worlds` from training-open.world (do not
# edit); a test checks that this file is what it makes.
#
# A calibration world: the Pioneer-side constants are chosen here, in training-pioneer.world
# and in clutter.world (tools/experiment/calibration.py), never on the test worlds S1-S3 or
# the suite.

include "../pioneer.inc"
include "../map.inc"

quit_time 900        # the transfer paper's fail limit (s)
interval_sim 100     # ms per step
resolution 0.02
speedup -1           # as fast as possible
paused 0
place_clearance {_fmt(clearance * k)}

window
(
  size [ 1000 800 ]
  scale {520 / k:.0f}            # pixels per metre
  center [ {0.9 * k:.4g} {0.7 * k:.4g} ]
  rotate [ 0 0 ]
  show_data 1
)

"""
    return head + "\n".join(lines).rstrip() + "\n"


def derived() -> dict[Path, str]:
    """Each derived world file and the text it should hold."""
    text = TRAINING.read_text(encoding="utf-8")
    return {
        MIRROR: mirrored(text),
        PIONEER: scaled(text),
        OPEN_PIONEER: scaled_open(OPEN.read_text(encoding="utf-8")),
        CAVE: cave_world_text(cave_mask()),
    }


def write_all() -> list[Path]:
    """Write every derived world; returns the files written."""
    import cv2

    out = []
    for path, text in derived().items():
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
        out.append(path)
    cv2.imwrite(str(CAVE_PNG), np.where(cave_mask(), 0, 255).astype(np.uint8))
    out.append(CAVE_PNG)
    return out


# ------------------------------------------------------------------------------------------
# The cave benchmark (``zenstage bench sensors``): Stage's benchmark in the style of its
# simple.world, 100 Pioneers with a 180-sample laser each in a 16 x 16 m bitmap cave. Stage's
# own cave.png is not ours to ship, so the cave is grown here from a seed (a cellular
# automaton, smoothed), and the robots stand on free floor drawn from the same seed.
# ------------------------------------------------------------------------------------------
CAVE = WORLDS / "bench" / "cave.world"
CAVE_PNG = WORLDS / "bench" / "cave.png"
#: Chosen: the cave's side (m), as Stage's cave.png in simple.world.
CAVE_SIZE_M = 16.0
#: Chosen: the bitmap's side (px): 4 cm a pixel (Stage's cave.png: 500 px, 3.2 cm).
CAVE_PX = 400
#: Chosen: the automaton's grid (cells a side), first fill and smoothing passes.
CAVE_CELLS, CAVE_FILL, CAVE_PASSES = 64, 0.42, 4
#: Chosen: least distance from a robot's centre to rock, and between two robots' centres (m).
CAVE_CLEARANCE_M, CAVE_SPACING_M = 0.45, 0.9
CAVE_ROBOTS, CAVE_SEED = 100, 16


def cave_mask(seed: int = CAVE_SEED) -> np.ndarray:
    """The cave as a (CAVE_PX, CAVE_PX) bool image, True = rock, row 0 at the top."""
    import cv2

    rng = np.random.default_rng(seed)
    rock = rng.random((CAVE_CELLS, CAVE_CELLS)) < CAVE_FILL
    for _ in range(CAVE_PASSES):  # the 4-5 rule: rock where 5 or more of the 9 cells are rock
        padded = np.pad(rock, 1, constant_values=True).astype(np.int8)
        k = sum(
            padded[1 + dy : 1 + dy + CAVE_CELLS, 1 + dx : 1 + dx + CAVE_CELLS]
            for dy in (-1, 0, 1)
            for dx in (-1, 0, 1)
        )
        rock = k >= 5
    # keep the largest open region, so every robot can reach every other
    n, labels = cv2.connectedComponents((~rock).astype(np.uint8), connectivity=4)
    sizes = np.bincount(labels.ravel(), minlength=n)
    sizes[0] = 0
    open_ = labels == int(np.argmax(sizes)) if n > 1 else ~rock
    img = cv2.resize(open_.astype(np.float32), (CAVE_PX, CAVE_PX), interpolation=cv2.INTER_LINEAR)
    img = cv2.GaussianBlur(img, (0, 0), CAVE_PX / CAVE_CELLS / 2)
    rock = img < 0.5
    rock[0, :] = rock[-1, :] = rock[:, 0] = rock[:, -1] = True  # a closed boundary
    return rock


def cave_poses(rock: np.ndarray, n: int = CAVE_ROBOTS, seed: int = CAVE_SEED) -> list:
    """``n`` robot poses (x, y, heading deg) on free floor, apart from rock and each other."""
    import cv2

    px = CAVE_SIZE_M / rock.shape[0]
    clear = cv2.distanceTransform((~rock).astype(np.uint8), cv2.DIST_L2, 5) * px
    rows, cols = np.nonzero(clear >= CAVE_CLEARANCE_M)
    rng = np.random.default_rng(seed + 1)
    poses: list[tuple[float, float, float]] = []
    for i in rng.permutation(len(rows)):
        x = (cols[i] + 0.5) * px - CAVE_SIZE_M / 2
        y = CAVE_SIZE_M / 2 - (rows[i] + 0.5) * px  # image row 0 is the top (+y)
        if all((x - a) ** 2 + (y - b) ** 2 >= CAVE_SPACING_M**2 for a, b, _ in poses):
            poses.append((round(x, 3), round(y, 3), round(float(rng.uniform(-180, 180)), 1)))
            if len(poses) == n:
                return poses
    raise ValueError(f"the cave has room for {len(poses)} robots, not {n}")


def cave_world_text(rock: np.ndarray, n: int = CAVE_ROBOTS, seed: int = CAVE_SEED) -> str:
    head = f"""# cave.world - zenstage's scale benchmark, in the style of Stage's simple.world:
# {n} Pioneer 2-DX (Stage's pioneer2dx, 16 sonars) each with a SICK LMS200 laser (180 samples,
# 8 m, 180 deg) in a {CAVE_SIZE_M:g} x {CAVE_SIZE_M:g} m bitmap cave (cave.png).
# Made by tools/worldgen/derived.py (zenstage calibrate --make-worlds), seed {seed}; do not edit.

include "../pioneer.inc"
include "../map.inc"

quit_time 3600
resolution 0.02
interval_sim 100

# Stage's sick.inc values (LMS200 factory settings)
define sicksensor sensor ( range [ 0.0 8.0 ] pose [ 0 0 0.1 0 ] fov 180 samples 180 )
define sicklaser ranger ( sicksensor() color "blue" size [ 0.156 0.155 0.19 ] )

floorplan
(
  name "cave"
  size [{CAVE_SIZE_M:g} {CAVE_SIZE_M:g} 0.800]
  pose [0 0 0 0]
  bitmap "cave.png"
)
"""
    robots = [
        f'pioneer2dx( name "r{i}" pose [ {x:g} {y:g} 0 {a:g} ] sicklaser( pose [ 0 0 0 0 ] ) )'
        for i, (x, y, a) in enumerate(cave_poses(rock, n, seed))
    ]
    return head + "\n" + "\n".join(robots) + "\n"
