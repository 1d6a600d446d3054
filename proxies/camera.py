"""``CameraProxy``: an RGB image as a numpy array (libplayerc++ CameraProxy)."""

from __future__ import annotations

import numpy as np

from .clientproxy import ClientProxy


class CameraProxy(ClientProxy):
    """``GetImage()`` is a (height, width, 3) uint8 RGB array."""

    interface = "camera"

    def __init__(self, client, index: int = 0) -> None:
        self._image = np.zeros((0, 0, 3), dtype=np.uint8)
        self._frames = 0
        super().__init__(client, index)

    def _decode(self, msg: dict) -> None:
        w, h = int(msg.get("width", 0)), int(msg.get("height", 0))
        data = msg.get("image", b"")
        if isinstance(data, (bytes, bytearray)) and len(data) == w * h * 3:
            self._image = np.frombuffer(data, dtype=np.uint8).reshape(h, w, 3)

    def GetWidth(self) -> int:
        return int(self._image.shape[1])

    def GetHeight(self) -> int:
        return int(self._image.shape[0])

    def GetDepth(self) -> int:
        """Bits per pixel (24: RGB, 8 bits a channel)."""
        return 24

    def GetFormat(self) -> str:
        return "rgb8"

    def GetImageSize(self) -> int:
        return int(self._image.size)

    def GetImage(self) -> np.ndarray:
        """The current image (read-only view; copy it to keep it)."""
        return self._image

    def SaveFrame(self, prefix: str, width: int = 4) -> str:
        """Write the image to ``prefixNNNN.png`` (as libplayerc++ numbers frames)."""
        import cv2

        path = f"{prefix}{self._frames:0{width}d}.png"
        cv2.imwrite(path, cv2.cvtColor(self._image, cv2.COLOR_RGB2BGR))
        self._frames += 1
        return path
