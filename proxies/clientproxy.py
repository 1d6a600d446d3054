"""``ClientProxy``: what every proxy shares (libplayerc++'s clientproxy.h)."""

from __future__ import annotations

from typing import Any

from . import wire
from .client import PlayerClient
from .transport import PlayerError


class ClientProxy:
    """Subscribes one device of the client's robot; ``Read()`` refreshes it."""

    interface = ""

    def __init__(self, client: PlayerClient, index: int = 0) -> None:
        self.client = client
        self.index = int(index)
        self._msg: dict[str, Any] = {}
        self._fresh = False
        self._time = 0.0
        self._last_time = 0.0
        client._register(self)

    # -- plumbing ---------------------------------------------------------------------------
    def _key(self, leaf: str) -> str:
        return wire.device_key(
            self.client.prefix, self.client.robot, self.interface, self.index, leaf
        )

    def _req_key(self, req: str) -> str:
        return wire.request_key(
            self.client.prefix, self.client.robot, self.interface, self.index, req
        )

    def _update(self, msg: dict[str, Any]) -> None:
        self._last_time = self._time
        self._time = float(msg.get("time", 0.0))
        self._msg = msg
        self._fresh = True
        self._decode(msg)

    def _decode(self, msg: dict[str, Any]) -> None:
        """Turn a data message into the proxy's fields (per interface)."""

    def _send(self, msg: dict) -> None:
        key = self.__dict__.get("_cmd_key")
        if key is None:
            key = self._cmd_key = self._key("cmd")
        self.client._command(key, msg)

    def _request(self, fun: str, req: str, msg: dict | None = None) -> dict:
        return self.client._request(fun, self._req_key(req), msg)

    @staticmethod
    def _check(fun: str, i: int, n: int) -> int:
        if not 0 <= i < n:
            raise PlayerError(fun, "index out of bounds")
        return i

    # -- libplayerc++ ------------------------------------------------------------------------
    def IsValid(self) -> bool:
        return bool(self._msg)

    def IsFresh(self) -> bool:
        return self._fresh

    def NotFresh(self) -> None:
        self._fresh = False

    def GetDriverName(self) -> str:
        return "zenstage"

    def GetDataTime(self) -> float:
        return self._time

    def GetElapsedTime(self) -> float:
        return self._time - self._last_time

    def GetPlayerClient(self) -> PlayerClient:
        return self.client

    def GetIndex(self) -> int:
        return self.index

    def GetInterfaceStr(self) -> str:
        return self.interface
