"""Calibration recovers the camera that rendered the views (Zhang's method via OpenCV)."""


import numpy as np
import pytest

from vlcli.calibration.solve import MIN_VIEWS, CalibrationFailed, intrinsic_std, solve
from support.calibration_views import distortion_error_px, render_set, scenario
from vlcli.calibration.views import detect_view

# fx, fy, cx, cy within 0.3% of the truth, as the issue asks.
INTRINSIC_TOLERANCE = 0.003
# Distortion, stated as what matters: where the recovered distortion puts every corner seen,
# with the true focal length and centre, against where the true distortion puts it (px).
DISTORTION_TOLERANCE_PX = 0.25


def views_of(name: str):
    sc = scenario(name)
    views = [detect_view(image, sc.board, f"{name}#{i}")
             for i, (image, _) in enumerate(render_set(sc.board, sc.camera, sc.specs))]
    return sc, [v for v in views if v.count >= 6]


def solved(name: str, model: str | None = None):
    sc, views = views_of(name)
    solution = solve([v.points_board_m for v in views], [v.corners_px for v in views],
                     sc.camera.size, model or sc.model)
    return sc, views, solution


def assert_intrinsics(true, estimated):
    for name in ("fx", "fy", "cx", "cy"):
        want, got = getattr(true, name), getattr(estimated, name)
        assert abs(got - want) <= INTRINSIC_TOLERANCE * want, (name, want, got)


def test_charuco_views_of_seed_002_camera_give_its_intrinsics_and_distortion():
    sc, views, solution = solved("charuco-seed002")
    assert len(views) == len(sc.specs)
    cam = solution.camera
    assert_intrinsics(sc.camera, cam)
    k1, k2, p1, p2, _k3 = cam.distortion
    assert k1 == pytest.approx(0.0486, abs=0.005)
    assert k2 == pytest.approx(-0.0907, abs=0.02)
    assert p1 == pytest.approx(0.0003, abs=0.0005)
    assert p2 == pytest.approx(-0.0009, abs=0.0005)
    assert distortion_error_px(sc.camera, cam, views) < DISTORTION_TOLERANCE_PX
    assert solution.rms_px < 0.2
    assert len(solution.per_view_rms_px) == len(views)


def test_chessboard_views_of_a_strongly_distorted_lens():
    sc, views, solution = solved("chessboard-wide")
    assert len(views) >= 14
    assert all(v.count == 8 * 5 for v in views)
    cam = solution.camera
    assert_intrinsics(sc.camera, cam)
    k1, k2, p1, p2, _k3 = cam.distortion
    assert k1 == pytest.approx(-0.28, abs=0.01)
    assert k2 == pytest.approx(0.09, abs=0.02)
    assert p1 == pytest.approx(0.001, abs=0.0005)
    assert p2 == pytest.approx(-0.0005, abs=0.0005)
    assert distortion_error_px(sc.camera, cam, views) < DISTORTION_TOLERANCE_PX


def test_rational_model_fits_the_same_lens():
    # The rational model's eight coefficients trade off against each other (k1..k3 against
    # k4..k6), so only the mapping they make together is checked, not each coefficient.
    sc, views, solution = solved("chessboard-wide", "rational")
    assert len(solution.camera.distortion) == 8
    assert solution.camera.ros_distortion_model == "rational_polynomial"
    assert set(solution.std) >= {"k4", "k5", "k6"}
    assert_intrinsics(sc.camera, solution.camera)
    assert distortion_error_px(sc.camera, solution.camera, views) < DISTORTION_TOLERANCE_PX


def test_fisheye_views_give_the_fisheye_lens():
    sc, views, solution = solved("charuco-fisheye")
    cam = solution.camera
    assert cam.model == "fisheye" and len(cam.distortion) == 4
    assert_intrinsics(sc.camera, cam)
    assert np.allclose(cam.distortion, sc.camera.distortion, atol=0.01)
    assert distortion_error_px(sc.camera, cam, views) < DISTORTION_TOLERANCE_PX
    assert solution.rms_px < 0.3


def test_fisheye_standard_deviations_are_honest():
    sc, _views, solution = solved("charuco-fisheye")
    for name in ("fx", "fy", "cx", "cy"):
        sigma = solution.std[name]
        assert 0 < sigma < 0.01 * getattr(sc.camera, name)
        assert abs(getattr(solution.camera, name) - getattr(sc.camera, name)) < 6 * sigma


def test_schur_standard_deviations_match_opencv_for_the_pinhole_model():
    # The fisheye figures come from intrinsic_std; on a pinhole solution it must give what
    # calibrateCameraExtended gives.
    import cv2

    _sc, views, solution = solved("charuco-seed002")
    cam = solution.camera
    residuals, jac_intr, jac_extr = [], [], []
    for v, r, t in zip(views, solution.rvecs, solution.tvecs):
        projected, jac = cv2.projectPoints(v.points_board_m, r, t, cam.K, cam.D)
        residuals.append((projected.reshape(-1, 2) - v.corners_px).ravel())
        jac_extr.append(jac[:, :6])
        jac_intr.append(jac[:, 6:6 + 4 + 5])
    ours = intrinsic_std(residuals, jac_intr, jac_extr)
    theirs = [solution.std[n] for n in ("fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3")]
    assert np.allclose(ours, theirs, rtol=0.02)


def test_one_view_cannot_be_solved():
    _sc, views = views_of("charuco-seed002")
    with pytest.raises(CalibrationFailed):
        solve([views[0].points_board_m[:3]], [views[0].corners_px[:3]], (800, 450))
    assert MIN_VIEWS["pinhole"] >= 4


def test_unknown_model_is_refused():
    with pytest.raises(ValueError):
        solve([], [], (10, 10), "orthographic")
