"""``ippe``: one marker's pose (seed 002 section 2.2) against exact ground truth."""

from __future__ import annotations


import numpy as np
import pytest

from vlcli.errors import InputError
from vlcli.estimation import noise
from vlcli.estimation.ippe import marker_fits
from vlcli.geometry import look_down_pose

HOVER = look_down_pose(0.03, -0.05, 1.0, yaw_deg=20.0, tilt_x_deg=3.0, tilt_y_deg=-2.0)


def test_exact_corners_give_every_markers_exact_pose(pad, camera, scenes):
    dets = scenes.projected(pad, camera, HOVER)
    fits = marker_fits(camera, dets)
    assert len(fits) == len(dets) >= 4
    for mf in fits:
        assert np.linalg.norm(mf.fit.pose.t_pad_cam_m - HOVER.t_pad_cam_m) < 1e-6
        assert mf.fit.rms_px < 1e-5


def test_reports_the_most_certain_marker(pad, camera, scenes):
    dets = scenes.projected(pad, camera, HOVER, 0.1, seed=5)
    est = scenes.estimator("ippe", pad, camera).estimate(dets)
    fits = marker_fits(camera, dets)
    best = min(fits, key=lambda mf: mf.fit.position_variance_m2)
    assert est.marker_ids == (best.detection.marker_id,)
    assert np.allclose(est.t_pad_cam_m, best.fit.pose.t_pad_cam_m)
    assert np.allclose(est.covariance, best.fit.covariance)
    # certainty grows with the size in the image: the smallest marker is never the one
    smallest = min(dets, key=lambda d: noise.side_px(d.corners_px))
    assert est.marker_ids != (smallest.marker_id,)


def test_hovering_at_1m_on_a_rendered_frame(pad, camera, scenes):
    dets = scenes.detect(pad, scenes.rendered(pad, camera, HOVER))
    est = scenes.estimator("ippe", pad, camera).estimate(dets)
    err = np.linalg.norm(est.t_pad_cam_m - HOVER.t_pad_cam_m)
    # bench/locate.py: ippe RMSE hovering at 1 m is 3.6 mm (seed 002: 54.4 mm single marker)
    assert err < 0.01
    assert err**2 < 16 * np.trace(est.covariance[:3, :3])
    assert len(est.marker_ids) == 1


def test_needs_a_camera(pad, scenes):
    with pytest.raises(InputError, match="needs a camera file"):
        scenes.estimator("ippe", pad, None)
