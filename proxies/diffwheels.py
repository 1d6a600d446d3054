"""``DiffWheelsProxy``: Webots-style differential wheels (the e-puck's motors and encoders).

Speeds are in wheel steps per second (the e-puck's psi = 0.00683 rad per step, up to 1000
steps/s); encoders count steps.
"""

from __future__ import annotations

from . import wire
from .clientproxy import ClientProxy


class DiffWheelsProxy(ClientProxy):
    interface = "diffwheels"

    def __init__(self, client, index: int = 0) -> None:
        self._encoders = (0.0, 0.0)
        self._speeds = (0.0, 0.0)
        self._config: dict = {}
        super().__init__(client, index)

    def _decode(self, msg: dict) -> None:
        self._encoders = tuple(msg.get("encoders", (0.0, 0.0)))
        self._speeds = tuple(msg.get("speeds", (0.0, 0.0)))

    def SetSpeed(self, left: float, right: float) -> None:
        """Wheel speeds in steps/s (clamped by the robot's wheel_speed_max)."""
        self._send({"wheels": [float(left), float(right)]})

    def GetLeftSpeed(self) -> float:
        return float(self._speeds[0])

    def GetRightSpeed(self) -> float:
        return float(self._speeds[1])

    def GetLeftEncoder(self) -> float:
        return float(self._encoders[0])

    def GetRightEncoder(self) -> float:
        return float(self._encoders[1])

    def SetEncoders(self, left: float, right: float) -> None:
        self._request(
            "DiffWheelsProxy::SetEncoders",
            wire.REQ_SET_ENCODERS,
            {"encoders": [float(left), float(right)]},
        )

    def RequestConfig(self) -> dict:
        """Wheel radius, axle length (m), step angle (rad) and top speed (steps/s)."""
        self._config = self._request("DiffWheelsProxy::RequestConfig", wire.REQ_CONFIG)
        return dict(self._config)

    def GetWheelStep(self) -> float:
        if not self._config:
            self.RequestConfig()
        return float(self._config["wheel_step"])
