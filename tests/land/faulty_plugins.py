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
