"""The sensor array: every model of one kind, sensed in one batch (the seam between the kind
table, ``sensing.py`` and each ``models/X.py``).

A kind's array class is built with the kind's models and where each sits
(:data:`Mount`), once per layout, and is one of two sorts:

- a :class:`FirstHitArray` wants the first hit of each ray (a ranger, a blobfinder, a bumper):
  its rays join the other first-hit arrays' in one fused cast; ``perturb`` puts noise on the
  headings before it and ``finish`` turns the hits into readings;
- an :class:`AllHitsArray` wants every hit of each ray (a camera): it casts on its own,
  ``prepare`` planning its cast once per layout.

An array class says which it is by subclassing one of them (``first_hit`` tells the two apart
at run time); ``tests/test_seams.py`` checks every registered kind's array against them.
"""

from __future__ import annotations

from typing import ClassVar, Protocol, runtime_checkable

import numpy as np

from ...casters.protocol import Caster
from ...casters.raycast import Hits

#: Where a sensor model sits: (robot slot or -1 static, pose in that robot's frame, base height).
Mount = tuple[int, tuple[float, float, float], float]


@runtime_checkable
class SensorArray(Protocol):
    """What every sensor array offers: its rays in its robots' frames, a step's update, and
    each model's reading."""

    #: True: a :class:`FirstHitArray`; False: an :class:`AllHitsArray`
    first_hit: ClassVar[bool]
    ray_kind: int  # what its rays can see (``raycast.RANGER``, ``BLOB``, ``CAMERA``, ``BODY``)
    models: list  # the kind's models, in tree order (reading(k) is models[k]'s)
    local: np.ndarray  # (R, 3) ray origins and headings in their robots' frames
    slot: np.ndarray  # (R,) carrying robot (-1 static)
    z: np.ndarray  # (R,) ray heights (m)
    length: np.ndarray  # (R,) ray lengths (m)
    last_rays: tuple | None  # the rays of the last cast, kept for drawing (None: none yet)

    def update(self, caster: Caster, poses: np.ndarray, rng: np.random.Generator) -> None:
        """Cast this array's rays alone for ``poses`` and make its readings."""
        ...

    def reading(self, k: int) -> object:
        """Model ``k``'s current data (what its interface handler sends)."""
        ...


@runtime_checkable
class FirstHitArray(SensorArray, Protocol):
    """An array that wants each ray's first hit: its rays join the fused cast."""

    first_hit: ClassVar[bool] = True
    #: whether :meth:`perturb` changes the headings (if no array's does, the rays are placed
    #: and cast in one call)
    angle_noisy: bool = False

    def perturb(self, ang: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """The ray headings ``ang`` with this array's noise, before the cast (draws from
        ``rng`` in registry order). By default no noise: ``ang`` as it is."""
        return ang

    def finish(
        self,
        ox: np.ndarray,
        oy: np.ndarray,
        ang: np.ndarray,
        hits: Hits,
        caster: Caster,
        rng: np.random.Generator,
    ) -> None:
        """The first hits of this array's rays (placed at ``ox``, ``oy``, ``ang``) -> its
        readings."""
        ...


@runtime_checkable
class AllHitsArray(SensorArray, Protocol):
    """An array that wants every hit of each ray: it casts on its own."""

    first_hit: ClassVar[bool] = False

    #: whether a step must move the robot bodies before this array is cast
    needs_moving_bodies: bool

    def prepare(self, caster: Caster, start_poses: np.ndarray) -> None:
        """Plan this array's casts for a new layout (once, before the first step)."""
        ...
