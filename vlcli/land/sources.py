"""Frames without blocking the landing loop: ``poll()`` gives the newest frame or ``None``.

On the wall clock every camera source (an iterable of Frames, as the hook says; the ``sim``
camera too, so that its renders never run on the loop's thread) is read in a thread that
keeps only the newest frame, so a slow pipeline drops frames rather than falling behind, and
``poll(timeout_s)`` returns the moment one arrives. In lockstep with the built-in simulator a
source with its own ``poll()`` is polled directly: rendering there takes no simulated time.
``arrival_host_s`` is when the frame ``poll()`` last returned reached vl (host monotonic).
"""

from __future__ import annotations

import threading
import time
from dataclasses import replace

from vlcli.types import Frame


JOIN_S = 5.0  # close(): how long the camera thread may take to end


class ThreadedSource:
    """``to_vehicle_s(t_host_s)``, when given, restamps each frame's capture time (a live
    camera's monotonic clock) onto the vehicle's clock."""

    def __init__(self, source, to_vehicle_s=None):
        self.source = source
        self.to_vehicle_s = to_vehicle_s
        self._cv = threading.Condition()
        self._latest: Frame | None = None
        self._latest_arrival_s = 0.0
        self.arrival_host_s: float | None = None
        self.error: BaseException | None = None
        self.ended = False
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="vl-camera", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        try:
            for frame in self.source:
                if self._stop.is_set():
                    break
                if self.to_vehicle_s is not None:
                    frame = replace(frame, t_capture_s=self.to_vehicle_s(frame.t_capture_s))
                with self._cv:
                    self._latest = frame
                    self._latest_arrival_s = time.monotonic()
                    self._cv.notify_all()
        except BaseException as exc:  # reported by poll(); the loop treats it as a stall
            self.error = exc
        finally:
            self.ended = True

    def poll(self, timeout_s: float = 0.0) -> Frame | None:
        with self._cv:
            if self._latest is None and timeout_s > 0:
                self._cv.wait(timeout_s)
            frame, self._latest = self._latest, None
            if frame is not None:
                self.arrival_host_s = self._latest_arrival_s
            return frame

    @property
    def wrapped(self):
        return self.source

    def close(self) -> None:
        self._stop.set()
        close = getattr(self.source, "close", None)
        if close is not None:
            close()
        # a thread still inside OpenCV (a render, a read) when the interpreter exits aborts
        # the process ("terminate called without an active exception"): let it finish
        if self._thread is not threading.current_thread():
            self._thread.join(timeout=JOIN_S)


class DirectSource:
    """A source that polls by itself."""

    def __init__(self, source):
        self.source = source
        self.error = None
        self.ended = False
        self.arrival_host_s: float | None = None

    def poll(self, timeout_s: float = 0.0) -> Frame | None:
        frame = self.source.poll()
        if frame is not None:
            self.arrival_host_s = time.monotonic()
        return frame

    @property
    def wrapped(self):
        return self.source

    def close(self) -> None:
        self.source.close()


def polling(source, to_vehicle_s=None, *, lockstep: bool = False):
    """The polling wrapper for ``source``; a source whose frames carry the vehicle's clock
    already (``stamps_vehicle_clock``) is not restamped."""
    if lockstep and hasattr(source, "poll"):
        return DirectSource(source)
    if getattr(source, "stamps_vehicle_clock", False):
        to_vehicle_s = None
    return ThreadedSource(source, to_vehicle_s)


def innermost(camera):
    """The camera source under the polling and fault wrappers (each names what it wraps as
    ``wrapped``), for what the source says of itself: ``notes``, ``why_no_frame()``."""
    while getattr(camera, "wrapped", None) is not None:
        camera = camera.wrapped
    return camera


def host_to_vehicle_clock(link):
    """Host monotonic time -> the vehicle's clock: the link's TIMESYNC fit, or until there is
    one, the newest message's two stamps (the link delay not removed)."""

    def convert(t_host_s: float) -> float:
        fitted = link.vehicle_time_s(t_host_s)
        if fitted is not None:
            return fitted
        tel = link.telemetry()
        if tel.vehicle_time_s is None or tel.last_message_t_s is None:
            return t_host_s
        return tel.vehicle_time_s + (t_host_s - tel.last_message_t_s)

    return convert
