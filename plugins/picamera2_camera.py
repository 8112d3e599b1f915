"""Built-in plugin: the camera source ``picamera2``, a Raspberry Pi camera module.

``picamera2`` or ``picamera2:N`` (the N-th camera). Needs the picamera2 library (Raspberry Pi
OS: ``sudo apt install python3-picamera2``); without it the source says so in one line. Frames
are BGR (picamera2's ``RGB888`` is blue-green-red in memory, as OpenCV wants), at the camera
model's size when one is given, else 1280x720, stamped with ``time.monotonic()``.
"""

from __future__ import annotations

import time
from collections.abc import Iterator

from vlcli.camera.sources import CameraSource
from vlcli.errors import InputError
from vlcli.hookspecs import hookimpl
from vlcli.types import Frame

DEFAULT_SIZE_PX = (1280, 720)


class Picamera2Source(CameraSource):
    live = True

    def __init__(self, picam, index: int) -> None:
        self._picam = picam
        self.name = f"picamera2:{index}"

    def __iter__(self) -> Iterator[Frame]:
        index = 0
        while self._picam is not None:
            image = self._picam.capture_array("main")
            arrived_s = time.monotonic()
            if image is None:
                return
            yield Frame(image[:, :, :3], arrived_s, index)
            index += 1

    def close(self) -> None:
        if self._picam is not None:
            picam, self._picam = self._picam, None
            try:
                picam.stop()
            finally:
                picam.close()


def open_picamera2(spec, camera=None, **_options) -> Picamera2Source:
    text = str(spec).strip() or "0"
    if not text.isdigit():
        raise InputError(f"{text!r} is not a camera number (picamera2:0, picamera2:1, ...)")
    try:
        from picamera2 import Picamera2
    except ImportError:
        raise InputError("the picamera2 library is not installed (Raspberry Pi OS: sudo apt "
                         "install python3-picamera2)") from None
    size = getattr(camera, "size", None) if camera is not None else None
    size = tuple(size) if size and all(size) else DEFAULT_SIZE_PX
    try:
        picam = Picamera2(int(text))
    except Exception as exc:  # picamera2 raises IndexError/RuntimeError for a missing camera
        raise InputError(f"no Raspberry Pi camera {text} ({type(exc).__name__}: {exc})") from None
    try:
        picam.configure(picam.create_video_configuration(main={"size": size,
                                                               "format": "RGB888"}))
        picam.start()
    except Exception as exc:
        picam.close()
        raise InputError(f"the Raspberry Pi camera {text} does not start ({exc})") from None
    return Picamera2Source(picam, int(text))


@hookimpl
def register_camera_sources(register):
    register("picamera2", open_picamera2)
