"""The mirror's picture of a real robot: an opencv camera, stream or video file, cropped and resized.

A robot's own cameras look out of its head and never see the robot, so on a
real Pepper the picture that plays the mirror comes from a camera in front of
it. :class:`CameraSource` reads one frame per observation from anything
``cv2.VideoCapture`` opens: a device index ("0"), a stream URL
("rtsp://...", "http://.../video") or a video file (played in a loop).
:func:`to_observation` turns a picture into the env's ``image``: the centre
square (or a given crop box), resized to the observation size, channels first.
"""
from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from mirrorlab.core.errors import MirrorlabError


def to_observation(rgb: np.ndarray, size: int, crop: tuple[int, int, int, int] | None = None) -> np.ndarray:
    """uint8 (3, size, size) from an RGB picture (H, W, 3): the crop box, else the centre square, resized.

    ``crop`` is (x, y, width, height) in pixels of ``rgb``. Shrinking uses
    pixel-area averaging (``cv2.INTER_AREA``), which does not alias.
    """
    h, w = rgb.shape[:2]
    if crop is not None:
        x, y, cw, ch = (int(v) for v in crop)
        if cw <= 0 or ch <= 0 or x < 0 or y < 0 or x + cw > w or y + ch > h:
            raise MirrorlabError(f"crop box {tuple(crop)} (x, y, width, height) does not fit the camera's {w}x{h} "
                                 f"picture: choose one inside it")
    else:
        side = min(h, w)
        x, y, cw, ch = (w - side) // 2, (h - side) // 2, side, side
    box = rgb[y:y + ch, x:x + cw]
    interp = cv2.INTER_AREA if min(cw, ch) >= size else cv2.INTER_LINEAR
    small = cv2.resize(np.ascontiguousarray(box), (size, size), interpolation=interp)
    return np.ascontiguousarray(small.transpose(2, 0, 1))


class CameraSource:
    """Pictures from ``cv2.VideoCapture(source)``: a device index, a stream URL or a video file.

    ``source`` "0" or 0 is the first camera device; a path that exists is a
    video file, rewound when it ends; anything else is passed to opencv as a
    URL. ``crop``: (x, y, width, height) of the robot in the picture, pixels.
    """

    def __init__(self, source, crop: tuple[int, int, int, int] | None = None):
        self.source = source
        self.crop = crop
        src = int(source) if isinstance(source, int) or str(source).isdigit() else str(source)
        self.is_file = isinstance(src, str) and Path(src).is_file()
        if isinstance(src, str) and not self.is_file and "://" not in src:
            raise MirrorlabError(f"camera {source!r}: no such video file; give a device index (0), a stream URL "
                                 f"(rtsp://..., http://...) or a video file that exists")
        self.capture = cv2.VideoCapture(src)
        if not self.capture.isOpened():
            raise MirrorlabError(f"camera {source!r} did not open: check the device index, the stream URL or the "
                                 f"video file's format")
        if not self.is_file:
            # a live camera queues frames: keep one, so a picture is the latest, not one from seconds ago
            self.capture.set(cv2.CAP_PROP_BUFFERSIZE, 1)

    def read_rgb(self) -> np.ndarray:
        """The next picture, RGB (H, W, 3) uint8."""
        ok, frame = self.capture.read()
        if not ok and self.is_file:  # the file ended: play it again
            self.capture.set(cv2.CAP_PROP_POS_FRAMES, 0)
            ok, frame = self.capture.read()
        if not ok or frame is None:
            raise MirrorlabError(f"camera {self.source!r} gave no picture: check that it is connected and streaming")
        return cv2.cvtColor(frame, cv2.COLOR_BGR2RGB)

    def picture(self, size: int) -> np.ndarray:
        """The next picture as an observation: uint8 (3, size, size)."""
        return to_observation(self.read_rgb(), size, self.crop)

    def close(self) -> None:
        self.capture.release()
