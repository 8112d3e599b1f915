"""Where frames come from: the one resolver from a ``--source SPEC`` string to a camera source.

Camera sources are plugins (``register_camera_sources``); ``vl locate`` (video inputs),
``vl calibrate --live`` and ``vl land --source`` all open cameras through :func:`open_source`.
The spec forms (docs/plugins.md):

=========================  ==============================================
``0``, ``1``               an OpenCV device index (source ``device``)
``/dev/video0``            a V4L2 device (``v4l2``)
``rtsp://...``, ``http://``  a network stream (``url``)
``flight.mp4``             a video file, for dry runs (``video``)
``... ! ... ! appsink``    a GStreamer pipeline (``gstreamer``)
``picamera2[:N]``          a Raspberry Pi camera module (``picamera2``)
``sim``                    the simulator's camera (``sim``)
``NAME:SPEC``              any registered source by name, e.g. ``video:clip.mkv``
=========================  ==============================================

A source is iterable (each item a :class:`vlcli.types.Frame`) and has ``close()``. Live sources
stamp ``t_capture_s`` with ``time.monotonic()`` when the frame arrives; a video file gives its
own timestamps. No typer or rich here.
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from vlcli import plugins
from vlcli.errors import InputError, VlError
from vlcli.types import Frame

URL_SCHEMES = ("rtsp", "rtsps", "rtmp", "rtmps", "http", "https", "udp", "tcp", "rtp", "srt")
VIDEO_SUFFIXES = frozenset({".mp4", ".avi", ".mov", ".mkv", ".webm", ".m4v", ".mpg", ".mpeg",
                            ".wmv", ".flv", ".mjpeg", ".mjpg", ".ts", ".3gp", ".ogv"})
_NAMED = re.compile(r"^([a-z][a-z0-9_-]*):(?!//)(.*)$", re.DOTALL)

FORMS = ("an OpenCV index (0), a V4L2 device (/dev/video0), a URL (rtsp://..., http://...), a "
         "video file, a GStreamer pipeline (... ! appsink), picamera2, sim, or NAME:SPEC for "
         "a registered source")


class CameraSource:
    """Frames from somewhere. Iterate for :class:`Frame` objects; ``close()`` releases it.

    ``live`` is False for recordings (their frames carry the recording's own times);
    ``frame_count`` is the number of frames when known (video files), else None.
    """

    name = "camera"
    live = True
    frame_count: int | None = None

    def __iter__(self) -> Iterator[Frame]:
        raise NotImplementedError

    def close(self) -> None:
        """Release the device or file; safe to call twice."""

    def __enter__(self) -> CameraSource:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


@dataclass(frozen=True)
class SourceChoice:
    """Which registered source reads a spec, and the part of the spec it is given."""

    source: str  # registered name, e.g. "device"
    spec: str  # what that source's factory receives
    why: str  # the form recognised, for messages


def resolve(spec: str, registry: plugins.Registry | None = None) -> SourceChoice:
    """The source for ``spec`` (the table in this module's docstring), or an InputError."""
    registry = registry or plugins.registry()
    names = set(registry.names("camera_sources"))
    text = str(spec).strip()
    if not text:
        raise InputError(f"empty camera source: give {FORMS}")
    if text in names:
        return SourceChoice(text, "", f"the registered source {text!r}")
    named = _NAMED.match(text)
    if named and named.group(1) in names:
        return SourceChoice(named.group(1), named.group(2), f"NAME:SPEC for {named.group(1)!r}")
    if text.isdigit():
        return SourceChoice("device", text, "an OpenCV device index")
    scheme = text.split("://", 1)[0].lower() if "://" in text else None
    if scheme in URL_SCHEMES:
        return SourceChoice("url", text, f"a {scheme} URL")
    if "!" in text:
        return SourceChoice("gstreamer", text, "a GStreamer pipeline")
    if text.startswith("/dev/"):
        return SourceChoice("v4l2", text, "a V4L2 device path")
    path = Path(text)
    if path.is_file() or path.suffix.lower() in VIDEO_SUFFIXES:
        return SourceChoice("video", text, "a video file")
    if path.is_dir():
        raise InputError(f"{text!r} is a folder, not a camera source: give {FORMS}")
    raise InputError(f"{text!r} is not a camera source: no such file; give {FORMS}")


def open_source(spec: str, camera=None, *, source: str | None = None, option: str = "--source",
                registry: plugins.Registry | None = None, **options) -> CameraSource:
    """Open the camera source for ``spec``; ``source`` forces a registered source by name.

    ``camera`` (a :class:`vlcli.camera.CameraModel` or None) lets a device be asked for the
    model's image size. ``options`` go to the source's factory (e.g. ``link=`` for ``sim``).
    Any problem is an :class:`InputError` naming ``option`` and ``spec``.
    """
    registry = registry or plugins.registry()
    where = f"{option} {spec}" if option else str(spec)
    try:
        choice = (SourceChoice(source, str(spec), f"source {source!r}") if source is not None
                  else resolve(spec, registry))
        factory = registry.get("camera_sources", choice.source).factory
        return factory(choice.spec, camera, **options)
    except VlError as exc:
        if isinstance(exc, InputError) and (exc.source or exc.field):
            raise
        raise InputError(str(exc), field=where) from None
