"""The built-in ``aruco`` and ``squares`` plugins register their detectors through the entry
points, and their factories make detectors that find their pads."""

from __future__ import annotations

import numpy as np

from vlcli import plugins
from vlcli.camera.file import load_camera
from vlcli.geometry import look_down_pose
from vlcli.pad.resolve import resolve_pad
from vlcli.synth.render import project, render
from vlcli.synth.target import PlanarTarget

CAMERA = load_camera("seed-002").scaled(640, 360)


def _frame(pad, pose):
    image = render(PlanarTarget.from_pad(pad), CAMERA, pose, oversample=2)
    return np.clip(np.round(image), 0, 255).astype(np.uint8)


def test_both_registered_by_their_builtin_plugins():
    registry = plugins.registry()
    for name in ("aruco", "squares"):
        item = registry.get("detectors", name)
        assert item.kind == "detector" and item.plugin.name == name


def test_factories_make_working_detectors():
    registry = plugins.registry()
    for detector, pad_name in (("aruco", "aruco-8"), ("squares", "nested-squares")):
        pad = resolve_pad(pad_name)
        pose = look_down_pose(0.02, 0.03, 1.8, 40, 5, 0)
        found = registry.get("detectors", detector).factory(pad, CAMERA).detect(_frame(pad, pose))
        assert found and all(d.kind == detector for d in found)
        for d in found:
            assert np.abs(d.corners_px - project(d.points_pad_m, CAMERA, pose)).max() < 1.0
