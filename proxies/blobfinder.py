"""``BlobfinderProxy``: colour blobs (libplayerc++ BlobfinderProxy, Player's blob fields)."""

from __future__ import annotations

from dataclasses import dataclass

from . import wire
from .clientproxy import ClientProxy


@dataclass(frozen=True)
class Blob:
    """Player's player_blobfinder_blob_t: pixels, colour 0x00RRGGBB, range in metres."""

    id: int
    color: int
    area: int
    x: int
    y: int
    left: int
    right: int
    top: int
    bottom: int
    range: float


class BlobfinderProxy(ClientProxy):
    """Unlike Stage's plugin, width and height are reported even when no blob is seen."""

    interface = "blobfinder"

    def __init__(self, client, index: int = 0) -> None:
        self._blobs: list[Blob] = []
        self._width = 0
        self._height = 0
        super().__init__(client, index)

    def _decode(self, msg: dict) -> None:
        self._width = int(msg.get("width", 0))
        self._height = int(msg.get("height", 0))
        self._blobs = [Blob(*b) for b in msg.get("blobs", []) if len(b) == len(wire.BLOB_FIELDS)]

    def GetCount(self) -> int:
        return len(self._blobs)

    def GetBlob(self, index: int) -> Blob:
        """Blob ``index``; out of range raises PlayerError (libplayerc++ does not check)."""
        return self._blobs[self._check("BlobfinderProxy::GetBlob", index, len(self._blobs))]

    def __getitem__(self, index: int) -> Blob:
        return self.GetBlob(index)

    def __len__(self) -> int:
        return len(self._blobs)

    def GetWidth(self) -> int:
        return self._width

    def GetHeight(self) -> int:
        return self._height
