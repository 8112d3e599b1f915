"""Test plugins that fail (or signal) on a given frame, for the stop tests: ``faulty`` is the
aruco detector until call ``FAULT["at"]``, then does ``FAULT["how"]``: ``raise``, ``none``
(returns None), ``wrong`` (returns a string), ``SIGINT`` or ``SIGTERM`` (sends it to this
process and goes on detecting). ``empty-pad`` is a pad plugin whose factory returns None."""

import os
import signal

from vlcli import plugins
from vlcli.hookspecs import hookimpl

FAULT = {"at": 10**9, "how": "raise"}


class Faulty:
    def __init__(self, pad, camera):
        self.inner = plugins.registry().get("detectors", "aruco").factory(pad, camera)
        self.calls = 0

    def detect(self, image):
        self.calls += 1
        if self.calls == FAULT["at"]:
            how = FAULT["how"]
            if how == "raise":
                raise RuntimeError(f"boom at frame {self.calls}")
            if how == "none":
                return None
            if how == "wrong":
                return "markers"
            os.kill(os.getpid(), getattr(signal, how))
        return self.inner.detect(image)


@hookimpl
def register_detectors(register):
    register("faulty", Faulty)


@hookimpl
def register_pads(register):
    register("empty-pad", lambda: None)


def install(monkeypatch, at: int, how: str) -> None:
    """Every vl run in this test sees these plugins beside the installed ones."""
    import sys

    module = sys.modules[__name__]
    original = plugins.get_plugin_manager

    def with_faulty(entry_points=None):
        pm = original(entry_points)
        pm.add(module, name="faulty-tests")
        return pm

    monkeypatch.setattr(plugins, "get_plugin_manager", with_faulty)
    monkeypatch.setitem(FAULT, "at", at)
    monkeypatch.setitem(FAULT, "how", how)


SMALL = ["--set", "camera.width_px=640", "--set", "camera.height_px=360", "--seed", "2",
         "--pad-north-m", "0.8", "--pad-east-m", "0.5"]
# the same seed lands the same way every time: with precland the search is frames 1-5, the
# approach 5-47, the descent 47-145, the final metre 145-208 (the test checks the phase)
PHASE_FRAME = {"search": 3, "descend": 100, "final": 170}


def land_cli(tmp_path, monkeypatch, at: int, how: str, *args):
    """``vl land --sim`` at half resolution with the ``faulty`` detector failing at call
    ``at``; returns (CliRunner result, the run's Log)."""
    from typer.testing import CliRunner

    from vlcli.cli import app
    from vlcli.land.log import Log

    install(monkeypatch, at, how)
    log_dir = tmp_path / "run"
    result = CliRunner().invoke(app, ["land", "--sim", "--detector", "faulty", "--log-dir",
                                      str(log_dir), *SMALL, *args])
    return result, Log(log_dir)


def stop_events(log):
    """The abort event that ended the run, and every event after it."""
    events = log.events()
    first = next(i for i, e in enumerate(events) if e.kind == "abort" and "cause" in e.data)
    return events[first], events[first + 1:]
