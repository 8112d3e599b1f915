import io
import json

import numpy as np

from vlcli.land.events import Event, Sinks, Status
from vlcli.land.json_events import JsonEvents, event_json
from vlcli.types import Frame


class Flushes(io.StringIO):
    """Remembers what had been written at each flush."""

    def __init__(self):
        super().__init__()
        self.at_flush = []

    def flush(self):
        self.at_flush.append(self.getvalue())


def test_each_event_is_one_flushed_line_and_nothing_else_is_written():
    out = Flushes()
    sink = JsonEvents(out)
    sinks = Sinks(sink)
    sinks.status(Status(0.5, "search"))
    sinks.frame(Frame(np.zeros((2, 2), np.uint8), 0.5))
    sinks.record("telemetry", 0.5, {"alt_m": 3.0})
    assert out.getvalue() == ""
    sinks.event(Event(1.0, "state", "heartbeat from system 1", state="wait", previous="connect"))
    sinks.event(Event(2.5, "warning", "target lost", data={"lost_s": 0.5}))
    sinks.close()
    lines = out.getvalue().splitlines()
    assert out.at_flush[:2] == [lines[0] + "\n", lines[0] + "\n" + lines[1] + "\n"]
    assert [json.loads(line) for line in lines] == [
        {"event": "state", "t_s": 1.0, "reason": "heartbeat from system 1", "state": "wait",
         "previous": "connect"},
        {"event": "warning", "t_s": 2.5, "reason": "target lost", "lost_s": 0.5}]


def test_the_first_state_has_a_null_previous():
    assert event_json(Event(0.0, "state", "started", state="connect")) == {
        "event": "state", "t_s": 0.0, "reason": "started", "state": "connect", "previous": None}


def test_the_summary_is_its_data():
    data = {"landed": True, "touchdown_error_m": np.float64(0.0213), "duration_s": 41.5,
            "frames": np.int64(1245), "latency_ms_median": 11.9}
    line = json.dumps(event_json(Event(60.0, "summary", "landed", data=data)))
    assert line == ('{"event": "summary", "landed": true, "touchdown_error_m": 0.0213, '
                    '"duration_s": 41.5, "frames": 1245, "latency_ms_median": 11.9}')


def test_fixed_keys_win_and_non_finite_numbers_are_null():
    got = event_json(Event(3.0, "abort", "estimate diverging", state="hold",
                           data={"event": "x", "reason": "y", "sigma_m": float("inf")}))
    assert got == {"event": "abort", "t_s": 3.0, "reason": "estimate diverging",
                   "state": "hold", "sigma_m": None}


def test_a_reader_that_goes_away_ends_the_output_not_the_flight():
    class Gone(io.StringIO):
        def write(self, text):
            raise BrokenPipeError(32, "Broken pipe")

    sink = JsonEvents(Gone())
    sink.event(Event(1.0, "info", "x"))
    sink.event(Event(2.0, "info", "y"))
    sink.close()
    assert sink.broken
