"""``RangerProxy``: sonar, IR and laser rangers (libplayerc++ rangerproxy.cc)."""

from __future__ import annotations

import contextlib
import math

import numpy as np

from . import wire
from .clientproxy import ClientProxy
from .position2d import BBox3d, Pose3d
from .transport import PlayerError


class RangerProxy(ClientProxy):
    """Ranges in metres (raw sensor values for zenstage's lookup-table IR sensors)."""

    interface = "ranger"

    def __init__(self, client, index: int = 0) -> None:
        self._ranges = np.zeros(0)
        self._intensity_bytes = b""  # as received; decoded when first asked for
        self._intensity_array: np.ndarray | None = np.zeros(0)
        self._config: dict = {}
        self._device_pose, self._device_size = Pose3d(), BBox3d()
        self._element_poses: list[Pose3d] = []
        self._element_sizes: list[BBox3d] = []
        super().__init__(client, index)
        # as libplayerc++: ask for configuration and geometry, swallowing errors
        for f in (self.RequestConfigure, self.RequestGeom):
            with contextlib.suppress(PlayerError):
                f()

    def _decode(self, msg: dict) -> None:
        self._ranges = wire.from_f32(msg.get("ranges", b""), "ranges")
        # checked now, decoded only if asked for: most controllers never read intensities
        self._intensity_bytes = wire.check_f32(msg.get("intensities", b""), "intensities")
        self._intensity_array = None

    @property
    def _intensities(self) -> np.ndarray:
        a = self._intensity_array
        if a is None:
            a = self._intensity_array = wire.from_f32(self._intensity_bytes, "intensities")
        return a

    # data
    def GetRangeCount(self) -> int:
        return len(self._ranges)

    def GetRange(self, index: int) -> float:
        return float(self._ranges[self._check("RangerProxy::GetRange", index, len(self._ranges))])

    def __getitem__(self, index: int) -> float:
        return self.GetRange(index)

    def __len__(self) -> int:
        return len(self._ranges)

    def GetRanges(self) -> np.ndarray:
        """zenstage: all ranges at once (a copy)."""
        return self._ranges.copy()

    def GetIntensityCount(self) -> int:
        return len(self._intensities)

    def GetIntensity(self, index: int) -> float:
        i = self._check("RangerProxy::GetIntensity", index, len(self._intensities))
        return float(self._intensities[i])

    def GetBearing(self, index: int) -> float:
        """libplayerc's bearing of reading ``index`` (rad, in the device frame)."""
        self._check("RangerProxy::GetBearing", index, len(self._ranges))
        if len(self._element_poses) <= 1:
            fov = self._config.get("max_angle", 0.0) - self._config.get("min_angle", 0.0)
            step = fov / max(len(self._ranges) - 1, 1)  # the real spacing (Stage's res is off)
            return self._config.get("min_angle", 0.0) + index * step + self._device_pose.pyaw
        return self._element_poses[index].pyaw

    def GetPointCount(self) -> int:
        return len(self._ranges)

    def GetPoint(self, index: int) -> tuple[float, float, float]:
        """The reading as a point (x, y, z) in the ranger's frame."""
        r = self.GetRange(index)
        b = self.GetBearing(index)
        if len(self._element_poses) > 1:
            e = self._element_poses[index]
            return (e.px + r * math.cos(b), e.py + r * math.sin(b), e.pz)
        return (r * math.cos(b), r * math.sin(b), 0.0)

    # geometry and configuration
    def RequestGeom(self) -> None:
        g = self._request("RangerProxy::RequestGeom", wire.REQ_GEOM)
        self._device_pose = Pose3d(*g["pose"])
        self._device_size = BBox3d(*g["size"])
        self._element_poses = [Pose3d(*p) for p in g.get("element_poses", [])]
        self._element_sizes = [BBox3d(*s) for s in g.get("element_sizes", [])]

    def RequestConfigure(self) -> None:
        self._config = self._request("RangerProxy::RequestConfigure", wire.REQ_CONFIG)

    def Configure(self, *args: float) -> None:
        """Stage's ranger does not take a new configuration; raises PlayerError like a NACK."""
        self._request("RangerProxy::Configure", wire.REQ_SET_CONFIG, {"config": list(args)})

    def SetPower(self, enable: bool) -> None:
        self._request("RangerProxy::SetPower", wire.REQ_POWER, {"enable": bool(enable)})

    def SetIntensityData(self, enable: bool) -> None:
        """Intensities are always sent; accepted for the API."""

    def GetElementCount(self) -> int:
        return len(self._element_poses)

    def GetElementPose(self, index: int) -> Pose3d:
        return self._element_poses[
            self._check("RangerProxy::GetElementPose", index, len(self._element_poses))
        ]

    def GetElementSize(self, index: int) -> BBox3d:
        return self._element_sizes[
            self._check("RangerProxy::GetElementSize", index, len(self._element_sizes))
        ]

    def GetDevicePose(self) -> Pose3d:
        return self._device_pose

    def GetDeviceSize(self) -> BBox3d:
        return self._device_size

    def _cfg(self, k: str) -> float:
        return float(self._config.get(k, 0.0))

    def GetMinAngle(self) -> float:
        return self._cfg("min_angle")

    def GetMaxAngle(self) -> float:
        return self._cfg("max_angle")

    def GetAngularRes(self) -> float:
        return self._cfg("angular_res")

    def GetMinRange(self) -> float:
        return self._cfg("min_range")

    def GetMaxRange(self) -> float:
        return self._cfg("max_range")

    def GetRangeRes(self) -> float:
        return self._cfg("range_res")

    def GetFrequency(self) -> float:
        return self._cfg("frequency")
