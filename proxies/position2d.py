"""``Position2dProxy``: a mobile base (libplayerc++ position2dproxy.cc)."""

from __future__ import annotations

from dataclasses import dataclass

from . import wire
from .clientproxy import ClientProxy


@dataclass(frozen=True)
class Pose3d:
    """Player's player_pose3d_t (m, rad)."""

    px: float = 0.0
    py: float = 0.0
    pz: float = 0.0
    proll: float = 0.0
    ppitch: float = 0.0
    pyaw: float = 0.0


@dataclass(frozen=True)
class BBox3d:
    """Player's player_bbox3d_t: width, length, height (m)."""

    sw: float = 0.0
    sl: float = 0.0
    sh: float = 0.0


class Position2dProxy(ClientProxy):
    """Drive with ``SetSpeed``/``GoTo``; read the pose estimate, speeds and stall flag."""

    interface = "position2d"

    def __init__(self, client, index: int = 0) -> None:
        self._pos = (0.0, 0.0, 0.0)
        self._vel = (0.0, 0.0, 0.0)
        self._stall = False
        self._geom: tuple[Pose3d, BBox3d] | None = None
        super().__init__(client, index)

    def _decode(self, msg: dict) -> None:
        self._pos = tuple(msg.get("pos", (0.0, 0.0, 0.0)))
        self._vel = tuple(msg.get("vel", (0.0, 0.0, 0.0)))
        self._stall = bool(msg.get("stall", False))

    # commands
    def SetSpeed(self, *args: float) -> None:
        """``SetSpeed(x, yaw)`` or ``SetSpeed(x, y, yaw)``: m/s and rad/s in the robot frame."""
        if len(args) == 2:
            vx, vy, va = args[0], 0.0, args[1]
        elif len(args) == 3:
            vx, vy, va = args
        else:
            raise TypeError("SetSpeed(xspeed, yawspeed) or SetSpeed(xspeed, yspeed, yawspeed)")
        self._send({"vel": [float(vx), float(vy), float(va)]})

    def SetVelHead(self, *args: float) -> None:
        """Not in Stage's plugin (it has no heading control); kept for the API, unsupported."""
        from .transport import PlayerError

        raise PlayerError("Position2dProxy::SetVelHead", "not supported by Stage or zenstage")

    def GoTo(self, x: float, y: float, yaw: float) -> None:
        """Position control with Stage's gains (vel argument of Player's GoTo is ignored)."""
        self._send({"pos": [float(x), float(y), float(yaw)]})

    def SetMotorEnable(self, enable: bool) -> None:
        self._request(
            "Position2dProxy::SetMotorEnable", wire.REQ_MOTOR_POWER, {"enable": bool(enable)}
        )

    def SetOdometry(self, x: float, y: float, yaw: float) -> None:
        self._request(
            "Position2dProxy::SetOdometry",
            wire.REQ_SET_ODOM,
            {"pose": [float(x), float(y), float(yaw)]},
        )

    def ResetOdometry(self) -> None:
        """As libplayerc++: SetOdometry(0, 0, 0)."""
        self.SetOdometry(0.0, 0.0, 0.0)

    def RequestGeom(self) -> None:
        r = self._request("Position2dProxy::RequestGeom", wire.REQ_GEOM)
        p, s = r["pose"], r["size"]
        self._geom = (Pose3d(*p), BBox3d(*s))

    def GetOffset(self) -> Pose3d:
        if self._geom is None:
            self.RequestGeom()
        return self._geom[0]

    def GetSize(self) -> BBox3d:
        if self._geom is None:
            self.RequestGeom()
        return self._geom[1]

    # data
    def GetXPos(self) -> float:
        return float(self._pos[0])

    def GetYPos(self) -> float:
        return float(self._pos[1])

    def GetYaw(self) -> float:
        return float(self._pos[2])

    def GetXSpeed(self) -> float:
        return float(self._vel[0])

    def GetYSpeed(self) -> float:
        return float(self._vel[1])

    def GetYawSpeed(self) -> float:
        return float(self._vel[2])

    def GetStall(self) -> bool:
        return self._stall
