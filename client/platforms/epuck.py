"""The e-puck platform: Webots-style differential wheels, 8 IR sensors and the camera.

The paper's module methods for the e-puck (its sec. 3.4-3.5): raw IR values (higher = closer)
become antigens by the index of the largest (0-2 right, 3-4 rear, 5-7 left; obstacle above
tau1 = 250, collision above tau2 = 2400); Weblobs finds the target in the camera image; the
genome's wheel speeds (L, R) in psi/s go straight to the wheels. As on the Pioneer
(``[epuck] stall_is_collision``, zenstage's choice), a refused move reads as a collision on the
side of the largest reading: the IR beams leave blind spots (a wall's 2 cm end face straight
ahead passes between ps0 and ps7), and a robot pressed against a wall must know it.
"""

from __future__ import annotations

import dataclasses

from ...proxies import CameraProxy, DiffWheelsProxy, PlayerClient, Position2dProxy, RangerProxy
from .. import weblobs
from ..stl.antigens import ir_proximity
from ..stl.params import Params
from ..stl.sensing import LEVEL_COLLISION, NO_BLOB, BlobInfo, Sensors, blob_side
from .base import Platform


class EpuckRobot(Platform):
    platform = "epuck"
    needs = ("diffwheels:0", "ranger:0", "camera:0", "position2d:0")

    def __init__(self, client: PlayerClient, params: Params) -> None:
        super().__init__(client, params.epuck.nearer_margin_ir)
        self.params = params
        self.thresholds = dataclasses.asdict(params.weblobs)
        self.wheels: DiffWheelsProxy | None = None
        self.ir: RangerProxy | None = None
        self.camera: CameraProxy | None = None

    def InitializeRobot(self) -> None:
        """Block 1: subscribe the wheels, the IR sensors and the camera (and the pose)."""
        self._check_devices()
        self.wheels = DiffWheelsProxy(self.client, 0)
        self.ir = RangerProxy(self.client, 0)
        self.camera = CameraProxy(self.client, 0)
        self.position = Position2dProxy(self.client, 0)

    def ReadSensors(self) -> Sensors:
        """Block 4: wait for the next step's data; the IR rule gives the nearest obstacle."""
        self._read()
        values = self.ir.GetRanges().tolist()
        p = self.params.epuck
        proximity = ir_proximity(values, p.obstacle_ir, p.collision_ir)
        stalled = self.position.GetStall()
        if stalled and p.stall_is_collision and proximity.level != LEVEL_COLLISION:
            proximity = proximity._replace(level=LEVEL_COLLISION)
        return Sensors(proximity, self.client.time, self._pose(), stalled, self.client.done, values)

    def GetBlobInfo(self) -> BlobInfo:
        """Block 5: Weblobs on the camera image; the largest blob left, centre or right."""
        image = self.camera.GetImage()
        best = weblobs.largest_blob(image, **self.thresholds)
        if best is None:
            return NO_BLOB
        side = blob_side(best.x, image.shape[1], self.params.target.centre_band)
        return BlobInfo(True, side, float(best.area))

    def Execute(self, left: float, right: float) -> None:
        """Block 11: the wheel speeds in psi/s, as the Webots differential wheels take them."""
        self.wheels.SetSpeed(left, right)
