"""Player's interfaces on the server side, Player's ``p_X.cc``: one handler module each.

A handler module offers:

- ``NAME``: the interface name on the wire (``ranger``);
- ``applies(model) -> bool``: whether a model of a kind that lists this interface serves it
  (a position model serves ``diffwheels`` only with zenstage's wheel properties);
- ``data(server, device) -> dict``: the device's data message of this step (the header is added);
- ``command(server, device, msg, what)``: apply a command (takes effect at the next step);
- ``request(server, device, req, msg, what) -> dict``: answer a request.

``command`` and ``request`` raise ``wire.WireError`` (one line naming ``what``) for anything
they do not take. The client's side of each interface is one proxy in ``proxies/``.
"""

from __future__ import annotations

from types import ModuleType

from . import blobfinder, bumper, camera, diffwheels, position2d, ranger

#: interface name -> its handler module
INTERFACES: dict[str, ModuleType] = {
    m.NAME: m for m in (position2d, diffwheels, ranger, blobfinder, camera, bumper)
}
