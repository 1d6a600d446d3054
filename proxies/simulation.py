"""``SimulationProxy``: the simulation itself (Player's simulation interface, plus zenstage's
episode state and ``Reset(seed)``)."""

from __future__ import annotations

from . import wire
from .client import PlayerClient
from .transport import PlayerError


class SimulationProxy:
    interface = "simulation"

    def __init__(self, client: PlayerClient, index: int = 0) -> None:
        if index != 0:
            raise PlayerError("SimulationProxy", "there is one simulation: index 0")
        self.client = client
        self.index = 0

    def _req(self, fun: str, req: str, msg: dict | None = None) -> dict:
        return self.client._request(fun, wire.sim_request_key(self.client.prefix, req), msg)

    def GetPose2d(self, name: str) -> tuple[float, float, float]:
        """True pose (x, y, yaw) of any model by name."""
        x, y, a = self._req("SimulationProxy::GetPose2d", wire.SIM_GET_POSE, {"name": name})["pose"]
        return float(x), float(y), float(a)

    def SetPose2d(self, name: str, x: float, y: float, a: float) -> None:
        """Teleport a robot (takes effect at once, no collision test, as in Stage)."""
        self._req(
            "SimulationProxy::SetPose2d",
            wire.SIM_SET_POSE,
            {"name": name, "pose": [float(x), float(y), float(a)]},
        )

    def Reset(self, seed: int = 0) -> dict:
        """zenstage: restart the episode; every random stream restarts from ``seed``."""
        return self._req("SimulationProxy::Reset", wire.SIM_RESET, {"seed": int(seed)})

    def GetEpisode(self) -> dict:
        """zenstage: status ("running", "goal", "timeout"), robot, time, collisions per robot."""
        return self._req("SimulationProxy::GetEpisode", wire.SIM_EPISODE)["episode"]

    def GetTime(self) -> float:
        """Sim time of the server now (s)."""
        return float(self._req("SimulationProxy::GetTime", wire.SIM_EPISODE)["time"])
