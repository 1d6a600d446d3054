"""``PlayerClient``: a connection to one robot of a zenstage server, libplayerc++ style.

As in libplayerc++'s PULL mode, :meth:`PlayerClient.Read` blocks until the next step's data
of every subscribed device has arrived and then updates all proxies at once. In lockstep (the
default) Read also tells the server this client is done with the current step; the commands
issued since the last Read travel with that message, so the server applies them atomically.

The transport is Zenoh unless another is handed in (``server.inprocess.InProcessTransport``
runs the same protocol against a World in this process).
"""

from __future__ import annotations

import time
import uuid
from dataclasses import dataclass
from typing import Any

from . import wire
from .constants import PLAYER_DATAMODE_PULL, PLAYER_DATAMODE_PUSH
from .inbox import Inbox
from .transport import PlayerError, Transport

#: Chosen defaults (seconds): how long to look for a server, a request's answer, a step's data.
CONNECT_TIMEOUT = 2.0
REQUEST_TIMEOUT = 5.0
READ_TIMEOUT = 30.0
#: Chosen: a Read that has waited this long (s) asks for the current data directly.
RESYNC_AFTER = 1.0
#: Chosen: how often (s) a waiting Read checks that the server is still there.
ALIVE_CHECK_S = 0.1


@dataclass(frozen=True)
class DeviceInfo:
    """One entry of :meth:`PlayerClient.GetDeviceList` (Player's playerc_device_info_t)."""

    robot: str
    interface: str
    index: int
    model: str
    drivername: str = "zenstage"

    @property
    def addr(self) -> str:
        return f"{self.interface}:{self.index}"


