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
@pytest.mark.parametrize("lens", ["pinhole", "seed-002"])
def test_near_nadir_the_estimated_focal_length_is_refused(pad, camera, scenes, tilt_deg, lens):
    """0-5 deg: with seed 002's lens the old path reported a 1.2 m camera at up to 3 m; with a
    perfect pinhole at up to 28 m."""
    lens = PINHOLE if lens == "pinhole" else camera
    dets = scenes.detect(pad, scenes.rendered(pad, lens, _pose(tilt_deg)))
    assert len(dets) >= 5
    planar = scenes.estimator("planar", pad, None)
    with pytest.raises(FocalUnobservable) as err:
        planar.estimate(dets, image_size_px=lens.size)
    message = str(err.value)
    assert "focal length is not observable" in message
    assert "--focal-px" in message and "--camera" in message


@pytest.mark.parametrize("tilt_deg", (30.0, 40.0))
def test_oblique_views_are_accepted_and_right(pad, scenes, tilt_deg):
    pose = look_down_pose(0.35, -0.6, 1.2, yaw_deg=25.0, tilt_x_deg=tilt_deg)
    dets = scenes.detect(pad, scenes.rendered(pad, PINHOLE, pose))
    est = scenes.estimator("planar", pad, None).estimate(dets, image_size_px=PINHOLE.size)
    (note,) = est.notes
    sigma_rel = float(note.split("+- ")[1].split(" %")[0]) / 100
    assert sigma_rel <= MAX_FOCAL_SIGMA
    err = abs(est.t_pad_cam_m[2] - 1.2)
    assert err < 3 * sigma_rel * 1.2 and err < 0.03 * 1.2
    assert err < 3 * math.sqrt(est.covariance[2, 2])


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
