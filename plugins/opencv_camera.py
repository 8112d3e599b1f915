"""Built-in plugin: camera sources read through OpenCV's VideoCapture (docs/plugins.md).

- ``device``: an OpenCV device index (``0``);
- ``v4l2``: a V4L2 device path (``/dev/video0``);
- ``url``: a network stream (``rtsp://...``, ``http://...``), through FFmpeg;
- ``video``: a video file, for dry runs; its frames carry the video's own timestamps.

``factory(spec, camera=None, **options)``. With a camera model that has an image size, a device
is asked for that size (it may give another; the caller checks frames against the model).
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Iterator
from pathlib import Path

from vlcli.camera.sources import CameraSource
from vlcli.errors import InputError
from vlcli.hookspecs import hookimpl
from vlcli.types import Frame

OPEN_TIMEOUT_MS = 5000  # a network stream that does not answer in this long is refused


@contextlib.contextmanager
def quiet_opencv():
    """OpenCV logs its backends' failures to stderr; vl says what went wrong in one line."""
    import cv2

    level = cv2.utils.logging.getLogLevel()
    cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_SILENT)
    try:
        yield
    finally:
        cv2.utils.logging.setLogLevel(level)


class CaptureSource(CameraSource):
    """Frames from a ``cv2.VideoCapture``: BGR images, monotonic times for live sources, the
    recording's own times for files."""

    def __init__(self, capture, name: str, *, live: bool) -> None:
        import cv2

        self._capture = capture
        self.name = name
        self.live = live
        count = int(capture.get(cv2.CAP_PROP_FRAME_COUNT)) if not live else 0
        self.frame_count = count if count > 0 else None

    def __iter__(self) -> Iterator[Frame]:
        import cv2

        index = 0
        while self._capture is not None:
            ok, image = self._capture.read()
            arrived_s = time.monotonic()
            if not ok or image is None:
                return
            t_s = arrived_s if self.live else self._capture.get(cv2.CAP_PROP_POS_MSEC) / 1000.0
            yield Frame(image, t_s, index)
            index += 1

    def close(self) -> None:
        if self._capture is not None:
            self._capture.release()
            self._capture = None


def _ask_size(capture, camera) -> None:
    import cv2

    size = getattr(camera, "size", None) if camera is not None else None
    if size and all(size):
        capture.set(cv2.CAP_PROP_FRAME_WIDTH, size[0])
        capture.set(cv2.CAP_PROP_FRAME_HEIGHT, size[1])


def open_device(spec, camera=None, **_options) -> CaptureSource:
    import cv2

    text = str(spec).strip()
    if not text.isdigit():
        raise InputError(f"{text!r} is not an OpenCV device index (0, 1, ...)")
    with quiet_opencv():
        capture = cv2.VideoCapture(int(text))
    if not capture.isOpened():
        raise InputError("no camera opens at this OpenCV index (none attached, busy, or no "
                         "permission)")
    _ask_size(capture, camera)
    return CaptureSource(capture, f"camera {text}", live=True)


def open_v4l2(spec, camera=None, **_options) -> CaptureSource:
    import cv2

    path = Path(str(spec).strip())
    if not path.exists():
        raise InputError("no such device")
    with quiet_opencv():
        capture = cv2.VideoCapture(str(path), cv2.CAP_V4L2)
    if not capture.isOpened():
        raise InputError("does not open as a V4L2 camera (busy, no permission, or not a "
                         "capture device)")
    _ask_size(capture, camera)
    return CaptureSource(capture, str(path), live=True)


def open_url(spec, camera=None, **_options) -> CaptureSource:
    import cv2

    url = str(spec).strip()
    with quiet_opencv():
        capture = cv2.VideoCapture(url, cv2.CAP_FFMPEG,
                                   [cv2.CAP_PROP_OPEN_TIMEOUT_MSEC, OPEN_TIMEOUT_MS,
                                    cv2.CAP_PROP_READ_TIMEOUT_MSEC, OPEN_TIMEOUT_MS])
    if not capture.isOpened():
        raise InputError(f"the stream does not open (unreachable within "
                         f"{OPEN_TIMEOUT_MS / 1000:g} s, or a format FFmpeg cannot read)")
    return CaptureSource(capture, url, live=True)


def open_video(spec, camera=None, **_options) -> CaptureSource:
    import cv2

    path = Path(str(spec))
    if not path.exists():
        raise InputError("no such file")
    if path.is_dir():
        raise InputError("is a folder, not a video file")
    with quiet_opencv():
        capture = cv2.VideoCapture(str(path))
    if not capture.isOpened():
        raise InputError("does not open as a video (corrupt or unsupported format)")
    return CaptureSource(capture, str(path), live=False)


@hookimpl
def register_camera_sources(register):
    register("device", open_device)
    register("v4l2", open_v4l2)
    register("url", open_url)
    register("video", open_video)
