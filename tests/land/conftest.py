import math

import pytest

from vlcli.land.events import Sinks
from vlcli.sim.scenario import load_scenario


class ListSink:
    """Keeps every event; ignores the rest."""

    def __init__(self):
        self.events = []

    def event(self, event):
        self.events.append(event)

    def status(self, status):
        pass

    def frame(self, frame):
        pass

    def record(self, stream, t_s, item):
        pass

    def close(self):
        pass

    def states(self):
        return [e.state for e in self.events if e.kind in ("state", "abort") and e.state]


@pytest.fixture
def fly():
    """fly(overrides, sink=None, **land_sim kwargs) -> (summary, events sink)."""
    from vlcli.land.sim_run import land_sim

    def run(overrides=None, sink=None, **kwargs):
        sink = sink if sink is not None else ListSink()
        kwargs.setdefault("speedup", math.inf)
        # half seed 002's resolution keeps CI fast; the 1280x720 landing is test_sim_landing's
        world = {"camera.width_px": 640, "camera.height_px": 360, **(overrides or {})}
        summary = land_sim(load_scenario(None, world), Sinks(sink), **kwargs)
        return summary, sink

    return run
