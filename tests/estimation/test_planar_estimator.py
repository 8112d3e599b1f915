"""``planar`` (seed 000 on a pad's corners), calibrated and uncalibrated, on rendered frames."""

from __future__ import annotations

import numpy as np
import pytest

from vlcli.camera import CameraModel
from vlcli.errors import InputError
from vlcli.geometry import look_down_pose

PINHOLE = CameraModel(1280, 720, 900.0, 900.0, 639.5, 359.5)


def _aimed(pose_kwargs):
    """A look-down pose moved so that its optical axis meets the pad centre."""
    from vlcli.geometry import CameraPose

    pose = look_down_pose(**pose_kwargs)
    axis = pose.R_pad_cam[:, 2]
    hit = pose.t_pad_cam_m[:2] - pose.t_pad_cam_m[2] / axis[2] * axis[:2]
    return CameraPose(pose.R_pad_cam, pose.t_pad_cam_m - np.append(hit, 0.0))


OBLIQUE = _aimed(dict(height_m=1.5, yaw_deg=10.0, tilt_x_deg=30.0))


def test_planar_estimator_calibrated_on_a_rendered_frame(pad, camera, scenes):
    pose = look_down_pose(0.03, -0.05, 1.0, yaw_deg=20.0, tilt_x_deg=3.0, tilt_y_deg=-2.0)
    dets = scenes.detect(pad, scenes.rendered(pad, camera, pose))
    est = scenes.estimator("planar", pad, camera).estimate(dets)
    err = np.linalg.norm(est.t_pad_cam_m - pose.t_pad_cam_m)
    # bench/locate.py: planar RMSE at 1 m is ~3 mm (tilt up to 20 deg); hovering, less
    assert err < 3e-3
    assert err**2 < 16 * np.trace(est.covariance[:3, :3])
    assert est.notes == () and est.estimator == "planar"


def test_planar_estimator_uncalibrated_estimates_the_focal_length(pad, scenes):
    dets = scenes.detect(pad, scenes.rendered(pad, PINHOLE, OBLIQUE))
    assert len(dets) >= 5
    planar = scenes.estimator("planar", pad, None)
    with pytest.raises(InputError, match="needs the image size"):
        planar.estimate(dets)
    est = planar.estimate(dets, image_size_px=(1280, 720))
    (note,) = est.notes
    assert note.startswith("uncalibrated: focal length estimated from the homography")
    focal = float(note.split("f = ")[1].split(" px")[0])
    # bench/locate.py (uncalibrated, central principal point, 1-2 m, tilt 20-40 deg): focal
    # length 0.9-1.1 % RMS, position 10-24 mm RMS; here within about three times that
    assert focal == pytest.approx(900.0, rel=0.03)
    err = np.linalg.norm(est.t_pad_cam_m - OBLIQUE.t_pad_cam_m)
    assert err < 0.05
    assert err**2 < 16 * np.trace(est.covariance[:3, :3])
