"""``BumperProxy``: an array of touch sensors (libplayerc++ BumperProxy, Stage's bumper)."""

from __future__ import annotations

from dataclasses import dataclass

from . import wire
from .clientproxy import ClientProxy
from .position2d import Pose3d


@dataclass(frozen=True)
class BumperDefine:
    """Player's player_bumper_define_t: a transducer's pose, length and radius (m)."""

    pose: Pose3d
    length: float
    radius: float  # of curvature; 0 for a straight bumper (all of Stage's)


class BumperProxy(ClientProxy):
    """Which of a bumper array's transducers are pressed this step."""

    interface = "bumper"

    def __init__(self, client, index: int = 0) -> None:
        self._bumped = b""
        self._poses: list[BumperDefine] | None = None
        super().__init__(client, index)

    def _decode(self, msg: dict) -> None:
        raw = msg.get("bumpers", b"")
        self._bumped = bytes(raw) if isinstance(raw, (bytes, bytearray)) else b""

    def GetCount(self) -> int:
        """The number of transducers (of the last data)."""
        return len(self._bumped)

    def IsBumped(self, index: int) -> int:
        """1 if transducer ``index`` is pressed, else 0; out of range raises PlayerError."""
        return self._bumped[self._check("BumperProxy::IsBumped", index, len(self._bumped))]

    def __getitem__(self, index: int) -> bool:
        return bool(self.IsBumped(index))

    def __len__(self) -> int:
        return len(self._bumped)

    def IsAnyBumped(self) -> bool:
        return any(self._bumped)

    def RequestBumperConfig(self) -> None:
        """Fetch every transducer's pose and length (Player's bumper geometry request)."""
        g = self._request("BumperProxy::RequestBumperConfig", wire.REQ_GEOM)
        self._poses = [
            BumperDefine(Pose3d(*pose), float(length), float(radius))
            for pose, length, radius in g.get("bumper_def", [])
        ]

    def GetPoseCount(self) -> int:
        if self._poses is None:
            self.RequestBumperConfig()
        return len(self._poses)

    def GetPose(self, index: int) -> BumperDefine:
        """Transducer ``index``'s pose and length (fetched once if need be)."""
        if self._poses is None:
            self.RequestBumperConfig()
        return self._poses[self._check("BumperProxy::GetPose", index, len(self._poses))]
