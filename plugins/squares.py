"""Built-in plugin: the ``squares`` detector (seed 001's nested-squares pattern); see
:mod:`vlcli.detection.squares`."""

from __future__ import annotations

from vlcli.hookspecs import hookimpl


def _factory(pad, camera=None):
    from vlcli.detection.squares import SquaresPadDetector

    return SquaresPadDetector(pad, camera)


@hookimpl
def register_detectors(register):
    register("squares", _factory)
