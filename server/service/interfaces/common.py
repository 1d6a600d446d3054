"""What several interface handlers share: Player's geometry reply, refusals."""

from __future__ import annotations

from ....proxies import wire
from ...sim.models.model import Model


def pose_size(m: Model) -> dict:
    """Player's geometry of a device: its pose on its parent (pose3d) and size (bbox3d)."""
    p = m.pose
    return {
        "pose": [p[0], p[1], p[2], 0.0, 0.0, p[3]],
        "size": [m.size[1], m.size[0], m.size[2]],
    }


def no_commands(name: str, key: str) -> wire.WireError:
    return wire.WireError(f"key {key!r}: {name} takes no commands")


def unknown_request(name: str, what: str) -> wire.WireError:
    return wire.WireError(f"{what}: unknown request for {name}")
