"""Pixel Jacobians against finite differences; the Cramer-Rao bound against Monte Carlo."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from vlcli.camera import FISHEYE, CameraModel
from vlcli.estimation.jacobian import cramer_rao_position, pixel_jacobian
from vlcli.geometry import CameraPose, look_down_pose

WIDE = CameraModel(1280, 720, 700.0, 705.0, 650.0, 350.0, (0.12, -0.25, 0.002, -0.001, 0.08))
FISH = CameraModel(1280, 720, 500.0, 500.0, 640.0, 360.0, (0.05, -0.01, 0.002, -0.0005), FISHEYE)


@pytest.mark.parametrize("camera", [WIDE, FISH], ids=["pinhole", "fisheye"])
def test_pixel_jacobian_matches_finite_differences(camera):
    rng = np.random.default_rng(3)
    pose = look_down_pose(0.1, -0.2, 1.3, yaw_deg=25.0, tilt_x_deg=12.0, tilt_y_deg=-7.0)
    points = np.column_stack([rng.uniform(-0.6, 0.6, (12, 2)), np.zeros(12)])
    px, J = pixel_jacobian(camera, pose, points)
    assert np.allclose(px, camera.project(pose.pad_to_cam(points)), atol=1e-9)
    h = 1e-6
    numeric = np.zeros_like(J)
    for k in range(6):
        d = np.zeros(6)
        d[k] = h
        moved = []
        for sign in (1, -1):
            R = cv2.Rodrigues(sign * d[3:].reshape(3, 1))[0] @ pose.R_pad_cam
            p = CameraPose(R, pose.t_pad_cam_m + sign * d[:3])
            moved.append(camera.project(p.pad_to_cam(points)).ravel())
        numeric[:, k] = (moved[0] - moved[1]) / (2 * h)
    assert np.allclose(J, numeric, rtol=1e-5, atol=1e-3)
    # near the identity rotation too (the inverse left Jacobian's small-angle branch)
    level = CameraPose(np.eye(3), np.array([0.0, 0.0, -1.5]))
    _, J0 = pixel_jacobian(camera, level, points)
    assert np.all(np.isfinite(J0))


def test_joint_reaches_the_cramer_rao_bound(pad, camera, scenes):
    """Monte Carlo with known i.i.d. corner noise: joint's position scatter is the bound's."""
    pose = look_down_pose(0.05, 0.1, 1.8, yaw_deg=40.0, tilt_x_deg=8.0, tilt_y_deg=-5.0)
    joint = scenes.estimator("joint", pad, camera)
    sigma = 0.3
    errors = []
    for seed in range(300):
        dets = scenes.projected(pad, camera, pose, sigma, seed)
        errors.append(joint.estimate(dets).t_pad_cam_m - pose.t_pad_cam_m)
    errors = np.array(errors)
    points = np.concatenate([d.points_pad_m for d in dets])
    bound = cramer_rao_position(camera, pose, points, sigma)
    # 300 draws: the trace of a sample covariance is within ~10 % of its mean (3 sigma ~ 15 %)
    ratio = np.mean(np.sum(errors**2, axis=1)) / np.trace(bound)
    assert 0.85 < ratio < 1.15
    assert np.all(np.abs(errors.mean(axis=0)) < 3 * np.sqrt(np.diag(bound) / len(errors)) + 1e-5)
