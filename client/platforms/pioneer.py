"""The Pioneer P3-DX platform: Player's Position2d, 16 sonars and the blob finder.

The paper's module methods for the Pioneer (its sec. 3.4-3.5): sonar ranges in metres become
antigens by the index of the smallest range (4-9 right, 10-13 rear, 0-3 and 14-15 left;
obstacle below tau1 = 0.15 m, collision below tau2 = 0.04 m); Player's blob finder gives the
target; the genome's e-puck wheel speeds (L, R) in psi/s are converted by eq. (2) and (3)
into Position2d ``SetSpeed(v, omega)``.
"""

from __future__ import annotations

from ...proxies import BlobfinderProxy, PlayerClient, Position2dProxy, RangerProxy
from ..stl.antigens import sonar_proximity
from ..stl.params import Params
from ..stl.params import Pioneer as PioneerParams
from ..stl.sensing import NO_BLOB, BlobInfo, Sensors, blob_side
from .base import Platform


def wheel_speeds_to_velocity(left: float, right: float, p: PioneerParams) -> tuple[float, float]:
    """Eq. (2) v = psi r_p (R + L) / 2 (m/s) and eq. (3) omega = zeta psi r_e (R - L) / a_e."""
    v = p.psi_rad * p.wheel_radius_m * (right + left) / 2.0
    omega = p.zeta * p.psi_rad * p.epuck_wheel_radius_m * (right - left) / p.epuck_axle_m
    return v, omega


class PioneerRobot(Platform):
    platform = "pioneer"
    needs = ("position2d:0", "ranger:0", "blobfinder:0")

    def __init__(self, client: PlayerClient, params: Params) -> None:
        super().__init__(client, params.pioneer.nearer_margin_m)
        self.params = params
        self.sonar: RangerProxy | None = None
        self.blobfinder: BlobfinderProxy | None = None

    def InitializeRobot(self) -> None:
        """Block 1: subscribe the base, the sonar ring and the blob finder."""
        self._check_devices()
        self.position = Position2dProxy(self.client, 0)
        self.sonar = RangerProxy(self.client, 0)
        self.blobfinder = BlobfinderProxy(self.client, 0)

    def ReadSensors(self) -> Sensors:
        """Block 4: wait for the next step's data; the sonar rule gives the nearest obstacle."""
        self._read()
        ranges = self.sonar.GetRanges().tolist()
        p = self.params.pioneer
        return Sensors(
            sonar_proximity(ranges, p.obstacle_m, p.collision_m),
            self.client.time,
            self._pose(),
            self.position.GetStall(),
            self.client.done,
            ranges,
        )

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
