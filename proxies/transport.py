"""What a PlayerClient needs from the wire (``Transport``), and libplayerc++'s ``PlayerError``.

Two transports implement :class:`Transport`: ``proxies/zenoh_transport.py`` (the default) and
``server/service/inprocess.py`` (a World in the same process). Both import this module and
``proxies/wire.py`` only, so neither depends on the client, and the client on neither.
"""

from __future__ import annotations

from typing import Protocol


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


class Transport(Protocol):
    """What a PlayerClient needs from the wire; see ZenohTransport and InProcessTransport."""

    prefix: str
    endpoint: str

    def open(self, client_id: str, deliver) -> None: ...
    def subscribe(self, robot: str, sync: bool) -> None: ...
    def request(self, key: str, payload: bytes, timeout: float) -> bytes: ...
    def command(self, key: str, payload: bytes) -> None: ...
    def ready(self, tick: int, cmds: list[tuple[str, bytes]]) -> None: ...
    def server_alive(self) -> bool: ...
    def close(self) -> None: ...
