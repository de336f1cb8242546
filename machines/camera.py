"""Cameras for the live deployment check (`egg deploy watch`).

A :class:`Camera` is anything with ``read() -> BGR uint8 image or None`` (None: no frame, e.g.
the stream ended) and ``close()``. Two implementations: :class:`OpenCVCamera` over
``cv2.VideoCapture`` (a device index, a file or a stream URL) and :class:`ReplayCamera`, which
replays images from a folder, a list of paths or a list of arrays (tests, and re-running a
site visit without the camera).
"""

from __future__ import annotations

from pathlib import Path
from typing import Protocol, runtime_checkable

import numpy as np

from egg.errors import EggFileError, EggValueError

IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png", ".tif", ".tiff", ".bmp")


@runtime_checkable
class Camera(Protocol):
    def read(self) -> np.ndarray | None: ...

    def close(self) -> None: ...


class OpenCVCamera:
    """A camera through ``cv2.VideoCapture``; ``source`` is a device index or a URL/file."""

    def __init__(self, source: int | str = 0, width: int | None = None, height: int | None = None):
        import cv2

        self._cap = cv2.VideoCapture(source)
        if not self._cap.isOpened():
            raise EggFileError(f"cannot open camera {source!r}; check the index (0, 1, ...) or the URL, "
                               "and that no other program uses it")
        if width:
            self._cap.set(cv2.CAP_PROP_FRAME_WIDTH, width)
        if height:
            self._cap.set(cv2.CAP_PROP_FRAME_HEIGHT, height)

    def read(self) -> np.ndarray | None:
        ok, frame = self._cap.read()
        return frame if ok else None

    def close(self) -> None:
        self._cap.release()


class ReplayCamera:
    """Replays frames: ``source`` is a folder, a list of image paths or a list of arrays."""

    def __init__(self, source, loop: bool = False):
        if isinstance(source, (str, Path)):
            folder = Path(source)
            if not folder.is_dir():
                raise EggFileError(f"{folder}: not a folder of images")
            source = sorted(p for p in folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
        self._frames = list(source)
        if not self._frames:
            raise EggValueError("the replay camera has no frames; give a folder with JPEG/PNG images")
        self._next = 0
        self.loop = loop

    def read(self) -> np.ndarray | None:
        """The next frame; unreadable image files are skipped; None at the end."""
        import cv2

        for _ in range(len(self._frames) + 1):
            if self._next >= len(self._frames):
                if not self.loop:
                    return None
                self._next = 0
            item = self._frames[self._next]
            self._next += 1
            frame = item if isinstance(item, np.ndarray) else cv2.imread(str(item), cv2.IMREAD_COLOR)
            if frame is not None:
                return frame
        return None

    def close(self) -> None:
        self._next = len(self._frames)
