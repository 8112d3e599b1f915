"""``planar`` without a camera file looking almost straight down (issue 8): the focal length is
not observable there, so the estimate is refused with the reason, or (focal length given)
right."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vlcli.camera import CameraModel
from vlcli.estimation.focal import MAX_FOCAL_SIGMA, FocalUnobservable
from vlcli.geometry import look_down_pose

PINHOLE = CameraModel(1280, 720, 900.0, 900.0, 639.5, 359.5)
TILTS_DEG = (0.0, 0.5, 1.0, 2.0, 3.5, 5.0)


def _pose(tilt_deg):
    return look_down_pose(0.04, -0.03, 1.2, yaw_deg=25.0, tilt_x_deg=tilt_deg * 0.8,
                          tilt_y_deg=tilt_deg * 0.6)


@pytest.mark.parametrize("tilt_deg", TILTS_DEG)
def test_estimated_focal_length_refused_or_right(pad, scenes, tilt_deg):
    pose = _pose(tilt_deg)
    dets = scenes.detect(pad, scenes.rendered(pad, PINHOLE, pose))
    assert len(dets) >= 5
    planar = scenes.estimator("planar", pad, None)
    try:
        est = planar.estimate(dets, image_size_px=PINHOLE.size)
    except FocalUnobservable as exc:
        assert "focal length is not observable" in str(exc)
        assert "--focal-px" in str(exc) and "--camera" in str(exc)
        return
    # accepted: the focal length's own sigma is at most MAX_FOCAL_SIGMA, and the height is
    # within three of them of the truth
    err = abs(est.t_pad_cam_m[2] - 1.2)
    assert err < 3 * MAX_FOCAL_SIGMA * 1.2
    assert err < 3 * math.sqrt(est.covariance[2, 2])


def test_straight_down_is_refused(pad, scenes):
    dets = scenes.detect(pad, scenes.rendered(pad, PINHOLE, _pose(0.0)))
    with pytest.raises(FocalUnobservable, match="not observable"):
        scenes.estimator("planar", pad, None).estimate(dets, image_size_px=PINHOLE.size)


@pytest.mark.parametrize("tilt_deg", TILTS_DEG)
@pytest.mark.parametrize("given", ["focal_px", "fov_deg"])
def test_given_focal_length_is_right_near_nadir(pad, scenes, tilt_deg, given):
    pose = _pose(tilt_deg)
    dets = scenes.detect(pad, scenes.rendered(pad, PINHOLE, pose))
    value = 900.0 if given == "focal_px" else math.degrees(2 * math.atan(640.0 / 900.0))
    est = scenes.estimator("planar", pad, None, **{given: value}).estimate(
        dets, image_size_px=PINHOLE.size)
    err = np.linalg.norm(est.t_pad_cam_m - pose.t_pad_cam_m)
    assert err < 0.004  # 0.3 % of the height
    assert abs(est.t_pad_cam_m[2] - 1.2) < 0.002
    assert err**2 < 16 * np.trace(est.covariance[:3, :3])
    (note,) = est.notes
    assert note.startswith("uncalibrated: focal length given, f = 900.0 px")
