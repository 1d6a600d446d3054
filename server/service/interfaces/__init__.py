"""Player's interfaces on the server side, Player's ``p_X.cc``: one handler module each.

A handler module is an :class:`InterfaceHandler` (a module satisfies a protocol with its
module-level names): ``command`` and ``request`` raise ``wire.WireError`` (one line naming
``what``) for anything they do not take. The client's side of each interface is one proxy in
``proxies/``. ``tests/test_seams.py`` checks every handler here against the protocol.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

from ...sim.models.model import Model
from . import blobfinder, bumper, camera, diffwheels, position2d, ranger

#: What a handler is handed: ``devices.py``'s ``DeviceServer`` and one of its ``Device`` s,
#: named loosely here since devices.py imports this table (no import runs back to it).
DeviceServer = Any
Device = Any


@runtime_checkable
class InterfaceHandler(Protocol):
    """What the device server asks of one Player interface."""

    NAME: str  # the interface name on the wire (``ranger``)

    def applies(self, model: Model) -> bool:
        """Whether a model of a kind that lists this interface serves it (a position model
        serves ``diffwheels`` only with zenstage's wheel properties)."""
        ...

    def data(self, server: DeviceServer, d: Device) -> dict:
        """The device's data message of this step (the header is added)."""
        ...

    def command(self, server: DeviceServer, d: Device, msg: dict, key: str) -> None:
        """Apply a command (it takes effect at the next step)."""
        ...

    def request(self, server: DeviceServer, d: Device, req: str, msg: dict, what: str) -> dict:
        """Answer request ``req``."""
        ...


#: interface name -> its handler module
INTERFACES: dict[str, InterfaceHandler] = {
    m.NAME: m for m in (position2d, diffwheels, ranger, blobfinder, camera, bumper)
}
