"""zenstage's client library: libplayerc++'s API in Python, over Zenoh or in-process."""

from .blobfinder import Blob, BlobfinderProxy
from .bumper import BumperDefine, BumperProxy
from .camera import CameraProxy
from .client import DeviceInfo, PlayerClient
from .constants import *  # noqa: F403  (libplayerc++'s PLAYER_* constants)
from .constants import __all__ as _constants
from .diffwheels import DiffWheelsProxy
from .position2d import BBox3d, Pose3d, Position2dProxy
from .ranger import RangerProxy
from .simulation import SimulationProxy
from .transport import PlayerError, Transport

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