class PlayerClient:
    """Connect to robot ``robot`` of the zenstage server at ``host:port``.

    ``sync`` (default True) makes this client a lockstep participant: the server waits for it
    every step. A passive client (``sync=False``: a viewer, a logger) never holds the clock.
    """

    def __init__(
        self,
        host: str = "localhost",
        port: int = wire.DEFAULT_PORT,
        robot: str | None = None,
        timeout: float = CONNECT_TIMEOUT,
        *,
        name: str | None = None,
        sync: bool = True,
        transport: Transport | None = None,
        connect: str | None = None,
        zenoh_config: str | None = None,
        read_timeout: float = READ_TIMEOUT,
    ) -> None:
        self.client_id = f"c{uuid.uuid4().hex[:10]}"
        self.sync = sync
        self._request_timeout = REQUEST_TIMEOUT
        self._read_timeout = read_timeout
        self._inbox = Inbox()
        self._cond = self._inbox.cond
        self._incoming = self._inbox.devices
        self._clock: dict = {"tick": -1, "step": 0, "time": 0.0, "done": False, "episode": {}}
        self._proxies: list[Any] = []
        #: (device, proxy) of every proxy, and the devices alone: what a step's Read looks up,
        #: built once
        self._subscribed: list[tuple[tuple[str, int], Any]] = []
        self._wanted: list[tuple[str, int]] = []
        self._pending: dict[str, bytes] = {}
        self._first_read = True
        self._closed = False
        if transport is None:
            from .zenoh_transport import ZenohTransport

            transport = ZenohTransport(
                connect or wire.endpoint(host, port), timeout, name, zenoh_config
            )
        self.transport = transport
        #: a transport that queues what arrives (Zenoh's) is read by Read in its own thread
        self._pump = transport.pump if transport.queues else None
        self.host, self.port = host, port
        transport.open(self.client_id, self._inbox.deliver)
        info = wire.unpack(
            self._raw_request(wire.sim_request_key(transport.prefix, wire.SIM_DEVICES), {})
        )
        self.world = info.get("world")
        self.interval = float(info.get("interval", 0.1))
        robots: dict[str, list] = info.get("robots", {})
        self.robots = sorted(robots)
        if robot is None:
            if len(robots) != 1:
                self.close()
                raise PlayerError(
                    "PlayerClient",
                    f"server {transport.prefix} has robots {', '.join(self.robots) or 'none'}: "
                    "choose one with robot=NAME",
                )
            robot = self.robots[0]
        if robot not in robots:
            self.close()
            raise PlayerError(
                "PlayerClient",
                f'unknown robot "{robot}" (known: {", ".join(self.robots) or "none"})',
            )
        self.robot = robot
        self._inbox.robot = robot
        self._devices = [DeviceInfo(robot, i, int(n), m) for i, n, m in robots[robot]]
        transport.subscribe(robot, sync)
        snap = wire.unpack(
            self._raw_request(
                wire.sim_request_key(transport.prefix, wire.SIM_SNAPSHOT),
                {"robot": robot, "client": self.client_id, "sync": sync},
            )
        )
        for key, payload in snap.get("messages", []):
            self._deliver(key, payload)

    # -- plumbing ---------------------------------------------------------------------------
    @property
    def prefix(self) -> str:
        return self.transport.prefix

    @property
    def _clock_in(self) -> dict | None:
        """The newest clock received (``Read`` adopts it)."""
        return self._inbox.clock

    def _deliver(self, key: str, payload: bytes) -> None:
        """Called by the transport for every data and clock message."""
        self._inbox.deliver(key, payload)

    def _raw_request(self, key: str, msg: dict) -> bytes:
        try:
            return self.transport.request(key, wire.pack(msg), self._request_timeout)
        except PlayerError:
            raise
        except Exception as e:
            raise PlayerError("PlayerClient", f"request {key} failed: {e}") from None

    def _request(self, fun: str, key: str, msg: dict | None = None) -> dict:
        try:
            return wire.unpack(
                self.transport.request(key, wire.pack(msg or {}), self._request_timeout)
            )
        except PlayerError as e:
            raise PlayerError(fun, e.msg) from None

    def _command(self, key: str, msg: dict) -> None:
        payload = wire.pack(msg)
        if self.sync:
            self._pending[key] = payload  # the latest command per device wins
        else:
            self.transport.command(key, payload)

    def _register(self, proxy) -> None:
        if not any(
            d.interface == proxy.interface and d.index == proxy.index for d in self._devices
        ):
            have = ", ".join(d.addr for d in self._devices)
            raise PlayerError(
                type(proxy).__name__,
                f"robot {self.robot} has no {proxy.interface}:{proxy.index} (devices: {have})",
            )
        self._proxies.append(proxy)
        self._subscribed.append(((proxy.interface, proxy.index), proxy))
        self._wanted.append((proxy.interface, proxy.index))
        msg = self._incoming.get((proxy.interface, proxy.index))
        if msg is not None and not self._first_read:
            proxy._update(msg)

    def _await(self, timeout: float) -> None:
        """Wait up to ``timeout`` s for data (the caller holds the lock): a transport that
        queues (``pump``) is read in this thread, with the lock let go; else the delivering
        thread notifies."""
        if self._pump is None:
            self._cond.wait(timeout)
            return
        self._cond.release()
        try:
            self._pump(timeout)
        finally:
            self._cond.acquire()

    def _ready_for(self, target: int) -> bool:
        return self._inbox.ready_for(target, self._wanted)

    # -- libplayerc++ API --------------------------------------------------------------------
    def Read(self) -> None:
        """Block until every subscribed device has the next step's data, then update proxies.

        The first Read returns the state found on connecting. Once the episode has ended (goal
        or quit_time) no new step comes and Read returns at once with the final data.
        """
        if self._closed:
            raise PlayerError("PlayerClient::Read()", "client is closed")
        if self._pump is not None:
            self._pump(0.0)  # what has arrived so far (a passive client reads the newest step)
        with self._cond:
            if self._first_read:
                target = self._clock_in.get("tick", 0) if self._clock_in else 0
            else:
                target = self._clock["tick"] + 1
            ended = bool(self._clock.get("done")) and not self._first_read
        if not self._first_read:
            cmds = list(self._pending.items())
            self._pending.clear()
            if self.sync:
                self.transport.ready(self._clock["tick"], cmds)
        start = time.monotonic()
        deadline = start + self._read_timeout
        resync = start + RESYNC_AFTER
        waited = False
        with self._cond:
            while not self._ready_for(target):
                if time.monotonic() > resync:  # a lost sample must not stall the loop
                    resync = time.monotonic() + RESYNC_AFTER
                    self._cond.release()
                    try:
                        self._resync()
                    finally:
                        self._cond.acquire()
                    continue
                if ended and self._clock_in is not None and self._clock_in.get("done"):
                    break
                # the first wait of a Read is the usual short one; ask about the server after
                if waited and not self.transport.server_alive():
                    raise PlayerError(
                        "PlayerClient::Read()",
                        f"server {self.prefix} at {self.transport.endpoint} is gone",
                    )
                left = deadline - time.monotonic()
                if left <= 0:
                    raise PlayerError(
                        "PlayerClient::Read()",
                        f"no data from {self.prefix} for {self._read_timeout:g} s",
                    )
                self._await(min(left, ALIVE_CHECK_S))
                waited = True
            self._adopt()
        self._first_read = False

    def _resync(self) -> None:
        """Fetch the server's current data directly (when a published sample went missing)."""
        try:
            snap = wire.unpack(
                self._raw_request(
                    wire.sim_request_key(self.prefix, wire.SIM_SNAPSHOT),
                    {"robot": self.robot, "client": self.client_id, "sync": self.sync},
                )
            )
        except (PlayerError, wire.WireError):
            return
        for key, payload in snap.get("messages", []):
            self._deliver(key, payload)

    def _adopt(self) -> None:
        clock = self._inbox.clock
        if clock is not None:
            self._clock = clock
        incoming = self._incoming
        for dev, p in self._subscribed:
            m = incoming.get(dev)
            if m is not None:
                p._update(m)

    def Peek(self, timeout: int = 0) -> bool:
        """True if new data is waiting (waits up to ``timeout`` ms)."""
        deadline = time.monotonic() + timeout / 1000.0
        looked = False  # a queueing transport is looked at once even with no time to wait
        with self._cond:
            while True:
                c = self._clock_in
                if self._first_read or (c is not None and c.get("tick", -1) > self._clock["tick"]):
                    return True
                left = deadline - time.monotonic()
                if left <= 0 and (self._pump is None or looked):
                    return False
                self._await(max(left, 0.0))
                looked = True

    def ReadIfWaiting(self) -> None:
        if self.Peek():
            self.Read()

    def SetDataMode(self, mode: int) -> None:
        """Player's data modes: PULL (``PLAYER_DATAMODE_PULL``, the default, as libplayerc++
        sets it on connecting) is lockstep here, Read waits for the next step and holds the
        clock until then; PUSH is a passive client that reads whatever step is newest and
        never holds the clock."""
        if mode not in (PLAYER_DATAMODE_PULL, PLAYER_DATAMODE_PUSH):
            raise PlayerError(
                "PlayerClient::SetDataMode",
                f"mode must be PLAYER_DATAMODE_PULL ({PLAYER_DATAMODE_PULL}) or "
                f"PLAYER_DATAMODE_PUSH ({PLAYER_DATAMODE_PUSH}), got {mode!r}",
            )
        sync = mode == PLAYER_DATAMODE_PULL
        if sync == self.sync:
            return
        if not self.transport.passive:
            raise PlayerError(
                "PlayerClient::SetDataMode", f"{self.transport.endpoint} is lockstep only"
            )
        if not sync:
            for key, payload in self._pending.items():  # a passive client's commands go now
                self.transport.command(key, payload)
            self._pending.clear()
        self.transport.set_sync(self.robot, sync)
        self.sync = sync

    def GetDataMode(self) -> int:
        return PLAYER_DATAMODE_PULL if self.sync else PLAYER_DATAMODE_PUSH

    def SetReplaceRule(
        self, replace: bool, type: int = -1, subtype: int = -1, interf: int = -1
    ) -> None:
        """Player's replace rule. zenstage keeps only the newest data of every device, which
        is what ``SetReplaceRule(True, PLAYER_MSGTYPE_DATA)`` asks for; the rule is accepted
        for any message type (and changes nothing), and a request not to replace is refused,
        since nothing queues old data here."""
        if not replace:
            raise PlayerError(
                "PlayerClient::SetReplaceRule",
                "zenstage always keeps only the newest data of each device (replace is true)",
            )

    def SetRequestTimeout(self, seconds: float) -> None:
        self._request_timeout = float(seconds)

    def SetReadTimeout(self, seconds: float) -> None:
        """zenstage: how long Read waits for a step before raising PlayerError."""
        self._read_timeout = float(seconds)

    def GetDeviceList(self) -> list[DeviceInfo]:
        return list(self._devices)

    def RequestDeviceList(self) -> None:
        """Devices are fixed by the world file; kept for libplayerc++ compatibility."""

    def GetHostname(self) -> str:
        return self.host

    def GetPort(self) -> int:
        return self.port

    def Connected(self) -> bool:
        return not self._closed and self.transport.server_alive()

    # -- zenstage extras ---------------------------------------------------------------------
    @property
    def time(self) -> float:
        """Sim time of the data last read (s)."""
        return float(self._clock.get("time", 0.0))

    @property
    def step(self) -> int:
        return int(self._clock.get("step", 0))

    @property
    def episode(self) -> dict:
        """Episode state of the data last read: status, robot, time, collisions."""
        return dict(self._clock.get("episode", {}))

    @property
    def done(self) -> bool:
        return bool(self._clock.get("done"))

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            self.transport.close()

    def __enter__(self) -> PlayerClient:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __str__(self) -> str:
        return f"{self.host}: {self.port}"
