"""The in-process transport: PlayerClient's protocol against a World in this process.

For the GA's thousands of evaluations and for fast tests. It speaks exactly the messages of
``devices.py`` that the Zenoh server publishes, so a seed gives the same trajectory
over both. Lockstep only, with this one client: ``ready`` steps the world and delivers the new
step's data before it returns.
"""

from __future__ import annotations

from ...proxies import wire
from ...proxies.transport import PlayerError
from ..sim.world import World
from .devices import DeviceServer
from .lockstep import Lockstep

#: The one lockstep client of an in-process transport.
CLIENT = "in-process"


class InProcessTransport:
    """Hand to ``PlayerClient(transport=InProcessTransport(world))``."""

    endpoint = "in-process"
    queues = False  # ready() delivers the new step before it returns
    passive = False  # its one client is lockstep: it is what steps the world

    def __init__(self, world: World, name: str | None = None) -> None:
        self.world = world
        self.dev = DeviceServer(world, name or world.name)
        self.lockstep = Lockstep(self.dev)
        self.prefix = self.dev.prefix
        self._deliver = None
        self._robot: str | None = None
        self._open = False

    def open(self, client_id: str, deliver) -> None:
        self._deliver = deliver
        self._open = True

    def subscribe(self, robot: str, sync: bool) -> None:
        self._robot = robot

    def set_sync(self, robot: str, sync: bool) -> None:
        """Lockstep only: nothing else would step the world."""
        if not sync:
            raise PlayerError("PlayerClient::SetDataMode", f"{self.endpoint} is lockstep only")

    def request(self, key: str, payload: bytes, timeout: float) -> bytes:
        try:
            k = wire.parse_key(key)
            if k.kind == wire.K_SIM_REQUEST:
                out = self.dev.sim_request(k.name, payload)
                if k.name == wire.SIM_RESET:
                    self._publish()
                return out
            return self.dev.request(key, payload)
        except wire.WireError as e:
            raise PlayerError("PlayerClient", str(e)) from None

    def command(self, key: str, payload: bytes) -> None:
        try:
            self.dev.command(key, payload)
        except wire.WireError as e:
            raise PlayerError("PlayerClient", str(e)) from None

    def ready(self, tick: int, cmds: list[tuple[str, bytes]]) -> None:
        ls = self.lockstep
        try:
            ls.apply(cmds)
        except wire.WireError as e:
            raise PlayerError("PlayerClient", str(e)) from None
        ls.mark(CLIENT, tick)
        if ls.all_ready((CLIENT,)):
            ls.advance()
        self._publish()

    def pump(self, timeout: float) -> None:
        """Nothing queues here: ``ready`` has delivered the step already."""

    def _publish(self) -> None:
        if self._deliver is not None and self._robot is not None:
            _msgs, bundle = self.dev.robot_data(self._robot, per_device=False)
            self._deliver(wire.bundle_key(self.prefix, self._robot), bundle)

    def server_alive(self) -> bool:
        return self._open

    def close(self) -> None:
        self._open = False
