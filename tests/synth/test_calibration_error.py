"""The estimator's camera: a seeded calibration of the true one, within a real calibration's
uncertainty."""

import numpy as np
import pytest

from vlcli.camera.file import load_camera
from vlcli.synth.calibration_error import calibration_of, projection_error_px


@pytest.fixture(scope="module")
def camera():
    return load_camera("seed-002")


def test_projection_error_is_tenths_of_a_pixel_at_the_centre_more_at_the_corners(camera):
    centre = np.array([[camera.cx, camera.cy]])
    w, h = camera.width_px - 1, camera.height_px - 1
    corners = np.array([[0, 0], [w, 0], [w, h], [0, h]], float)
    at_centre, at_corners = [], []
    for seed in range(200):
        cal = calibration_of(camera, seed)
        at_centre.append(projection_error_px(camera, cal, centre)[0])
        at_corners.extend(projection_error_px(camera, cal, corners))
    rms_centre = np.sqrt(np.mean(np.square(at_centre)))
    rms_corners = np.sqrt(np.mean(np.square(at_corners)))
    assert 0.2 <= rms_centre <= 0.5  # 0.3 px per axis
    assert rms_corners > 1.5 * rms_centre
    assert rms_corners < 2.0
    # What the calibration states as its projection uncertainty is what it has, per axis.
    w_grid = np.array(np.meshgrid(np.linspace(0, w, 9), np.linspace(0, h, 5))).reshape(2, -1).T
    per_axis = np.sqrt(np.mean([np.mean(projection_error_px(camera, calibration_of(camera, s),
                                                            w_grid) ** 2) / 2
                                for s in range(200)]))
    stated = calibration_of(camera, 0).metadata["projection_sigma_px"]
    assert stated == pytest.approx(per_axis, rel=0.15)


def test_it_is_not_the_truth_and_the_same_seed_gives_the_same_calibration(camera):
    a, b, c = calibration_of(camera, 5), calibration_of(camera, 5), calibration_of(camera, 6)
    assert a == b and a != c
    assert (a.fx, a.cx, a.distortion) != (camera.fx, camera.cx, camera.distortion)
    assert a.metadata["rms_px"] == pytest.approx(0.35)
    assert a.width_px == camera.width_px and a.model == camera.model


def test_zero_sigmas_give_the_true_camera(camera):
    cal = calibration_of(camera, 1, centre_sigma_px=0, focal_sigma=0, aspect_sigma=0,
                         radial_sigma_px=0)
    assert (cal.fx, cal.fy, cal.cx, cal.cy) == (camera.fx, camera.fy, camera.cx, camera.cy)
    assert cal.distortion == camera.distortion
