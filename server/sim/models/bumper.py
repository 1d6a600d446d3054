"""Stage's ``bumper`` model: an array of binary touch sensors (``libstage/model_bumper.cc``).

World-file properties and defaults, as in Stage::

    bumper
    (
      bcount 1              # the number of bumper transducers
      bpose[0] [ 0 0 0 0 ]  # [x y z heading] of transducer 0's centre on its parent
      blength 0.1           # the length (m) of every transducer ...
      blength[0] 0.1        # ... or of one (applied after blength)
    )

A transducer is a segment through its pose, perpendicular to its heading. As Stage does, one
ray runs along it from one end to the other each step; the transducer is bumped when that ray
meets the body of any obstacle (Stage's ``bumper_match`` ignores the bumper's own robot; here
so does the ray caster, and what a bumper touches is what a robot can collide with, the
``BODY`` ray kind).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ...casters.protocol import Caster
from ...casters.raycast import BODY, Rays, place_rays
from .. import geometry
from ..worldfile import Entity, WorldFileError
from .array import FirstHitArray, Mount
from .model import Model

#: Stage's default transducer length (m).
DEFAULT_LENGTH = 0.1
#: More transducers than any bumper ring has; beyond this a world file is a typo.
MAX_BUMPERS = 1024


@dataclass
class Bumper:
    """One transducer: its centre pose on the bumper model [x y z heading] and its length."""

    pose: tuple[float, float, float, float]
    length: float


@dataclass
class BumperModel(Model):
    bumpers: list[Bumper] = field(default_factory=list)


def load_bumper(e: Entity, m: BumperModel) -> None:
    """Stage's ModelBumper::Load: bcount, a common blength, then bpose[i] and blength[i]."""
    if not e.has("bcount"):
        return
    count = e.read_int("bcount", 0)
    if not 1 <= count <= MAX_BUMPERS:
        raise WorldFileError(e.where("bcount"), f"bcount must be 1..{MAX_BUMPERS}, got {count}")
    common = e.read_length("blength", DEFAULT_LENGTH)
    if common < 0:
        raise WorldFileError(e.where("blength"), "blength must be >= 0 (m)")
    for i in range(count):
        pose = e.read_tuple(f"bpose[{i}]", "llla", (0.0, 0.0, 0.0, 0.0))
        length = e.read_length(f"blength[{i}]", common)
        if length < 0:
            raise WorldFileError(e.where(f"blength[{i}]"), "blength must be >= 0 (m)")
        m.bumpers.append(Bumper(pose, length))


class BumperArray(FirstHitArray):
    """All bumpers of a world: one ray along each transducer, cast together each step."""

    ray_kind = BODY
    #: the rays of the last cast (origins, headings, distances), kept for drawing
    last_rays: tuple | None = None

    def __init__(self, models: list[BumperModel], mounts: list[Mount]) -> None:
        self.models = models
        local, slot, z, length, self.rows = [], [], [], [], []
        for m, (s, pose, base_z) in zip(models, mounts, strict=True):
            self.rows.append((len(local), len(m.bumpers)))
            for b in m.bumpers:
                a = b.pose[3] + math.pi / 2.0  # along the transducer
                start = (
                    b.pose[0] - b.length / 2.0 * math.cos(a),
                    b.pose[1] - b.length / 2.0 * math.sin(a),
                    a,
                )
                local.append(geometry.compose(pose, start))
                slot.append(s)
                z.append(base_z + b.pose[2])
                length.append(b.length)
        self.local = np.array(local, dtype=float).reshape(-1, 3)
        self.slot = np.array(slot, dtype=np.int64)
        self.z = np.array(z, dtype=float)
        self.length = np.array(length, dtype=float)
        self.bumped = np.zeros(len(local), dtype=bool)

    def update(self, caster: Caster, poses: np.ndarray, rng: np.random.Generator) -> None:
        if len(self.local) == 0:
            return
        ox, oy, ang = place_rays(self.local, self.slot, poses)
        hits = caster.first_hits(Rays(ox, oy, ang, self.length, self.z, self.slot, BODY))
        self.finish(ox, oy, ang, hits, caster, rng)

    def finish(self, ox, oy, ang, hits, caster: Caster, rng: np.random.Generator) -> None:
        """Hits of this array's rays -> which transducers are pressed."""
        self.last_rays = (ox, oy, ang, hits.dist)  # kept for drawing
        self.bumped = hits.seg >= 0

    def reading(self, k: int) -> np.ndarray:
        """Bumper ``k``'s transducers, 1 pressed and 0 not (Player's uint8 array)."""
        a, n = self.rows[k]
        return self.bumped[a : a + n].astype(np.uint8)
