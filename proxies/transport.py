"""What a PlayerClient needs from the wire (``Transport``), and libplayerc++'s ``PlayerError``.

Two transports implement :class:`Transport`: ``proxies/zenoh_transport.py`` (the default) and
``server/service/inprocess.py`` (a World in the same process). Both import this module and
``proxies/wire.py`` only, so neither depends on the client, and the client on neither.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol, runtime_checkable


class PlayerError(Exception):
    """libplayerc++'s PlayerError: the function that failed and why."""

    def __init__(self, fun: str = "", msg: str = "", code: int = -1) -> None:
        self.fun, self.msg, self.code = fun, msg, code
        super().__init__(f"{fun}: {msg}" if fun else msg)

    def GetErrorStr(self) -> str:
        return self.msg

    def GetErrorFun(self) -> str:
        return self.fun

    def GetErrorCode(self) -> int:
        return self.code


@runtime_checkable
class Transport(Protocol):
    """What a PlayerClient needs from the wire; see ZenohTransport and InProcessTransport.

    Every transport implements every method (a no-op where it means nothing);
    ``tests/test_seams.py`` checks both against this.
    """

    prefix: str  # the server's key prefix (its world's name unless given)
    endpoint: str  # where the server is, for messages
    #: True: what arrives waits in a queue until :meth:`pump` delivers it, in the reading
    #: thread (Zenoh's bundles); False: ``deliver`` is called as data comes (in-process: within
    #: :meth:`ready`), so ``pump`` has nothing to do and a reader waits to be notified
    queues: bool
    #: False: every client is lockstep, and ``set_sync(robot, False)`` refuses (in-process)
    passive: bool

    def open(self, client_id: str, deliver: Callable[[str, bytes], None]) -> None:
        """Reach the server; ``deliver(key, payload)`` takes every message that comes."""
        ...

    def subscribe(self, robot: str, sync: bool) -> None:
        """Take ``robot``'s data from now on, as a lockstep (``sync``) or a passive client."""
        ...

    def set_sync(self, robot: str, sync: bool) -> None:
        """Become a lockstep (``sync``) or a passive client (Player's data modes)."""
        ...

    def request(self, key: str, payload: bytes, timeout: float) -> bytes:
        """A request's answer (raises PlayerError)."""
        ...

    def command(self, key: str, payload: bytes) -> None:
        """Send a command now (a passive client's; a lockstep one's go with :meth:`ready`)."""
        ...

    def ready(self, tick: int, cmds: list[tuple[str, bytes]]) -> None:
        """This client is done with step ``tick``; ``cmds`` are its commands for the next."""
        ...

    def pump(self, timeout: float) -> None:
        """Deliver what is queued, first waiting up to about ``timeout`` s for something."""
        ...

    def server_alive(self) -> bool:
        """Whether the server is still there."""
        ...

    def close(self) -> None: ...
