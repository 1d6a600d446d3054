"""How ``zenstage serve`` is asked to run (:class:`ServeOptions`), its Zenoh settings, and the
one-line error of a server that cannot start."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from ...proxies import wire, zconfig

if TYPE_CHECKING:
    from .ros2.node import Ros2Options


class ServiceError(Exception):
    """A server that cannot start (bad endpoint, port in use): a one-line message."""


@dataclass
class ServeOptions:
    listen: str | None = None  # None: the config file's, else tcp/127.0.0.1:7447
    name: str | None = None
    sync: bool = True
    speedup: float = 1.0
    zenoh_config: str | None = None
    #: free-running: keep serving after quit_time (Stage quits there). A lockstep server always
    #: stays: the next lockstep client to arrive starts a fresh episode.
    stay: bool = False
    #: also connect to these Zenoh endpoints (another router, e.g. ROS 2's rmw_zenohd)
    connect: list[str] | None = None
    #: also serve every robot as ROS 2 topics (rmw_zenoh's formats; ``ros2/node.py``)
    ros2: Ros2Options | None = None


def server_settings(opts: ServeOptions) -> dict:
    """The server's merged Zenoh settings (``proxies/zconfig.py``); a bad one: ServiceError."""
    try:
        s = zconfig.settings(
            "router",
            listen=[opts.listen] if opts.listen else None,
            connect=opts.connect or None,
            file=opts.zenoh_config,
            default_listen=[wire.endpoint()],
        )
    except zconfig.ConfigError as e:
        raise ServiceError(str(e)) from None
    scouting = s.setdefault("scouting", {})
    nothing_to_find = not scouting.get("multicast", {}).get("enabled", True)
    if nothing_to_find and not s.get("connect", {}).get("endpoints"):
        # Zenoh's open() waits scouting/delay (500 ms) for peers it could find; a server that
        # only listens has none to find (clients come to it): ready that much sooner
        scouting.setdefault("delay", 0)
    return s
