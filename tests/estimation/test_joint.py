"""``joint`` against exact ground truth: synthetic corners and rendered frames."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vlcli.camera import FISHEYE, CameraModel
from vlcli.errors import InputError
from vlcli.estimation import noise
from vlcli.geometry import look_down_pose

HOVER = look_down_pose(0.03, -0.05, 1.0, yaw_deg=20.0, tilt_x_deg=3.0, tilt_y_deg=-2.0)
HIGH = look_down_pose(0.2, 0.1, 3.0, yaw_deg=120.0, tilt_x_deg=12.0, tilt_y_deg=6.0)


def _rotation_error_deg(R1, R2) -> float:
    return math.degrees(math.acos(max(-1.0, min(1.0, (np.trace(R1.T @ R2) - 1) / 2))))


@pytest.mark.parametrize("camera_kind", ["seed-002", "fisheye"])
def test_exact_corners_give_the_exact_pose(pad, camera, scenes, camera_kind):
    cam = camera if camera_kind == "seed-002" else CameraModel(
        1280, 720, 500.0, 500.0, 640.0, 360.0, (0.05, -0.01, 0.002, -0.0005), FISHEYE)
    dets = scenes.projected(pad, cam, HOVER)
    assert len(dets) >= 4
    est = scenes.estimator("joint", pad, cam).estimate(dets)
    assert np.linalg.norm(est.t_pad_cam_m - HOVER.t_pad_cam_m) < 1e-7
    assert _rotation_error_deg(est.R_pad_cam, HOVER.R_pad_cam) < 1e-5
    assert est.reprojection_px < 1e-5
    assert est.marker_ids == tuple(d.marker_id for d in dets)
    assert est.estimator == "joint" and est.notes == ()


def test_covariance_follows_the_noise_model(pad, camera, scenes):
    """Corners noised exactly as the noise model says (the detector's size prior per corner;
    the camera model's default error and the pad's default tolerance at the marker's depth,
    most of it an offset the marker's corners share): the reported covariance matches the
    scatter (mean normalised squared error ~ 1)."""
    joint = scenes.estimator("joint", pad, camera)
    model = noise.NoiseModel(camera, pad)
    nees, traces, sq = [], [], []
    for seed in range(200):
        dets = scenes.projected(pad, camera, HIGH)
        rng = np.random.default_rng(seed)
        noisy = []
        for d in dets:
            a = model.allowance(d)
            offset = rng.normal(0, math.sqrt(a.shared_px2), 2)
            corners = d.corners_px + offset + rng.normal(0, math.sqrt(a.independent_px2), (4, 2))
            noisy.append(type(d)(d.marker_id, corners, d.points_pad_m, d.size_m, d.kind,
                                 d.dictionary))
        est = joint.estimate(noisy)
        err = est.t_pad_cam_m - HIGH.t_pad_cam_m
        nees.append(err @ np.linalg.solve(est.covariance[:3, :3], err) / 3)
        traces.append(np.trace(est.covariance[:3, :3]))
        sq.append(err @ err)
    # 200 draws of a 3-dof chi-square / 3: mean 1, standard error ~0.06
    assert 0.8 < np.mean(nees) < 1.25
    assert 0.75 < np.mean(sq) / np.mean(traces) < 1.3


def test_hovering_at_1m_on_a_rendered_frame(pad, camera, scenes):
    image = scenes.rendered(pad, camera, HOVER)
    dets = scenes.detect(pad, image)
    assert {d.marker_id for d in dets} >= {246, 164, 2, 3, 4, 6, 7}
    est = scenes.estimator("joint", pad, camera).estimate(dets)
    err = np.linalg.norm(est.t_pad_cam_m - HOVER.t_pad_cam_m)
    # bench/locate.py: joint RMSE hovering at 1 m (noise 3, blur 1 px) is 0.35 mm
    assert err < 1.5e-3
    assert _rotation_error_deg(est.R_pad_cam, HOVER.R_pad_cam) < 0.1
    assert est.reprojection_px < 0.5
    # the error is within what the covariance says (4 sigma in 3-D)
    assert err**2 < 16 * np.trace(est.covariance[:3, :3])


def test_3m_tilted_on_a_rendered_frame(pad, camera, scenes):
    image = scenes.rendered(pad, camera, HIGH)
    dets = scenes.detect(pad, image)
    assert len(dets) >= 4
    est = scenes.estimator("joint", pad, camera).estimate(dets)
    err = np.linalg.norm(est.t_pad_cam_m - HIGH.t_pad_cam_m)
    # bench/locate.py: joint RMSE at 3 m, tilt up to 20 deg, is 17 mm
    assert err < 0.03
    assert err**2 < 16 * np.trace(est.covariance[:3, :3])


def test_no_detections_no_pose_and_a_camera_is_required(pad, camera, scenes):
    assert scenes.estimator("joint", pad, camera).estimate([]) is None
    with pytest.raises(InputError, match="needs a camera file"):
        scenes.estimator("joint", pad, None)
