"""The lockstep rule, once, for both transports (``zenoh_service.py``, ``inprocess.py``).

Step k's data is out; each lockstep client answers with a ready mark for k that carries its
commands; once every lockstep client is ready for k (and the episode is running) the commands
have been applied, the world steps and the tick moves on to k + 1, whose data goes out. A
reset also moves the tick on, so a client never mistakes an old step for a new one.

The Zenoh service has many clients that come and go (liveliness tokens); the in-process
transport has exactly one. Both hand each ready mark to :meth:`Lockstep.ready` and publish
when it says the world stepped.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable

from ...proxies import wire
from .devices import DeviceServer


class Lockstep:
    """Commands, ready marks and steps of one DeviceServer's world (callers hold its lock)."""

    def __init__(self, dev: DeviceServer) -> None:
        self.dev = dev
        self.world = dev.world
        self.marks: dict[str, int] = {}  # client -> the last tick it is ready for

    @property
    def tick(self) -> int:
        return self.dev.tick

    def apply(
        self,
        cmds: Iterable,
        drop: Callable[[str, str], None] | None = None,
        robot: str | None = None,
    ) -> None:
        """Apply a ready mark's commands ([key, payload] each); a bad one is dropped (``drop``
        gets its key and why) or, without ``drop``, raises WireError. The others still apply.
        With ``robot`` (the robot whose ready key it came on) a command for another robot is
        refused: access control on a robot's keys then covers its commands too."""
        for item in cmds:
            try:
                if not (isinstance(item, (list, tuple)) and len(item) == 2):
                    raise wire.WireError("ready: each command must be [key, payload]")
                key = item[0]
                if not isinstance(key, str):
                    raise wire.WireError(f"ready: a command key must be a string, got {key!r}")
                d = self.dev.command_device(key)
                if robot is not None and d.robot != robot:
                    raise wire.WireError(
                        f"ready for {robot}: a command for {key!r} is not its robot's"
                    )
                self.dev.command(key, item[1], d)
            except Exception as e:
                if drop is None:
                    raise
                key = item[0] if isinstance(item, (list, tuple)) and item else item
                drop(str(key), str(e))

    def mark(self, client: str, tick: int) -> None:
        """``client`` is done with step ``tick``."""
        self.marks[client] = max(tick, self.marks.get(client, -1))

    def forget(self, client: str) -> None:
        self.marks.pop(client, None)

    def all_ready(self, clients: Iterable[str]) -> bool:
        """Every one of ``clients`` (at least one) is ready for the current tick."""
        t = self.dev.tick
        seen = False
        for c in clients:
            seen = True
            if self.marks.get(c, -1) < t:
                return False
        return seen

    def advance(self) -> bool:
        """Step the world (if its episode runs) and move the tick on; True if it stepped."""
        if self.world.done:
            return False
        self.world.step()
        self.dev.tick += 1
        return True
