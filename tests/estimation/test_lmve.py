"""``lmve``: seed 002's inverse-variance fusion (eq. 13-17) against exact ground truth."""

from __future__ import annotations

import numpy as np

from vlcli.estimation.ippe import marker_fits
from vlcli.estimation.lmve import mean_rotation, weights
from vlcli.geometry import look_down_pose, rot_x, rot_z

HOVER = look_down_pose(0.03, -0.05, 1.0, yaw_deg=20.0, tilt_x_deg=3.0, tilt_y_deg=-2.0)


def test_eq_16_weights_and_eq_17_minimum():
    var = np.array([1.0, 4.0, 4.0])
    w = weights(var)
    assert np.allclose(w, [2 / 3, 1 / 6, 1 / 6])
    # the weighted mean of independent estimates has eq. 17's variance 1 / sum(1 / var)
    assert np.isclose(np.sum(w**2 * var), 1 / np.sum(1 / var))


def test_mean_rotation_is_a_rotation_between_its_inputs():
    R1, R2 = rot_z(0.2) @ rot_x(0.1), rot_z(0.4) @ rot_x(0.1)
    M = mean_rotation([R1, R2], [0.5, 0.5])
    assert np.allclose(M @ M.T, np.eye(3)) and np.isclose(np.linalg.det(M), 1.0)
    assert np.allclose(M, rot_z(0.3) @ rot_x(0.1), atol=1e-12)


def test_fusion_is_the_weighted_mean_of_the_marker_poses(pad, camera, scenes):
    dets = scenes.projected(pad, camera, HOVER, 0.1, seed=2)
    est = scenes.estimator("lmve", pad, camera).estimate(dets)
    fits = marker_fits(camera, dets)
    var = [np.trace(mf.fit.covariance[:3, :3]) for mf in fits]
    expected = sum(w * mf.fit.pose.t_pad_cam_m for w, mf in zip(weights(var), fits))
    assert np.allclose(est.t_pad_cam_m, expected)
    # the variance model: a marker's variance grows as it shrinks in the image
    by_size = sorted(fits, key=lambda mf: mf.detection.size_m)
    smallest, biggest = by_size[0].fit.covariance, by_size[-1].fit.covariance
    assert np.trace(smallest[:3, :3]) > np.trace(biggest[:3, :3])
    # fused covariance: sum of W_i C_i W_i', smaller than any single marker's
    assert np.trace(est.covariance[:3, :3]) < min(var)
    assert est.marker_ids == tuple(d.marker_id for d in dets)


def test_hovering_at_1m_on_a_rendered_frame(pad, camera, scenes):
    dets = scenes.detect(pad, scenes.rendered(pad, camera, HOVER))
    est = scenes.estimator("lmve", pad, camera).estimate(dets)
    err = np.linalg.norm(est.t_pad_cam_m - HOVER.t_pad_cam_m)
    # bench/locate.py: lmve RMSE hovering at 1 m is 2.5 mm (seed 002 reports 22.2 mm)
    assert err < 0.01
