"""What the landing loop reports, and the one interface everything that listens implements.

The loop calls a :class:`Sink` (the recorder, the live display, the ``--json`` writer, tests);
a sink never commands the vehicle and must not block the loop for long.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol

from vlcli.types import Frame


@dataclass(frozen=True)
class Event:
    """A state change or anything else worth a line: each carries its reason."""

    t_s: float  # vehicle clock, seconds since boot
    kind: str  # "state" (a transition), "info", "warning", "abort", "summary"
    reason: str  # one sentence a pilot reads
    state: str | None = None  # the state entered, for kind == "state"
    previous: str | None = None  # the state left, for kind == "state"
    data: dict[str, Any] = field(default_factory=dict)  # JSON-ready extras


@dataclass(frozen=True)
class Status:
    """A snapshot for the live display, sent a few times a second."""

    t_s: float
    state: str
    camera_hz: float | None = None
    pipeline_hz: float | None = None
    latency_ms: float | None = None  # capture to the MAVLink message that used it
    position_ned_m: tuple[float, float, float] | None = None  # target relative to the vehicle
    sigma_m: tuple[float, float, float] | None = None
    marker_ids: tuple[int, ...] = ()
    link_ok: bool = True
    mode: str | None = None
    armed: bool = False
    last_event: str | None = None


class Sink(Protocol):
    def event(self, event: Event) -> None: ...

    def status(self, status: Status) -> None: ...

    def frame(self, frame: Frame) -> None: ...

    def record(self, stream: str, t_s: float, item: Any) -> None:
        """One time-stamped item of a stream ("telemetry", "detections", "estimates", "filter",
        "commands", "truth"): a dataclass or a JSON-ready dict."""
        ...

    def close(self) -> None: ...


class NullSink:
    """A sink that keeps nothing: subclass it and override what you want to see."""

    def event(self, event: Event) -> None:
        pass

    def status(self, status: Status) -> None:
        pass

    def frame(self, frame: Frame) -> None:
        pass

    def record(self, stream: str, t_s: float, item: Any) -> None:
        pass

    def close(self) -> None:
        pass


class Sinks:
    """Several sinks as one."""

    def __init__(self, *sinks: Sink):
        self.sinks = list(sinks)

    def event(self, event: Event) -> None:
        for s in self.sinks:
            s.event(event)

    def status(self, status: Status) -> None:
        for s in self.sinks:
            s.status(status)

    def frame(self, frame: Frame) -> None:
        for s in self.sinks:
            s.frame(frame)

    def record(self, stream: str, t_s: float, item: Any) -> None:
        for s in self.sinks:
            s.record(stream, t_s, item)

    def close(self) -> None:
        for s in self.sinks:
            s.close()
