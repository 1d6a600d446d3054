"""What the two platform modules share: the client, the pose and stall readout, the episode.

Both robots are served with a ``position2d:0``; the e-puck's is read only for its pose (the
log) and its stall flag (block 7's stall penalty), never driven.
"""

from __future__ import annotations

import time

from ...proxies import PlayerClient, Position2dProxy
from ..stl.sensing import Sensors


class PlatformError(Exception):
    """The robot lacks a device the platform needs (say, ``--platform epuck`` on a Pioneer)."""


class Platform:
    """A robot of one kind behind a PlayerClient; subclasses add the paper's module methods."""

    platform = ""
    #: Devices InitializeRobot needs, as "interface:index".
    needs: tuple[str, ...] = ()

    def __init__(self, client: PlayerClient, nearer_margin: float) -> None:
        self.client = client
        self.robot = client.robot
        self.nearer_margin = nearer_margin
        #: thread CPU clock (time.thread_time) when the last client.Read returned, kept while
        #: ``time_reads`` is on: the loop counts the controller's own CPU time from there to
        #: the end of the cycle. Off unless asked (``loop.run(time_cpu=True)``): in a sandbox
        #: the thread clock is a system call, and cost a third of an e-puck run's time.
        self.read_done_at = 0.0
        self.time_reads = False
        self.position: Position2dProxy | None = None

    def _check_devices(self) -> None:
        have = {d.addr for d in self.client.GetDeviceList()}
        missing = [d for d in self.needs if d not in have]
        if missing:
            raise PlatformError(
                f"robot {self.robot} has no {', '.join(missing)} for the {self.platform} "
                f"platform (it has {', '.join(sorted(have))})"
            )

    def _read(self) -> None:
        self.client.Read()
        if self.time_reads:
            self.read_done_at = time.thread_time()

    def _pose(self) -> tuple[float, float, float]:
        p = self.position
        return (p.GetXPos(), p.GetYPos(), p.GetYaw())

    def ObstacleChange(self, prev: Sensors, now: Sensors) -> int:
        """Block 7's reading of the sensors: +1 the nearest obstacle got nearer, -1 farther."""
        d = now.proximity.nearness - prev.proximity.nearness
        if d > self.nearer_margin:
            return 1
        if d < -self.nearer_margin:
            return -1
        return 0

    def Episode(self) -> dict:
        """Status ("goal", "timeout", "running"), end time and this robot's collisions."""
        ep = self.client.episode
        return {
            "status": ep.get("status", "running"),
            "time": ep.get("time") if ep.get("time") is not None else self.client.time,
            "collisions": int(ep.get("collisions", {}).get(self.robot, 0)),
        }

    def Execute(self, left: float, right: float) -> None:  # pragma: no cover - abstract
        raise NotImplementedError
