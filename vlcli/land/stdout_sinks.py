"""Plain sinks for the terminal: one JSON object per event (``--json``) or one line per event.
(The recorder and the rich live display are sinks of their own.)"""

from __future__ import annotations

import dataclasses
import json
import math
import sys

import numpy as np


def _jsonable(value):
    if isinstance(value, float):
        return round(value, 6) if math.isfinite(value) else None
    if isinstance(value, (np.floating, np.integer)):
        return _jsonable(value.item())
    if isinstance(value, np.ndarray):
        return [_jsonable(v) for v in value.tolist()]
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if dataclasses.is_dataclass(value):
        return _jsonable(dataclasses.asdict(value))
    return value


class _Quiet:
    def status(self, status) -> None:
        pass

    def frame(self, frame) -> None:
        pass

    def record(self, stream, t_s, item) -> None:
        pass

    def close(self) -> None:
        pass


class JsonLinesSink(_Quiet):
    """One JSON object per event; a summary event is written as its data alone."""

    def __init__(self, stream=None):
        self.stream = stream or sys.stdout

    def event(self, event) -> None:
        if event.kind == "summary":
            out = _jsonable(event.data)
        else:
            out = {"event": event.kind, "t_s": _jsonable(event.t_s), "reason": event.reason}
            if event.state is not None:
                out["state"] = event.state
                out["previous"] = event.previous
            if event.data:
                out["data"] = _jsonable(event.data)
        self.stream.write(json.dumps(out) + "\n")
        self.stream.flush()


class TextSink(_Quiet):
    def __init__(self, stream=None):
        self.stream = stream or sys.stderr

    def event(self, event) -> None:
        if event.kind == "summary":
            d = event.data
            err = d.get("touchdown_error_m")
            where = "" if err is None else f", {err * 100:.1f} cm from the pad centre"
            lat = d.get("latency_ms_median")
            self.stream.write(f"vl land: {'landed' if d.get('landed') else 'NOT landed'}{where}"
                              f" in {d.get('duration_s', 0):.1f} s, {d.get('frames')} frames"
                              + (f", latency {lat:.0f} ms" if lat is not None else "") + "\n")
            return
        label = event.state if event.kind == "state" else event.kind
        self.stream.write(f"[{event.t_s:7.2f} s] {label}: {event.reason}\n")
        self.stream.flush()
