"""Cross-validation (issue 20): two halves of the views agree as their uncertainty says when the
model fits the lens, and far less when it is too lean for it."""

import numpy as np
import pytest

from support.calibration_views import FISHEYE_CAMERA, WIDE_CAMERA
from support.uncertainty_truth import grid_set
from vlcli.calibration.crossval import cross_validate, projection_diff_px
from vlcli.calibration.quality import POOR, assess
from vlcli.calibration.robust import calibrate_views
from vlcli.calibration.run import _solve_views
from vlcli.calibration.uncertainty import of_calibration, summaries


@pytest.mark.parametrize("camera, model", [(WIDE_CAMERA, "pinhole"),
                                           (FISHEYE_CAMERA, "fisheye"),
                                           (FISHEYE_CAMERA, "rational")])
def test_halves_of_a_model_that_fits_agree_within_their_uncertainty(camera, model):
    views = grid_set(camera, 20, 0.3, 0, distance_m=0.3).views()
    xv = cross_validate(views, model, _solve_views)
    assert xv.views == (10, 10)
    assert 0.1 < xv.ratio < 2.0 and not xv.too_lean, xv
    assert xv.advice() is None


def test_a_pinhole_model_of_a_fisheye_lens_is_too_lean_and_rational_is_named():
    views = grid_set(FISHEYE_CAMERA, 20, 0.3, 1, distance_m=0.25).views()
    xv = cross_validate(views, "pinhole", _solve_views)
    assert xv.too_lean and xv.ratio > 4 and xv.richer_model == "rational"
    assert "the pinhole model is too lean for this lens; try --model rational" in xv.advice()
    cal = calibrate_views(views, "pinhole")
    quality = assess(cal, summaries(of_calibration(cal)), xv)
    assert quality.verdict == POOR and xv.advice() in quality.advice


def test_a_rotation_between_the_frames_is_no_difference_a_focal_change_is():
    """The two solves' frames are aligned by the best rotation (a shift of the principal
    point alone is nearly one); a different focal length is not a rotation."""
    from dataclasses import replace

    q = np.array([[100.0, 80.0], [400.0, 300.0], [700.0, 520.0], [650.0, 100.0]])
    np.testing.assert_allclose(projection_diff_px(WIDE_CAMERA, WIDE_CAMERA, q), 0, atol=1e-6)
    shifted = replace(WIDE_CAMERA, cx=WIDE_CAMERA.cx + 3.0)
    assert np.abs(projection_diff_px(WIDE_CAMERA, shifted, q)).max() < 0.5
    longer = replace(WIDE_CAMERA, fx=WIDE_CAMERA.fx * 1.01, fy=WIDE_CAMERA.fy * 1.01)
    diff = np.hypot(*projection_diff_px(WIDE_CAMERA, longer, q).T)
    assert diff[2] > 2.0 and diff[2] > 3 * diff[1]  # most far from the centre


def test_too_few_views_to_halve_gives_no_cross_validation():
    views = grid_set(WIDE_CAMERA, 7, 0.3, 0).views()
    assert cross_validate(views, "pinhole", _solve_views) is None
