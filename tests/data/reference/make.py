"""Reference digests of the simulation, to show a refactor changed nothing.

``digests()`` steps every bundled world, Stage's simple.world and two generated sonar arenas
(60 and 300 robots: the unfused, grid-cast path) for 150 steps with fixed speeds and a seeded
reset half way, and hashes the state (bit for bit) and every sensor reading as a client
receives it (ranges in float32, as the wire carries them) every 10 steps. It uses only the
World API that predates the kind registry, so the same script ran on the code before it:

    PYTHONPATH=<a tree of zenstage at 08b0264> python tests/data/reference/make.py > sim.json

``sim.json`` beside this file was made that way (before issue 12's registry, scene and
sensing); ``tests/test_reference.py`` checks today's code gives the same digests.

Regenerated on 2026-12-18 with unchanged simulation code (no commit since the last green CI
touched server/, worlds/ or proxies/): on that day's fresh install (numpy 2.4.6, pymunk 7.4.0,
opencv-python-headless 5.1.0.95, scipy 1.17.1, numba 0.68.1, an AMD EPYC without AVX-512)
every Pioneer world's digest differed from the old file while the e-puck worlds' matched, with
both casters; pymunk 7.3.1 or OpenCV 4.14 alone did not bring the old digests back. The
digests are bit-exact, so they hold for one library set: after such drift, check that nothing
under server/ changed, then run ``python tests/data/reference/make.py >
tests/data/reference/sim.json`` (the one command that makes them; run it also when a change
is meant to move trajectories, and say so in the commit).

They hold on any x86-64 CPU with FMA and AVX2 (issue 25): the state's trigonometry is the C
library's, never numpy's CPU-dispatched SIMD kernels (``server/casters/trig.py``), and
``tests/test_reference.py`` makes them again with every extension numpy dispatches to switched
off (``NPY_DISABLE_CPU_FEATURES``). The README's "Reliability" says what is left out.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[2]
SHARED = Path(os.environ.get("ZENSTAGE_SHARED", ROOT.parent / "shared"))
WORLDS = [
    "worlds/s1.world",
    "worlds/s2.world",
    "worlds/s3.world",
    "worlds/training.world",
    "worlds/training-mirror.world",
    "worlds/calibration/training-pioneer.world",
    "worlds/calibration/clutter.world",
]
SONAR = "define sonar sensor ( size [0.01 0.04 0.01] range [0 5.0] fov 15 samples 3 )"
P3DX_SONAR = (
    (0.069, 0.136, 90), (0.114, 0.119, 50), (0.148, 0.078, 30), (0.166, 0.027, 10),
    (0.166, -0.027, -10), (0.148, -0.078, -30), (0.114, -0.119, -50), (0.069, -0.136, -90),
    (-0.157, -0.136, -90), (-0.203, -0.119, -130), (-0.237, -0.078, -150), (-0.255, -0.027, -170),
    (-0.255, 0.027, 170), (-0.237, 0.078, 150), (-0.103, 0.119, 130), (-0.157, 0.136, 90),
)  # fmt: skip


def arena(n: int, size: float = 30.0) -> str:
    """A walled arena with n sonar robots on a grid (its own text: no bench helper needed)."""
    side = int(n**0.5 + 0.999)
    pitch = (size - 2.0) / side
    sensors = " ".join(f"sonar( pose [{x} {y} 0 {a}] )" for x, y, a in P3DX_SONAR)
    lines = [
        SONAR,
        'define bot position ( size [0.44 0.38 0.22] origin [-0.04 0 0 0] drive "diff" '
        "velocity_bounds [-0.5 0.5 0 0 0 0 -90 90] )",
        f'model( name "walls" size [{size} {size} 0.5] boundary 1 noblocks 1 )',
    ]
    for k in range(n):
        x = -size / 2 + 1 + pitch * (k % side + 0.5)
        y = -size / 2 + 1 + pitch * (k // side + 0.5)
        lines.append(f'bot( name "r{k}" pose [{x:.3f} {y:.3f} 0 {(37 * k) % 360}] '
                     f"ranger( pose [0 0 -0.03 0] {sensors} ) )")  # fmt: skip
    return "\n".join(lines) + "\n"


def _digest(w, steps: int = 150, every: int = 10) -> list[str]:
    out = []
    h = hashlib.sha256()
    for k, name in enumerate(w.robots):
        w.set_speed(name, 0.3 + 0.05 * (k % 3), 0.0, 0.25 - 0.1 * (k % 5))
    for step in range(steps):
        w.step()
        if step == steps // 2:
            w.reset(11)
            for name in w.robots:
                w.set_speed(name, 0.3, 0.0, -0.2)
        h.update(w.state_hash().encode())
        for m in w.rangers:  # as the wire carries them: float32
            r = w.ranger_reading(m)
            h.update(r.ranges.astype("<f4").tobytes())
            h.update(r.intensities.astype("<f4").tobytes())
        for m in w.blobfinders:
            for b in w.blobs(m):
                pix = (b.id, b.color, b.area, b.x, b.y, b.left, b.right, b.top, b.bottom)
                h.update(repr(pix).encode())
                h.update(np.float32(b.range).tobytes())
        for m in w.cameras:
            h.update(w.image(m).tobytes())
        if (step + 1) % every == 0:
            out.append(h.hexdigest()[:16])
    return out


def digests(skip: tuple[str, ...] = ()) -> dict[str, list[str]]:
    """Every world's digests (those named in ``skip`` left out)."""
    from zenstage.server.sim import world as world_mod

    out = {}
    for rel in WORLDS:
        if rel not in skip:
            out[rel] = _digest(world_mod.load(str(ROOT / rel), 3))
    if "simple.world" not in skip:
        simple = SHARED / "stage-worlds" / "simple.world"
        out["simple.world"] = _digest(world_mod.load(str(simple), 3))
    with tempfile.TemporaryDirectory() as d:
        for n in (60, 300):
            if f"arena{n}" in skip:
                continue
            p = Path(d) / f"arena{n}.world"
            p.write_text(arena(n))
            out[f"arena{n}"] = _digest(world_mod.load(str(p), 1), steps=40)
    return out


if __name__ == "__main__":
    json.dump(digests(), sys.stdout, indent=1)
    sys.stdout.write("\n")
