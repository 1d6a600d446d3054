"""zenstage's client library: libplayerc++'s API in Python, over Zenoh or in-process.

``from zenstage.proxies import PlayerClient, RangerProxy`` as before; each name is loaded from
its module on first use, so the wire contract (``wire.py``, ``transport.py``, ``zconfig.py``)
imports without the client library: the server imports those and nothing else of this folder.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING

from .constants import *  # noqa: F403  (libplayerc++'s PLAYER_* constants)
from .constants import __all__ as _constants

if TYPE_CHECKING:
    from .blobfinder import Blob, BlobfinderProxy
    from .bumper import BumperDefine, BumperProxy
    from .camera import CameraProxy
    from .client import DeviceInfo, PlayerClient
    from .diffwheels import DiffWheelsProxy
    from .position2d import BBox3d, Pose3d, Position2dProxy
    from .ranger import RangerProxy
    from .simulation import SimulationProxy
    from .transport import PlayerError, Transport

#: Each name of the library and the module that defines it.
_HOMES = {
    "Blob": "blobfinder",
    "BlobfinderProxy": "blobfinder",
    "BumperDefine": "bumper",
    "BumperProxy": "bumper",
    "CameraProxy": "camera",
    "DeviceInfo": "client",
    "PlayerClient": "client",
    "DiffWheelsProxy": "diffwheels",
    "BBox3d": "position2d",
    "Pose3d": "position2d",
    "Position2dProxy": "position2d",
    "RangerProxy": "ranger",
    "SimulationProxy": "simulation",
    "PlayerError": "transport",
    "Transport": "transport",
}

__all__ = [
    *_constants,
    "BBox3d",
    "Blob",
    "BlobfinderProxy",
    "BumperDefine",
    "BumperProxy",
    "CameraProxy",
    "DeviceInfo",
    "DiffWheelsProxy",
    "PlayerClient",
    "PlayerError",
    "Pose3d",
    "Position2dProxy",
    "RangerProxy",
    "SimulationProxy",
    "Transport",
]


def __getattr__(name: str):
    """Load ``name`` from its module the first time it is asked for (PEP 562)."""
    home = _HOMES.get(name)
    if home is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(import_module(f".{home}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_HOMES})
