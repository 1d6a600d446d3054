"""Sensing: every sensor array of a world, and how one step's rays are cast together.

The kind registry (``kinds.py``) says which kinds sense and with which array class;
each array batches every model of its kind (``RangerArray``, ``BlobfinderArray``, ...), and
is one of the two sorts of ``models/array.py``. Every array offers its rays in its robots'
frames (``local``, ``slot``, ``z``, ``length``), the ray kind they are (``ray_kind``: what they
can see), ``update`` (cast alone) and ``reading(k)``; a ``FirstHitArray`` adds ``perturb``
(noise on the headings before casting) and ``finish`` (the hits -> its readings). An
``AllHitsArray`` (a camera) casts on its own (``prepare`` plans it; it wants every hit of a ray).

The first-hit arrays' rays are cast as one batch (a :class:`FusedPlan`): one cast for the
rangers', blobfinders' and bumpers' rays of every robot. Arrays are updated in registry order,
so the seeded noise is drawn in the same order every step. The caster is any
``casters.Caster``: sensing asks it nothing beyond that contract.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..casters import Caster, rays
from .models.array import FirstHitArray, SensorArray
from .models.model import Model


@dataclass(frozen=True)
class Part:
    """Where one array's rays sit in a fused batch."""

    array: FirstHitArray
    start: int
    stop: int


@dataclass(frozen=True)
class FusedPlan:
    """The first-hit arrays' rays as one batch."""

    local: np.ndarray  # (R, 3) ray origins and headings in their robots' frames
    slot: np.ndarray  # (R,) carrying robot (-1 static)
    length: np.ndarray  # (R,) m
    parts: tuple[Part, ...]
    z: np.ndarray  # (R,) ray heights
    kind: np.ndarray  # (R,) ray kinds
    #: every ray is carried by the one robot that has a body: a ray never hits its own robot,
    #: so no ray can hit a moving segment (one robot alone in its world), and the caster may
    #: skip placing unseen bodies (``Caster.skips_unseen_bodies``)
    own_bodies_only: bool = False
    #: the slot that carries every ray (``rays.one_robot``), worked out once
    robot: int | None = None
    #: some array's rays get noise on their headings before they are cast (``perturb``)
    perturbed: bool = True

    @property
    def static_only(self) -> bool:
        """Every segment the batch can hit is static: robot bodies need not move for it."""
        return self.own_bodies_only


class Sensing:
    """The sensor arrays of one layout (rebuilt when ``place_random`` moves things)."""

    def __init__(
        self,
        arrays: dict[str, SensorArray],
        rows: dict[int, tuple[SensorArray, int]],
        caster: Caster,
        start_poses: np.ndarray,
    ) -> None:
        self.arrays = arrays  # kind name -> array, in registry order
        self._rows = rows  # model index -> (its array, its row there)
        self.caster = caster
        #: the arrays that cast on their own (AllHitsArray: a camera)
        self._others = [a for a in arrays.values() if not a.first_hit]
        for a in self._others:
            a.prepare(caster, start_poses)
        self.fused = self._fuse()
        #: every ray, cameras' too, rides on the world's only robot body (an e-puck alone):
        #: a caster that skips unseen bodies never needs that body placed
        self._alone = caster.skips_unseen_bodies and self._on_the_only_body(
            [a.slot for a in arrays.values()]
        )

    def _on_the_only_body(self, slots: list[np.ndarray]) -> bool:
        """Every ray of ``slots`` is carried by the one robot that has a body (or no robot has
        one): a ray never hits its own robot, so no such ray can hit a moving segment."""
        bodies = np.unique(self.caster.templates.slot)
        if len(bodies) == 0:
            return True
        return len(bodies) == 1 and all(bool(np.all(s == bodies[0])) for s in slots)

    def _fuse(self) -> FusedPlan | None:
        """Every first-hit array's rays as one batch (None if there are none)."""
        parts, n = [], 0
        for a in self.arrays.values():
            if not a.first_hit or len(a.local) == 0:
                continue
            parts.append(Part(a, n, n + len(a.local)))
            n += len(a.local)
        if n == 0:
            return None
        arrays = [p.array for p in parts]
        slot = np.concatenate([a.slot for a in arrays])
        return FusedPlan(
            np.ascontiguousarray(np.vstack([a.local for a in arrays]), dtype=float),
            np.ascontiguousarray(slot, dtype=np.int64),
            np.ascontiguousarray(np.concatenate([a.length for a in arrays]), dtype=float),
            tuple(parts),
            np.ascontiguousarray(np.concatenate([a.z for a in arrays]), dtype=float),
            np.concatenate([np.full(len(a.local), a.ray_kind, dtype=np.int64) for a in arrays]),
            self.caster.skips_unseen_bodies and self._on_the_only_body([slot]),
            rays.one_robot(slot),
            any(a.angle_noisy for a in arrays),
        )

    def sense(self, poses: np.ndarray, rng: np.random.Generator) -> None:
        """Every sensor's data for ``poses`` (done after each step)."""
        if not self.arrays:  # no sensor: no robot body need be placed for a ray
            return
        plan = self.fused
        fused_static = plan is not None and plan.static_only
        others = self._others
        if not self._alone and (not fused_static or any(a.needs_moving_bodies for a in others)):
            self.caster.update(poses)  # robot bodies are seen by someone: move them
        if plan is not None:
            if not plan.perturbed:  # placed and cast in one call
                ox, oy, ang, h = self.caster.first_hits_local(
                    plan.local, plan.slot, poses, plan.length, plan.z, plan.kind, plan.robot
                )
            else:
                ox, oy, ang = rays.place_rays(plan.local, plan.slot, poses, plan.robot)
                for p in plan.parts:
                    ang[p.start : p.stop] = p.array.perturb(ang[p.start : p.stop], rng)
                batch = rays.Rays(ox, oy, ang, plan.length, plan.z, plan.slot, plan.kind)
                h = self.caster.first_hits(batch)
            for p in plan.parts:
                s = slice(p.start, p.stop)
                part = rays.Hits(h.dist[s], h.seg[s])
                p.array.finish(ox[s], oy[s], ang[s], part, self.caster, rng)
        else:
            for a in self.arrays.values():
                if a.first_hit:
                    a.update(self.caster, poses, rng)
        for a in others:
            a.update(self.caster, poses, rng)

    def reading(self, m: Model):
        """Model ``m``'s current data, as its array reports it."""
        array, k = self._rows[m.index]
        return array.reading(k)

    def array_of(self, kind: str):
        """The array of ``kind`` (None if the world has no model of that kind)."""
        return self.arrays.get(kind)
