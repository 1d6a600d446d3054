"""Sensing: every sensor array of a world, and how one step's rays are cast together.

The kind registry (``kinds.py``) says which kinds sense and with which array class;
each array batches every model of its kind (``RangerArray``, ``BlobfinderArray``, ...). An
array offers its rays in its robots' frames (``local``, ``slot``, ``z``, ``length``), the ray
kind they are (``ray_kind``: what they can see), ``perturb`` (noise on the headings before
casting), ``finish`` (the hits -> its readings), ``update`` (cast and finish alone) and
``reading(k)``. A camera casts on its own (``prepare`` plans it; it wants every hit of a ray).

In a small world the first-hit arrays share one precomputed mask matrix (a :class:`FusedPlan`):
one cast for the rangers', blobfinders' and bumpers' rays of every robot. Arrays are updated in
registry order, so the seeded noise is drawn in the same order every step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..casters import raycast
from ..casters.raycast import RayCaster
from .models.model import Model


@dataclass(frozen=True)
class Part:
    """Where one array's rays sit in a fused batch."""

    array: object
    start: int
    stop: int


@dataclass(frozen=True)
class FusedPlan:
    """The first-hit arrays' rays as one batch, with the caster's precomputed mask."""

    local: np.ndarray  # (R, 3) ray origins and headings in their robots' frames
    slot: np.ndarray  # (R,) carrying robot (-1 static)
    length: np.ndarray  # (R,) m
    mask: tuple | None  # RayCaster.fused_plan: (columns, mask, terms); None: compiled caster
    parts: tuple[Part, ...]
    z: np.ndarray | None = None  # (R,) ray heights (the compiled caster's batch)
    kind: np.ndarray | None = None  # (R,) ray kinds (the compiled caster's batch)
    #: every ray is carried by the one robot that has a body: a ray never hits its own robot,
    #: so no ray can hit a moving segment (one robot alone in its world)
    own_bodies_only: bool = False
    #: the slot that carries every ray (``rays.one_robot``), worked out once
    robot: int | None = None

    @property
    def static_only(self) -> bool:
        """Every segment the batch can hit is static: robot bodies need not move for it."""
        return self.own_bodies_only or (self.mask is not None and self.mask[2] is not None)


class Sensing:
    """The sensor arrays of one layout (rebuilt when ``place_random`` moves things)."""

    def __init__(
        self,
        arrays: dict[str, object],
        rows: dict[int, tuple[object, int]],
        caster: RayCaster,
        start_poses: np.ndarray,
    ) -> None:
        self.arrays = arrays  # kind name -> array, in registry order
        self._rows = rows  # model index -> (its array, its row there)
        self.caster = caster
        for a in arrays.values():
            if hasattr(a, "prepare"):
                a.prepare(caster, start_poses)
        self.fused = self._fuse(start_poses)
        self._others = [a for a in arrays.values() if hasattr(a, "prepare")]
        #: every ray, cameras' too, rides on the world's only robot body (an e-puck alone):
        #: the compiled caster never needs that body placed and binned
        self._alone = getattr(caster, "compiled", False) and self._on_the_only_body(
            [a.slot for a in arrays.values()]
        )

    def _on_the_only_body(self, slots: list[np.ndarray]) -> bool:
        """Every ray of ``slots`` is carried by the one robot that has a body (or no robot has
        one): a ray never hits its own robot, so no such ray can hit a moving segment."""
        bodies = np.unique(self.caster.templates.slot)
        if len(bodies) == 0:
            return True
        return len(bodies) == 1 and all(bool(np.all(s == bodies[0])) for s in slots)

    def _fuse(self, start_poses: np.ndarray) -> FusedPlan | None:
        """One mask matrix for every first-hit array's rays, when the world is small."""
        parts, n = [], 0
        for a in self.arrays.values():
            if hasattr(a, "prepare") or len(a.local) == 0:
                continue
            parts.append(Part(a, n, n + len(a.local)))
            n += len(a.local)
        if n == 0:
            return None
        arrays = [p.array for p in parts]
        compiled = getattr(self.caster, "compiled", False)
        if compiled:  # one call casts any number of rays of any kinds
            slot = np.concatenate([a.slot for a in arrays])
            return FusedPlan(
                np.vstack([a.local for a in arrays]),
                slot,
                np.concatenate([a.length for a in arrays]),
                None,
                tuple(parts),
                np.concatenate([a.z for a in arrays]),
                np.concatenate([np.full(len(a.local), a.ray_kind) for a in arrays]),
                self._on_the_only_body([slot]),
                raycast.one_robot(slot),
            )
        self.caster.update(start_poses)
        if n * len(self.caster.current.edges) > raycast.BRUTE_FORCE_MAX_PAIRS:
            return None
        rays = raycast.Rays(
            np.zeros(n),
            np.zeros(n),
            np.zeros(n),
            np.concatenate([a.length for a in arrays]),
            np.concatenate([a.z for a in arrays]),
            np.concatenate([a.slot for a in arrays]),
            np.concatenate([np.full(len(a.local), a.ray_kind) for a in arrays]),
        )
        return FusedPlan(
            np.vstack([a.local for a in arrays]),
            rays.slot,
            rays.length,
            self.caster.fused_plan(self.caster.static_mask(rays)),
            tuple(parts),
            robot=raycast.one_robot(rays.slot),
        )

    def sense(self, poses: np.ndarray, rng: np.random.Generator) -> None:
        """Every sensor's data for ``poses`` (done after each step)."""
        plan = self.fused
        fused_static = plan is not None and plan.static_only
        others = self._others
        if not self._alone and (not fused_static or any(a.needs_moving_bodies for a in others)):
            self.caster.update(poses)  # robot bodies are seen by someone: move them
        if plan is not None:
            ox, oy, ang = raycast.place_rays(plan.local, plan.slot, poses, plan.robot)
            for p in plan.parts:
                ang[p.start : p.stop] = p.array.perturb(ang[p.start : p.stop], rng)
            if plan.mask is None:
                rays = raycast.Rays(ox, oy, ang, plan.length, plan.z, plan.slot, plan.kind)
                h = self.caster.first_hits(rays)
            else:
                h = self.caster.first_hits_masked(ox, oy, ang, plan.length, plan.mask)
            for p in plan.parts:
                s = slice(p.start, p.stop)
                part = raycast.Hits(h.dist[s], h.seg[s])
                p.array.finish(ox[s], oy[s], ang[s], part, self.caster, rng)
        else:
            for a in self.arrays.values():
                if not hasattr(a, "prepare"):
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
