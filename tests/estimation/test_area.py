"""``area``: seed 001's pose from a square's image area, against exact ground truth."""

from __future__ import annotations


import numpy as np
import pytest

from vlcli.camera import CameraModel
from vlcli.errors import InputError
from vlcli.estimation.attitude import attitude_of
from vlcli.geometry import look_down_pose

PINHOLE = CameraModel(1280, 720, 900.0, 900.0, 639.5, 359.5)


def test_level_camera_is_exact(pad, scenes):
    """Square-on the image of a square is a similarity: z, x, y and yaw are exact."""
    pose = look_down_pose(0.05, 0.32, 1.2, yaw_deg=35.0)
    dets = scenes.projected(pad, PINHOLE, pose)
    est = scenes.estimator("area", pad, PINHOLE).estimate(dets)
    assert np.allclose(est.t_pad_cam_m, pose.t_pad_cam_m, atol=1e-9)
    assert np.allclose(est.R_pad_cam, pose.R_pad_cam, atol=1e-9)
    assert est.notes == ("no attitude given: camera assumed level",)
    assert est.marker_ids == (1,)  # the biggest in view


def test_attitude_corrects_a_tilted_view(pad, camera, scenes):
    pose = look_down_pose(0.0, 0.38, 1.5, yaw_deg=-60.0, tilt_x_deg=10.0, tilt_y_deg=-8.0)
    dets = scenes.projected(pad, camera, pose, ids={1})
    area = scenes.estimator("area", pad, camera)
    level = area.estimate(dets)
    tilted = area.estimate(dets, attitude=attitude_of(pose.R_pad_cam))
    err_level = np.linalg.norm(level.t_pad_cam_m - pose.t_pad_cam_m)
    err_tilted = np.linalg.norm(tilted.t_pad_cam_m - pose.t_pad_cam_m)
    # seed 001's cos(theta) cos(phi) model: much better than assuming level, but only a
    # model (it holds on the optical axis; this marker is ~13 deg off it): a few % of range
    assert err_tilted < 0.2 * err_level
    assert err_tilted < 0.03 * 1.5
    assert abs(tilted.t_pad_cam_m[2] - 1.5) < 0.03 * 1.5
    assert tilted.notes == ()
    # the covariance knows a level assumption is weak
    assert np.trace(level.covariance[:3, :3]) > 10 * np.trace(tilted.covariance[:3, :3])


def test_rendered_frame_with_attitude(pad, camera, scenes):
    pose = look_down_pose(0.03, -0.05, 1.0, yaw_deg=20.0, tilt_x_deg=3.0, tilt_y_deg=-2.0)
    dets = scenes.detect(pad, scenes.rendered(pad, camera, pose))
    est = scenes.estimator("area", pad, camera).estimate(dets, attitude=attitude_of(pose.R_pad_cam))
    err = np.linalg.norm(est.t_pad_cam_m - pose.t_pad_cam_m)
    # bench/locate.py: area RMSE at 1 m, tilt up to 20 deg, is 36 mm; nearly level, less
    assert err < 0.03
    assert err**2 < 16 * np.trace(est.covariance[:3, :3])


def test_needs_a_camera(pad, scenes):
    with pytest.raises(InputError, match="needs a camera file"):
        scenes.estimator("area", pad, None)


def test_seed_001_pipeline_squares_detector_then_area(camera, scenes):
    """Seed 001 end to end: the nested-squares pad, the `squares` detector, `area`."""
    from vlcli import plugins
    from vlcli.pad.resolve import resolve_pad

    pad = resolve_pad("nested-squares")
    pose = look_down_pose(0.1, -0.06, 1.8, yaw_deg=120.0, tilt_x_deg=4.0, tilt_y_deg=-3.0)
    image = scenes.rendered(pad, camera, pose)
    detector = plugins.registry().get("detectors", "squares").factory(pad, camera)
    dets = detector.detect(image)
    assert len(dets) == 1 and len(dets[0].corners_px) > 4  # outer square first, then inner ones
    est = scenes.estimator("area", pad, camera).estimate(dets, attitude=attitude_of(pose.R_pad_cam))
    # measured 4.2 mm at this pose (noise 3, blur 1 px); seed 001 reports ~25 mm mean error
    assert np.linalg.norm(est.t_pad_cam_m - pose.t_pad_cam_m) < 0.01
    yaw_error = np.degrees(np.arctan2(est.R_pad_cam[1, 0], est.R_pad_cam[0, 0])
                           - np.arctan2(pose.R_pad_cam[1, 0], pose.R_pad_cam[0, 0]))
    assert abs((yaw_error + 180) % 360 - 180) < 1.0
