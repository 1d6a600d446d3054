"""The Pioneer P3-DX platform: Player's Position2d, 16 sonars and the blob finder.

The paper's module methods for the Pioneer (its sec. 3.4-3.5): sonar ranges in metres become
antigens by the index of the smallest range (4-9 right, 10-13 rear, 0-3 and 14-15 left;
obstacle below tau1 = 0.15 m, collision below tau2 = 0.04 m); Player's blob finder gives the
target; the genome's e-puck wheel speeds (L, R) in psi/s become Position2d
``SetSpeed(v, omega)``.

Three of zenstage's choices, each a ``[pioneer]`` parameter with the paper's reading selectable
(``client/stl/README.md`` gives the evidence):

- ``hull_relative``: tau1 and tau2 apply to the distance from the hull, each sonar's range less
  its transducer's inset (how far inside the body it sits along its beam; up to 5.4 cm on the
  sides, 9.3 cm for sonar 14). The e-puck's IR sensors sit on its skin, so this is the reading
  the e-puck's thresholds have. ``stall_is_collision``: a refused move (Position2d's stall: the
  body touches something) reads as a collision on the side of the nearest echo, whatever the
  sonars say; without it a side contact reads only as "obstacle".
- ``sonar_sides``: "paper" groups the sonars as the paper does; "axle" from the geometry the
  server reports: a sonar behind the wheel axle reads "rear", one ahead "left" or "right" by its
  heading (sonars 0-3 left, 4-7 right, 8-15 rear on the P3-DX). The Pioneer turns about its
  axle with most of its body behind it, so a turn on the spot away from a wall seen by a side
  sonar behind the axle (14, 15 or 8, 9) swings the body's rear into that wall, where the
  e-puck's round body turns free; only a move forwards draws away from it, which is what the
  genome does for "rear".
- ``kinematics``: "paper" is eq. (2) v = psi r_p (R + L) / 2 and eq. (3) omega = zeta psi r_e
  (R - L) / a_e; "similar" makes the Pioneer an e-puck scaled by ``similarity_k`` in length and
  slowed by ``similarity_tau`` in time: v = (k / tau) psi r_e (R + L) / 2, omega = (1 / tau)
  psi r_e (R - L) / a_e, so it traces the e-puck's paths at k times their size.
"""

from __future__ import annotations

import math

from ...proxies import BlobfinderProxy, PlayerClient, Position2dProxy, RangerProxy
from ..stl.antigens import PIONEER_SONAR_SIDES, axle_sides, sonar_proximity
from ..stl.params import Params
from ..stl.params import Pioneer as PioneerParams
from ..stl.sensing import LEVEL_COLLISION, NO_BLOB, BlobInfo, Sensors, blob_side
from .base import Platform

#: The P3-DX's body outline as Stage draws every pioneer (its pioneer2dx block, x forward, y
#: left, in the block's own units): scaled to Position2d's size and shifted by its offset it
#: is the hull the sonar insets are measured to. The platform module's one piece of body
#: knowledge, as a Player driver knows its robot.
P3DX_OUTLINE = (
    (-0.2, 0.12),
    (-0.2, -0.12),
    (-0.12, -0.2555),
    (0.12, -0.2555),
    (0.2, -0.12),
    (0.2, 0.12),
    (0.12, 0.2555),
    (-0.12, 0.2555),
)


def wheel_speeds_to_velocity(left: float, right: float, p: PioneerParams) -> tuple[float, float]:
    """(L, R) in psi/s -> (v m/s, omega rad/s) by ``p.kinematics`` (see the module text)."""
    if p.kinematics == "similar":
        v = p.similarity_k * p.psi_rad * p.epuck_wheel_radius_m * (right + left) / 2.0
        omega = p.psi_rad * p.epuck_wheel_radius_m * (right - left) / p.epuck_axle_m
        return v / p.similarity_tau, omega / p.similarity_tau
    v = p.psi_rad * p.wheel_radius_m * (right + left) / 2.0
    omega = p.zeta * p.psi_rad * p.epuck_wheel_radius_m * (right - left) / p.epuck_axle_m
    return v, omega


def hull(size_length: float, size_width: float, offset: tuple[float, float]) -> list:
    """The body outline (x, y) in the robot's frame: P3DX_OUTLINE fitted to the size, shifted."""
    xs = [x for x, _ in P3DX_OUTLINE]
    ys = [y for _, y in P3DX_OUTLINE]
    sx = size_length / (max(xs) - min(xs))
    sy = size_width / (max(ys) - min(ys))
    return [(offset[0] + x * sx, offset[1] + y * sy) for x, y in P3DX_OUTLINE]


