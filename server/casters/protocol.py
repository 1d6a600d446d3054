"""The caster contract: what sensing asks of a ray caster.

Two casters meet it: the numpy reference (``raycast.RayCaster``: every ray against every
segment, the oracle) and the compiled one (``fastcast.CompiledCaster``: a grid walk, the
default). A sensor or ``Sensing`` uses only what is written here, whichever it is given.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from .rays import CameraView, Hits, Rays, Segments


@runtime_checkable
class Caster(Protocol):
    """Casts rays against static segments plus robot bodies at their current poses.

    Built from ``(static, robot_templates, n_robots)``: the static segments in world
    coordinates and each robot's outline in its own frame (``slot`` set, sorted by slot). A
    hit names a segment by its index in :attr:`current`: the static segments, then the robot
    edges. A ray never hits a segment its kind does not see (``Segments.visible``), one outside
    its height (unless its kind sees every height, ``rays.ANY_HEIGHT``) or its own robot's.
    """

    #: every segment a hit can name, the robot edges where the last :meth:`update` put them
    current: Segments
    #: the robot outlines in their robots' frames (``slot``: whose)
    templates: Segments
    #: True: sensing may leave :meth:`update` out while no ray can meet a moving body (every
    #: ray rides on the world's one robot body, which its own rays never see). The reference
    #: says False: it places every body every step, so comparing the two checks the shortcut.
    skips_unseen_bodies: bool

    def update(self, poses: np.ndarray) -> None:
        """Place the robot bodies at ``poses`` (N, 3: x, y, heading)."""
        ...

    def first_hits(self, rays: Rays) -> Hits:
        """The nearest hit of every ray (its length and -1 on a miss)."""
        ...

    def first_hits_local(
        self,
        local: np.ndarray,
        slot: np.ndarray,
        poses: np.ndarray,
        length: np.ndarray,
        z: np.ndarray,
        kind: np.ndarray,
        robot: int | None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, Hits]:
        """Rays given in their robots' frames (``rays.place_rays``: ``local``, ``slot``,
        ``robot``) placed at ``poses`` and cast: (ox, oy, heading, their nearest hits)."""
        ...

    def all_hits(self, rays: Rays) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every hit as (ray, segment, distance) arrays, sorted by ray, distance, segment."""
        ...

    def paint(
        self, img: np.ndarray, ri: np.ndarray, si: np.ndarray, t: np.ndarray, view: CameraView
    ) -> None:
        """Paint one camera's hits (``all_hits`` rows of its rays) into ``img`` (H x W x 3,
        uint8) in place: each pixel takes the colour of the nearest hit covering it."""
        ...
