"""``vl replay LOG --serve``: a recorded flight played back into the live view at the pace
it was flown (or ``speed`` times it), as the landing loop gave it: each frame, then what the
pipeline found in it, the events and the status snapshots. The page then keeps showing the
flight's end until the server is stopped."""

from __future__ import annotations

import heapq
import time
from collections.abc import Callable, Iterator

from vlcli.errors import InputError
from vlcli.land.log import Log
from vlcli.types import Frame

# within one instant, the order the loop gave them in (vlcli.land.runner)
ORDER = {"frame": 0, "detections": 1, "estimates": 2, "filter": 3, "event": 4, "status": 5}


def timeline(log: Log) -> Iterator[tuple[float, int, str, object]]:
    """(t_s, order, kind, item) in time order; frames as their FrameEntry (read when
    played). Events keep the order they were written in (the summary comes last whatever
    its time says)."""
    streams = []
    t = -float("inf")
    events = []
    for e in log.events():
        t = max(t, e.t_s)
        events.append((t, ORDER["event"], "event", e))
    streams.append(events)
    streams.append([(e.t_s, ORDER["frame"], "frame", e) for e in log.frame_entries()
                    if e.path is not None])
    for name in ("detections", "estimates", "filter", "status"):
        streams.append([(r.t_s, ORDER[name], name, r.value) for r in log.read(name)])
    for s in streams:
        s.sort(key=lambda x: (x[0], x[1]))
    return heapq.merge(*streams, key=lambda x: (x[0], x[1]))


def play(log: Log, view, *, speed: float = 1.0, sleep: Callable[[float], None] = time.sleep,
         clock: Callable[[], float] = time.monotonic) -> int:
    """Feeds ``log`` into ``view`` (a :class:`~vlcli.web.view.LiveView`) in real time over
    ``speed``; returns the frames played."""
    import cv2

    if not speed > 0:
        raise InputError(f"{speed!r} is not a speed above 0", field="--serve-speed")
    start_wall, start_t, frames = clock(), None, 0
    for t_s, _, kind, item in timeline(log):
        if start_t is None:
            start_t = t_s
        wait = start_wall + (t_s - start_t) / speed - clock()
        if wait > 0:
            sleep(wait)
        if kind == "frame":
            image = cv2.imread(str(item.path), cv2.IMREAD_UNCHANGED)
            if image is None:
                continue
            view.frame(Frame(image, item.t_s, item.index, truth=item.truth))
            frames += 1
        elif kind == "event":
            view.event(item)
        elif kind == "status":
            view.status(item)
        else:
            view.record(kind, t_s, item)
    view.close()
    return frames


def serve_log(path, bind: str, *, speed: float = 1.0,
              notice: Callable[[str], None] | None = None, forever: bool = True) -> int:
    """Serves the live view of the flight recorded in ``path`` at ``bind`` and plays it; then
    keeps serving its end until interrupted (``forever``). Returns the frames played. A log
    that cannot be read, a port in use or a bad host: one InputError before anything is
    served."""
    import math

    from vlcli.web.serve import live_view

    if not (math.isfinite(speed) and speed > 0):
        raise InputError(f"{speed!r} is not a speed above 0", field="--serve-speed")
    log = Log(path)
    pad = camera = None
    try:
        pad = log.pad()
        camera = log.camera()
    except InputError:
        pass  # drawn without the pad's outline or the axes
    say = notice or (lambda line: None)
    live = live_view(bind, pad, camera, notice=notice, option="--serve", on_abort=None)
    try:
        frames = play(log, live.view, speed=speed)
        say(f"web view: the flight has been played ({frames} frames); the page shows its end"
            + ("; Ctrl-C stops" if forever else ""))
        while forever:
            time.sleep(3600)
        return frames
    finally:
        live.close()
