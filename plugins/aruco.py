"""Built-in plugin: the ``aruco`` detector (OpenCV's ArucoDetector, every ArUco and AprilTag
dictionary, nested markers included); see :mod:`vlcli.detection.aruco`."""

from __future__ import annotations

from vlcli.hookspecs import hookimpl


def _factory(pad, camera=None):
    from vlcli.detection.aruco import ArucoPadDetector

    return ArucoPadDetector(pad, camera)


@hookimpl
def register_detectors(register):
    register("aruco", _factory)