def inset(x: float, y: float, heading: float, outline: list) -> float:
    """How far a beam from (x, y) along ``heading`` runs before it leaves the outline (m).

    0 for a transducer on or outside the outline (nothing of the body lies in its way).
    """
    dx, dy = math.cos(heading), math.sin(heading)
    best = math.inf
    n = len(outline)
    for k in range(n):
        (ax, ay), (bx, by) = outline[k], outline[(k + 1) % n]
        ex, ey = bx - ax, by - ay
        den = dx * ey - dy * ex
        if abs(den) < 1e-12:
            continue
        t = ((ax - x) * ey - (ay - y) * ex) / den  # along the beam
        u = ((ax - x) * dy - (ay - y) * dx) / den  # along the edge
        if t >= 0.0 and 0.0 <= u <= 1.0:
            best = min(best, t)
    return 0.0 if not math.isfinite(best) else best


class PioneerRobot(Platform):
    platform = "pioneer"
    needs = ("position2d:0", "ranger:0", "blobfinder:0")

    def __init__(self, client: PlayerClient, params: Params) -> None:
        super().__init__(client, params.pioneer.nearer_margin_m)
        self.params = params
        self.sonar: RangerProxy | None = None
        self.blobfinder: BlobfinderProxy | None = None
        #: each sonar's inset (m): its range less this is its distance from the hull
        self.insets: list[float] = []
        #: each sonar's side (SIDE_*): the paper's grouping, or by the axle (``sonar_sides``)
        self.sides: tuple[int, ...] = PIONEER_SONAR_SIDES

    def InitializeRobot(self) -> None:
        """Block 1: subscribe the base, the sonar ring and the blob finder."""
        self._check_devices()
        self.position = Position2dProxy(self.client, 0)
        self.sonar = RangerProxy(self.client, 0)
        self.blobfinder = BlobfinderProxy(self.client, 0)
        p = self.params.pioneer
        if p.hull_relative or p.sonar_sides == "axle":
            poses = self._sonar_poses()
            if p.hull_relative:
                size, off = self.position.GetSize(), self.position.GetOffset()
                outline = hull(size.sl, size.sw, (off.px, off.py))
                self.insets = [inset(x, y, h, outline) for x, y, h in poses]
            if p.sonar_sides == "axle":
                self.sides = axle_sides(poses)

    def _sonar_poses(self) -> list[tuple[float, float, float]]:
        """Each sonar's (x, y, heading) in the robot's frame, from the geometry the server
        reports (Player's RequestGeom)."""
        self.sonar.RequestGeom()
        dev = self.sonar.GetDevicePose()
        c, s = math.cos(dev.pyaw), math.sin(dev.pyaw)
        out = []
        for k in range(self.sonar.GetElementCount()):
            e = self.sonar.GetElementPose(k)
            x = dev.px + c * e.px - s * e.py
            y = dev.py + s * e.px + c * e.py
            out.append((x, y, dev.pyaw + e.pyaw))
        return out

    def ReadSensors(self) -> Sensors:
        """Block 4: wait for the next step's data; the sonar rule gives the nearest obstacle."""
        self._read()
        ranges = self.sonar.GetRanges().tolist()
        p = self.params.pioneer
        near = ranges
        if self.insets:
            near = [max(0.0, r - d) for r, d in zip(ranges, self.insets, strict=True)]
        proximity = sonar_proximity(near, p.obstacle_m, p.collision_m, self.sides)
        stalled = self.position.GetStall()
        if stalled and p.stall_is_collision and proximity.level != LEVEL_COLLISION:
            proximity = proximity._replace(level=LEVEL_COLLISION)
        return Sensors(proximity, self.client.time, self._pose(), stalled, self.client.done, ranges)

    def GetBlobInfo(self) -> BlobInfo:
        """Block 5: is a target blob seen, and is the largest left, centre or right."""
        bf = self.blobfinder
        if bf.GetCount() == 0:
            return NO_BLOB
        best = max((bf.GetBlob(k) for k in range(bf.GetCount())), key=lambda b: b.area)
        width = bf.GetWidth() or 1
        side = blob_side(best.x, width, self.params.target.centre_band)
        return BlobInfo(True, side, float(best.area))

    def Execute(self, left: float, right: float) -> None:
        """Block 11 with the paper's two extra lines: (L, R) psi/s -> SetSpeed(v, omega)."""
        v, omega = wheel_speeds_to_velocity(left, right, self.params.pioneer)
        self.position.SetSpeed(v, omega)
