"""Built-in plugin: the camera source ``gstreamer``, a GStreamer pipeline read through OpenCV.

Only where the installed OpenCV was built with GStreamer: pip's opencv wheels are not, and then
the source says so in one line. A pipeline without an ``appsink`` gets
``! videoconvert ! video/x-raw,format=BGR ! appsink drop=true`` appended.
"""

from __future__ import annotations

import functools
import re

from vlcli.errors import InputError
from vlcli.hookspecs import hookimpl

APPSINK = "videoconvert ! video/x-raw,format=BGR ! appsink drop=true"


@functools.lru_cache(maxsize=1)
def gstreamer_available() -> bool:
    """Whether cv2 was built with GStreamer (its build information says ``GStreamer: YES``)."""
    import cv2

    return re.search(r"^\s*GStreamer:\s*YES", cv2.getBuildInformation(), re.MULTILINE) is not None


def pipeline(spec: str) -> str:
    text = str(spec).strip().rstrip("!").strip()
    return text if "appsink" in text else f"{text} ! {APPSINK}"


def open_gstreamer(spec, camera=None, **_options):
    import cv2

    from vl_plugins.opencv_camera import CaptureSource, quiet_opencv

    if not gstreamer_available():
        raise InputError("this OpenCV was built without GStreamer (pip's opencv wheels are): "
                         "install an OpenCV built with it (e.g. Debian/Ubuntu's python3-opencv) "
                         "or give a device (0, /dev/video0) or a URL")
    with quiet_opencv():
        capture = cv2.VideoCapture(pipeline(spec), cv2.CAP_GSTREAMER)
    if not capture.isOpened():
        raise InputError("the GStreamer pipeline does not start (check it with gst-launch-1.0)")
    return CaptureSource(capture, "gstreamer", live=True)


@hookimpl
def register_camera_sources(register):
    register("gstreamer", open_gstreamer)
