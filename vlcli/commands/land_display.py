"""What `vl land` shows while it flies: a live panel (rich) on a terminal, one plain line per
event otherwise, or ``--json`` lines (:mod:`vlcli.land.json_events`). Each is a
:class:`~vlcli.land.events.Sink`; the flight core never imports rich.
"""

from __future__ import annotations

import math
from typing import Any, Iterable

from rich.console import Console, Group
from rich.live import Live
from rich.panel import Panel
from rich.table import Table
from rich.text import Text

from vlcli.land.events import Event, Sink, Status
from vlcli.types import Frame

KIND_STYLE = {"state": "bold cyan", "info": "", "warning": "yellow", "abort": "bold red",
              "summary": "bold green"}


def output_sink(as_json: bool, console: Console | None = None, recorder=None) -> Sink:
    """The sink for the terminal: ``--json`` lines, or the live display."""
    if as_json:
        from vlcli.land.json_events import JsonEvents

        return JsonEvents()
    return LandDisplay(console, recorder=recorder)


def _num(value: float | None, fmt: str, unit: str = "") -> str:
    if value is None or not math.isfinite(value):
        return "-"
    return f"{value:{fmt}}{unit}"


UNITS = ("m", "s", "ms", "hz", "mps", "deg", "rad", "px", "percent")


def _data_text(data: dict[str, Any]) -> str:
    """``{"touchdown_error_m": 0.021, "landed": True}`` -> "touchdown error 0.021 m, landed yes"."""
    parts = []
    for key, value in data.items():
        if key == "event":
            continue
        words = key.split("_")
        unit = next((w for w in words if w in UNITS), None)
        name = " ".join(w for w in words if w != unit) if unit else " ".join(words)
        if isinstance(value, bool):
            value = "yes" if value else "no"
        elif isinstance(value, float):
            value = _num(value, ".4g")
        elif value is None:
            value = "-"
        elif isinstance(value, dict):  # e.g. latency_budget_ms: stage -> ms
            value = "(" + ", ".join(f"{k.replace('_', ' ')} {_num(v, '.4g')}"
                                    for k, v in value.items()) + ")"
        shown_unit = unit if unit and value != "-" else None  # "latency budget -", not "- ms"
        parts.append(f"{name} {value}" + (f" {'Hz' if shown_unit == 'hz' else shown_unit}"
                                          if shown_unit else ""))
    return ", ".join(parts)


def event_text(event: Event) -> str:
    """An event as a pilot reads it, without its time."""
    if event.kind == "summary":
        return "summary: " + (_data_text(event.data) or event.reason)
    if event.kind == "state":
        return f"{event.previous or 'start'} -> {event.state}: {event.reason}"
    return f"{event.kind}: {event.reason}"


def event_line(event: Event) -> str:
    """The plain line for ``event``: its vehicle time, then :func:`event_text`."""
    return f"{_num(event.t_s, '9.2f', ' s')}  {event_text(event)}"


def status_panel(status: Status | None, last_event: Event | None = None,
                 recorder=None) -> Panel:
    """The live panel for the latest status (and the last event, when the status names none)."""
    grid = Table.grid(padding=(0, 2))
    grid.add_column(min_width=7, no_wrap=True)
    for _ in range(3):
        grid.add_column(no_wrap=True)  # rich clips short cells of grids with empty ones otherwise
    if status is None:
        grid.add_row("state", "connecting", "", "")
    else:
        link = Text("ok", style="green") if status.link_ok else Text("LOST", style="bold red")
        grid.add_row("state", Text(status.state, style="bold cyan"), "time",
                     _num(status.t_s, ".1f", " s"))
        grid.add_row("mode", status.mode or "-", "armed", "yes" if status.armed else "no")
        grid.add_row("link", link, "latency", _num(status.latency_ms, ".1f", " ms"))
        grid.add_row("camera", _num(status.camera_hz, ".1f", " Hz"), "pipeline",
                     _num(status.pipeline_hz, ".1f", " Hz"))
        grid.add_row("target", _vector(status.position_ned_m, "NED"), "sigma",
                     _vector(status.sigma_m, ""))
        ids = status.marker_ids
        grid.add_row("markers", f"{len(ids)}: " + ", ".join(map(str, ids)) if ids else "none",
                     "", "")
    last = (status.last_event if status is not None and status.last_event else None) or \
        (event_text(last_event) if last_event is not None else "-")
    footer = Table.grid(padding=(0, 2))
    footer.add_column(min_width=7)
    footer.add_column()
    footer.add_row("last", last)
    if recorder is not None:
        dropped = f", {recorder.frames_dropped} dropped" if recorder.frames_dropped else ""
        footer.add_row("log", f"{recorder.path}  {recorder.frames_written} frames{dropped}")
    return Panel(Group(grid, footer), title="vl land", expand=False)

def _vector(values: Iterable[float] | None, axes: str) -> str:
    if values is None:
        return "-"
    values = list(values)
    if axes:
        return " ".join(f"{a} {_num(v, '+.3f')}" for a, v in zip(axes, values)) + " m"
    return " ".join(_num(v, ".3f") for v in values) + " m"


class LandDisplay:
    """The live display: a panel refreshed ``refresh_per_second`` times a second with events
    scrolling above it when ``console`` is a terminal; one plain line per event otherwise
    (``live`` forces either). The loop's calls only store the latest status: drawing happens
    on rich's refresh thread, off the flight loop."""

    def __init__(self, console: Console | None = None, *, live: bool | None = None,
                 refresh_per_second: float = 4.0, recorder=None):
        if console is None:
            from vlcli.commands.console import console as text_console

            console = text_console()  # the one console helper: names print as text
        self.console = console
        self.is_live = self.console.is_terminal if live is None else live
        self.refresh_per_second = refresh_per_second
        self.recorder = recorder
        self.last_status: Status | None = None
        self.last_event: Event | None = None
        self._live: Live | None = None
        self._closed = False

    def __rich__(self) -> Panel:
        return status_panel(self.last_status, self.last_event, self.recorder)

    def _start(self) -> None:
        if self.is_live and self._live is None and not self._closed:
            self._live = Live(self, console=self.console, auto_refresh=True,
                              refresh_per_second=self.refresh_per_second, transient=False)
            self._live.start()

    def event(self, event: Event) -> None:
        self.last_event = event
        if self.is_live:
            self._start()
            self.console.print(Text(event_line(event), style=KIND_STYLE.get(event.kind, "")))
        else:
            self.console.print(event_line(event), markup=False, highlight=False,
                               soft_wrap=True)

    def status(self, status: Status) -> None:
        self.last_status = status
        self._start()

    def frame(self, frame: Frame) -> None:
        pass

    def record(self, stream: str, t_s: float, item: Any) -> None:
        pass

    def close(self) -> None:
        self._closed = True
        if self._live is not None:
            self._live.stop()  # draws the final panel once more, then leaves it on screen
            self._live = None

