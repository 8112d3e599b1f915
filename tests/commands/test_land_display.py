import io

from rich.console import Console

from vlcli.commands.land_display import (LandDisplay, event_line, event_text, output_sink,
                                         status_panel)
from vlcli.land.events import Event, Status
from vlcli.land.json_events import JsonEvents

FLYING = Status(12.34, "descend", camera_hz=30.0, pipeline_hz=29.6, latency_ms=14.2,
                position_ned_m=(0.012, -0.034, 2.5), sigma_m=(0.004, 0.005, 0.011),
                marker_ids=(1, 2, 7), link_ok=True, mode="LAND", armed=True,
                last_event="approach -> descend: locked for 1 s")
SEQUENCE = [
    Event(0.0, "state", "heartbeat from system 1", state="connect"),
    Status(1.0, "search", camera_hz=30.0, pipeline_hz=None, mode="GUIDED", armed=True),
    Event(5.0, "state", "pad seen in 10 frames", state="approach", previous="search"),
    FLYING,
    Event(13.0, "warning", "target lost for 0.4 s"),
    Status(13.5, "descend", link_ok=False, mode="LAND", armed=True),
    Event(40.0, "summary", "landed", data={"event": "summary", "landed": True,
                                           "touchdown_error_m": 0.0213, "frames": 1180,
                                           "latency_ms_median": 11.9}),
]


def text_of(renderable, width=100):
    console = Console(width=width, record=True, file=io.StringIO(), color_system=None)
    console.print(renderable)
    return console.export_text()


def play(display):
    for item in SEQUENCE:
        (display.event if isinstance(item, Event) else display.status)(item)
    display.close()


def test_the_panel_shows_what_the_pilot_needs():
    text = text_of(status_panel(FLYING))
    for expected in ("descend", "LAND", "armed", "yes", "link", "ok", "30.0 Hz", "29.6 Hz",
                     "14.2 ms", "N +0.012 E -0.034 D +2.500 m", "0.004 0.005 0.011 m",
                     "3: 1, 2, 7", "approach -> descend: locked for 1 s", "12.3 s"):
        assert expected in text, expected


def test_the_panel_shows_a_lost_link_unknowns_and_the_last_event():
    lost = Status(13.5, "hold", link_ok=False, mode=None, armed=False)
    text = text_of(status_panel(lost, Event(13.0, "abort", "link lost for 2 s")))
    assert "LOST" in text and "none" in text  # no markers
    assert "abort: link lost for 2 s" in text
    assert "latency   -" in text and "target   -" in text
    assert "connecting" in text_of(status_panel(None))


def test_the_panel_shows_the_recording():
    class Rec:
        path, frames_written, frames_dropped = "runs/2026-12-15T19-04-05Z", 1200, 3

    assert "runs/2026-12-15T19-04-05Z  1200 frames, 3 dropped" in text_of(
        status_panel(FLYING, recorder=Rec()))


def test_not_a_terminal_one_plain_line_per_event():
    out = io.StringIO()
    display = LandDisplay(Console(file=out, width=200))
    assert not display.is_live
    play(display)
    assert out.getvalue().splitlines() == [
        "     0.00 s  start -> connect: heartbeat from system 1",
        "     5.00 s  search -> approach: pad seen in 10 frames",
        "    13.00 s  warning: target lost for 0.4 s",
        "    40.00 s  summary: landed yes, touchdown error 0.0213 m, frames 1180, latency median "
        "11.9 ms"]


def test_on_a_terminal_live_panel_with_events_above_it():
    console = Console(file=io.StringIO(), width=100, record=True, force_terminal=True,
                      color_system=None)
    display = LandDisplay(console, refresh_per_second=50)
    assert display.is_live
    play(display)
    text = console.export_text()
    for event in SEQUENCE:
        if isinstance(event, Event):
            assert event_line(event) in text
    final = text[text.rindex("vl land"):]  # the panel left on screen at the end
    assert "LOST" in final and "summary: landed yes" in final and "13.5 s" in final


def test_output_sink_picks_json_or_display():
    assert isinstance(output_sink(True), JsonEvents)
    assert isinstance(output_sink(False, Console(file=io.StringIO())), LandDisplay)


def test_a_summary_with_the_latency_budget_reads_as_words():
    text = event_text(Event(0.0, "summary", "landed", data={
        "landed": True, "latency_budget_ms": {"camera": 60.0, "link_one_way": 0.5},
        "outcome": "disarmed after landing"}))
    assert text == ("summary: landed yes, latency budget (camera 60, link one way 0.5) ms, "
                    "outcome disarmed after landing")


def test_a_missing_figure_reads_as_a_dash_without_its_unit():
    # a run stopped by a signal has no latency budget: "latency budget -", not "- ms"
    text = event_text(Event(0.0, "summary", "stopped", data={
        "latency_budget_ms": None, "touchdown_error_m": 0.02}))
    assert text == "summary: latency budget -, touchdown error 0.02 m"
