"""``vl land --json``: one JSON object per event on stdout, one line each, flushed at once
(the shape is in docs/logs.md, "--json output").

Status snapshots, frames and recorded streams are not written: they are the log's business.
A reader that goes away (``vl land --json | head -3``) ends the output, never the flight.
"""

from __future__ import annotations

import sys
from typing import Any, TextIO

from vlcli.land.jsonable import dumps, to_json
from vlcli.land.events import Event, NullSink


def event_json(event: Event) -> dict[str, Any]:
    """The object written for ``event``.

    ``{"event": kind, "t_s": ..., "reason": ..., "state": ..., "previous": ..., **data}``;
    state and previous only when set (always for kind "state", ``previous`` null at the first
    state). The summary is ``{"event": "summary", **data}``. The fixed keys win over data keys
    of the same name."""
    data = to_json(event.data) or {}
    if event.kind == "summary":
        out: dict[str, Any] = {"event": "summary"}
    else:
        out = {"event": event.kind, "t_s": to_json(event.t_s), "reason": event.reason}
        if event.kind == "state" or event.state is not None:
            out["state"] = event.state
        if event.kind == "state" or event.previous is not None:
            out["previous"] = event.previous
    out.update((k, v) for k, v in data.items() if k not in out)
    return out

class JsonEvents(NullSink):
    """A :class:`~vlcli.land.events.Sink` writing :func:`event_json` lines to ``stream``."""

    def __init__(self, stream: TextIO | None = None):
        self.stream = stream if stream is not None else sys.stdout
        self.broken = False

    def event(self, event: Event) -> None:
        if self.broken:
            return
        try:
            self.stream.write(dumps(event_json(event)) + "\n")
            self.stream.flush()
        except (BrokenPipeError, OSError, ValueError):  # reader gone, or stream closed
            self.broken = True

    def close(self) -> None:
        if not self.broken:
            try:
                self.stream.flush()
            except (OSError, ValueError):
                self.broken = True
