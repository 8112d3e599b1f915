"""Checking a calibration on views it was not made from."""

from dataclasses import replace

import pytest

from vlcli.calibration.check import check_views, view_error_px
from vlcli.calibration.quality import GOOD, POOR
from support.calibration_views import render_set, scenario
from vlcli.calibration.views import detect_view
from vlcli.errors import InputError


def views(name):
    sc = scenario(name)
    return sc, [detect_view(image, sc.board, f"v{i}")
                for i, (image, _) in enumerate(render_set(sc.board, sc.camera, sc.specs))]


@pytest.mark.parametrize("name", ["charuco-seed002", "charuco-fisheye"])
def test_the_true_camera_fits_new_views_to_the_corner_noise(name):
    sc, vs = views(name)
    result = check_views(sc.camera, vs)
    assert result.rms_px < 0.25
    assert result.verdict == GOOD and result.recorded_rms_px is None
    assert len(result.views) + len(result.unusable) == len(vs) and len(result.views) >= 16
    assert all(v.rms_px < 0.5 for v in result.views)


def test_another_lens_calibration_shows_and_is_judged_against_the_recorded_error():
    # A focal length error is mostly absorbed by the fitted distance (5% costs ~0.3 px);
    # the wrong distortion is not.
    sc, vs = views("charuco-seed002")
    right = check_views(sc.camera, vs).rms_px
    wrong_camera = replace(sc.camera, fx=sc.camera.fx * 1.03, fy=sc.camera.fy * 1.03,
                           distortion=(-0.2, 0.0, 0.0, 0.0, 0.0), metadata={"rms_px": 0.07})
    wrong = check_views(wrong_camera, vs)
    assert wrong.rms_px > 3 * right
    assert wrong.recorded_rms_px == 0.07
    assert wrong.verdict == POOR and "calibrate again" in wrong.advice[0]


def test_one_view_error_is_zero_for_exact_corners():
    import numpy as np

    sc, vs = views("charuco-seed002")
    truth = render_set(sc.board, sc.camera, sc.specs)[0][1]
    exact = replace(vs[0], corners_px=np.array(truth[vs[0].ids]))
    assert view_error_px(sc.camera, exact) < 1e-6


def test_views_of_another_size_are_refused():
    sc, vs = views("charuco-seed002")
    with pytest.raises(InputError, match="800x450 but the camera file is for 1280x720"):
        check_views(replace(sc.camera, width_px=1280, height_px=720), vs, "cam.yaml")


def test_a_view_no_pose_fits_is_listed_not_averaged_in(monkeypatch):
    import math

    from vlcli.calibration import check

    sc, vs = views("charuco-seed002")
    real = check.view_error_px
    monkeypatch.setattr(check, "view_error_px",
                        lambda camera, view: math.inf if view.source == "v0" else real(camera, view))
    result = check_views(sc.camera, vs)
    assert math.isfinite(result.rms_px) and result.rms_px < 0.25
    assert "v0" not in [v.source for v in result.views]
    assert ("v0", "no pose") in [(u.source, u.kind) for u in result.unusable]
