"""What the web view shows, kept by a :class:`~vlcli.land.events.Sink` beside the landing loop.

The loop's calls only store references and small numbers under a lock (no copy of an image,
no encoding, no I/O): the web server's thread takes a :meth:`LiveView.snapshot` for ``/state``
and :meth:`LiveView.shown` for the stream, and draws and encodes there. Nothing here raises
into the loop: a failing call is counted (``errors``) and the flight goes on.
"""

from __future__ import annotations

import functools
import math
import threading
import time
from collections import deque
from dataclasses import dataclass
from typing import Any

from vlcli.land.events import Event, Status
from vlcli.land.jsonable import to_json
from vlcli.types import Frame

PATH_STEP_S = 0.1  # one path point at most this often (vehicle clock)
PATH_POINTS = 6000  # the path kept (10 minutes at PATH_STEP_S)
PATH_SHOWN = 1500  # at most this many of them in /state (evenly thinned, the newest kept)
HISTORY = 200  # state changes kept
EVENTS = 30  # last events kept
RATE_FRAMES = 15  # the camera rate over this many frames


@dataclass(frozen=True)
class Shown:
    """A frame and what the pipeline found in it: what the stream draws."""

    seq: int
    frame: Frame
    detections: tuple = ()
    pose: Any = None
    state: Any = None  # the filter's TargetState
    machine_state: str = ""
    mode: str | None = None


def _guarded(method):
    """A sink call that never raises into the flight loop."""

    @functools.wraps(method)
    def call(self, *args):
        try:
            method(self, *args)
        except Exception:  # noqa: BLE001 - the view must never affect the flight
            self.errors += 1

    return call


class LiveView:
    """The :class:`~vlcli.land.events.Sink` the web server reads (thread-safe)."""

    def __init__(self, pad=None, camera=None, *, clock=time.monotonic):
        self.pad = pad
        self.camera = camera
        self._pad = pad_json(pad)
        self.errors = 0
        self._clock = clock
        self._lock = threading.Lock()
        self._status: Status | None = None
        self._events: deque = deque(maxlen=EVENTS)
        self._history: deque = deque(maxlen=HISTORY)
        self._path: deque = deque(maxlen=PATH_POINTS)
        self._touchdown: dict | None = None
        self._summary: dict | None = None
        self._frame: Frame | None = None  # the newest frame, until its filter state comes
        self._frame_wall_s = 0.0
        self._found: dict[str, Any] = {}
        self._shown: Shown | None = None
        self._seq = 0
        self._frames = 0
        self._captures: deque = deque(maxlen=RATE_FRAMES)
        self._ended = False
        self.notes: deque = deque(maxlen=EVENTS)  # the server's own (clients, refusals)

    # --- Sink (the loop's thread) ---------------------------------------------------------

    @_guarded
    def event(self, event: Event) -> None:
        with self._lock:
            self._events.append(event)
            if event.kind in ("state", "abort") and event.state:
                self._history.append(event)
                if event.state == "landed" and self._touchdown is None and self._path:
                    t, north, east, _ = self._path[-1]
                    self._touchdown = {"t_s": event.t_s, "north_m": north, "east_m": east}
            if event.kind == "summary":
                self._summary = event.data

    @_guarded
    def status(self, status: Status) -> None:
        with self._lock:
            self._status = status

    @_guarded
    def frame(self, frame: Frame) -> None:
        with self._lock:
            self._frame = frame
            self._frame_wall_s = self._clock()
            self._frames += 1
            self._captures.append(frame.t_capture_s)
            self._found = {}

    @_guarded
    def record(self, stream: str, t_s: float, item: Any) -> None:
        if stream not in ("detections", "estimates", "filter"):
            return
        with self._lock:
            frame = self._frame
            if frame is None or t_s != frame.t_capture_s:
                return
            self._found[stream] = item
            if stream != "filter":
                return
            self._seq += 1
            status = self._status
            state = self._history[-1].state if self._history else ""
            self._shown = Shown(self._seq, frame, tuple(self._found.get("detections", ())),
                                self._found.get("estimates"), item, state,
                                status.mode if status else None)
            self._frame = None
            if item.valid and (not self._path or t_s - self._path[-1][0] >= PATH_STEP_S):
                p = item.position_ned_m  # the pad from the vehicle: the vehicle is at -p
                point = (float(t_s), -float(p[0]), -float(p[1]), -float(p[2]))
                if all(map(math.isfinite, point)):
                    self._path.append(point)

    def close(self) -> None:
        with self._lock:
            self._ended = True

    # --- the server's thread --------------------------------------------------------------

    def shown(self, bare_after_s: float = 0.5) -> Shown | None:
        """The newest frame with what was found in it; a frame whose pipeline result never
        came (``bare_after_s``) is shown bare."""
        with self._lock:
            if self._frame is not None and self._clock() - self._frame_wall_s > bare_after_s:
                self._seq += 1
                self._shown = Shown(self._seq, self._frame)
                self._frame = None
            return self._shown

    def snapshot(self) -> dict:
        """Everything ``/state`` says, JSON-ready."""
        with self._lock:
            status = self._status
            captures = list(self._captures)
            out = {
                "state": status.state if status else "connecting",
                "t_s": status.t_s if status else None,
                "mode": status.mode if status else None,
                "armed": status.armed if status else False,
                "link_ok": status.link_ok if status else None,
                "latency_ms": status.latency_ms if status else None,
                "pipeline_hz": status.pipeline_hz if status else None,
                "camera_hz": _rate(captures),
                "position_ned_m": status.position_ned_m if status else None,
                "sigma_m": status.sigma_m if status else None,
                "marker_ids": list(status.marker_ids) if status else [],
                "last_event": status.last_event if status else None,
                "history": [_event_json(e) for e in self._history],
                "events": [_event_json(e) for e in self._events],
                "touchdown": self._touchdown,
                "summary": self._summary,
                "frames": self._frames,
                "ended": self._ended,
                "view_errors": self.errors,
                "notes": list(self.notes),
                "pad": self._pad,
            }
            if self._history:  # the newest transition (the status comes a few times a second)
                out["state"] = self._history[-1].state
            path = list(self._path)
        out = to_json(out)
        step = max(1, len(path) // PATH_SHOWN)  # plain floats already: no to_json
        out["path"] = [list(p) for p in path[::step]] + ([list(path[-1])] if path and
                                                           (len(path) - 1) % step else [])
        return out

    @property
    def t_s(self) -> float:
        """The vehicle time of the newest status (0 before the first)."""
        status = self._status
        return 0.0 if status is None else float(status.t_s)

    def note(self, text: str) -> None:
        with self._lock:
            self.notes.append(text)


def _rate(captures: list[float]) -> float | None:
    if len(captures) < 2 or captures[-1] <= captures[0]:
        return None
    return (len(captures) - 1) / (captures[-1] - captures[0])


def _event_json(e: Event) -> dict:
    out = {"t_s": e.t_s, "kind": e.kind, "reason": e.reason}
    if e.state:
        out.update(state=e.state, previous=e.previous)
    return out


def pad_json(pad) -> dict | None:
    """The pad for the plot: its name and the radius that holds it (the plot is north-up and
    the pad's yaw is the filter's business, so a circle)."""
    if pad is None:
        return None
    try:
        w, h = (float(v) for v in pad.size_m)
        radius = 0.5 * math.hypot(w, h) if w > 0 and h > 0 else 0.5
        return {"name": str(pad.name), "radius_m": radius}
    except Exception:  # noqa: BLE001 - a pad the plot cannot size: drawn as a point
        return {"name": str(getattr(pad, "name", "pad")), "radius_m": 0.0}
