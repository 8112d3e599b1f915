"""The built-in ``estimators`` plugin registers the five estimators through the entry point."""

from __future__ import annotations

import numpy as np
import pytest

from vlcli import plugins
from vlcli.camera.file import load_camera
from vlcli.errors import InputError
from vlcli.geometry import look_down_pose
from vlcli.pad.resolve import resolve_pad
from vlcli.synth.render import project
from vlcli.types import Detection, PoseEstimate

NAMES = ["area", "ippe", "joint", "lmve", "planar"]


def test_all_five_are_registered_by_the_builtin_plugin():
    registry = plugins.registry()
    assert set(NAMES) <= set(registry.names("estimators"))
    for name in NAMES:
        item = registry.get("estimators", name)
        assert item.kind == "estimator" and item.plugin.name == "estimators"


@pytest.mark.parametrize("name", NAMES)
def test_each_factory_makes_an_estimator_that_finds_the_camera(name):
    pad, camera = resolve_pad("aruco-8"), load_camera("seed-002")
    pose = look_down_pose(0.0, 0.38, 1.2, yaw_deg=15.0)
    m = pad.marker(1)
    dets = [Detection(m.id, project(m.corners_pad_m(), camera, pose), m.corners_pad_m(),
                      m.size_m, "aruco", m.dictionary)]
    est = plugins.registry().get("estimators", name).factory(pad, camera).estimate(dets)
    assert isinstance(est, PoseEstimate) and est.estimator == name
    assert est.covariance.shape == (6, 6) and np.all(np.linalg.eigvalsh(est.covariance) >= -1e-15)
    assert np.linalg.norm(est.t_pad_cam_m - pose.t_pad_cam_m) < 1e-3
    assert est.marker_ids == (1,)


@pytest.mark.parametrize("name", ["area", "ippe", "joint", "lmve"])
def test_calibrated_estimators_refuse_to_run_without_a_camera(name):
    factory = plugins.registry().get("estimators", name).factory
    with pytest.raises(InputError, match="--camera"):
        factory(resolve_pad("aruco-8"), None)
