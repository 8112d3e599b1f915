"""The corner-noise model: size prior and its pooling with the residuals."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vlcli.estimation import noise


def test_side_is_the_square_root_of_the_area():
    square = np.array([[10.0, 10.0], [50.0, 10.0], [50.0, 50.0], [10.0, 50.0]])
    assert noise.side_px(square) == pytest.approx(40.0)
    assert noise.side_px(square[::-1]) == pytest.approx(40.0)  # either winding


def test_a_quadrilateral_that_is_no_squares_image_is_as_large_as_its_edges():
    """Crossing itself (one corner pulled across: the shoelace area is the difference of its
    lobes) or bent in, a quadrilateral is the detector's blunder, not a tiny marker: its size
    is its mean edge, so its allowance stays that of a marker its size."""
    square = np.array([[10.0, 10.0], [50.0, 10.0], [50.0, 50.0], [10.0, 50.0]])
    crossed = square[[0, 2, 1, 3]]
    assert noise.side_px(crossed) == pytest.approx((40 + 40 + 2 * 40 * math.sqrt(2)) / 4)
    dented = square.copy()
    dented[2] = [20.0, 20.0]
    assert noise.side_px(dented) == pytest.approx(
        (40 + math.hypot(30, 10) * 2 + 40) / 4)
    assert noise.prior_sigma_px(noise.side_px(crossed)) < 0.1


def test_prior_falls_to_its_floor_as_markers_grow():
    small, mid, big = (noise.prior_sigma_px(s) for s in (15.0, 80.0, 600.0))
    assert small > 5 * mid and mid > big
    assert noise.FLOOR_PX < mid < 1.1 * noise.FLOOR_PX
    assert big == pytest.approx(noise.FLOOR_PX, rel=1e-3)


def test_residuals_pull_the_prior_by_their_degrees_of_freedom():
    prior = noise.prior_sigma_px(80.0)
    assert noise.corner_sigma_px(80.0, 0.0, 0.0) == pytest.approx(prior)
    # many residual dof at 1 px: the estimate goes to 1 px
    assert noise.corner_sigma_px(80.0, 1000.0, 1000.0) == pytest.approx(1.0, rel=0.01)
    # as many dof as the prior: halfway in variance
    half = math.sqrt((prior**2 + 1.0) / 2)
    assert noise.corner_sigma_px(80.0, noise.PRIOR_DOF, noise.PRIOR_DOF) == pytest.approx(half)


# --- the whole allowance (issue 17) ---------------------------------------------------------


def _camera(**metadata):
    from vlcli.camera import CameraModel

    return CameraModel(1280, 720, 900.0, 900.0, 639.5, 359.5, name="cam",
                       metadata=dict(metadata))


def test_the_camera_error_a_camera_file_states():
    """The calibration RMS (over both axes, as OpenCV reports it) per axis, and the projection
    uncertainty, in quadrature; the default for what is not stated."""
    vl = noise.camera_error(_camera(rms_px=0.8, projection_sigma_px=0.2))
    assert vl.px == pytest.approx(math.hypot(0.8 / math.sqrt(2), 0.2))
    assert vl.source == "cam rms_px 0.8 and projection_sigma_px 0.2"
    opencv = noise.camera_error(_camera(avg_reprojection_error=0.18))
    assert opencv.px == pytest.approx(math.hypot(0.18 / math.sqrt(2), noise.DEFAULT_PROJECTION_PX))
    assert "avg_reprojection_error 0.18 and default projection" in opencv.source
    neither = noise.camera_error(_camera())
    assert neither.px == noise.DEFAULT_PROJECTION_PX and "states no error" in neither.source
    blind = noise.camera_error(None, (1280, 720))
    assert blind.px == pytest.approx(noise.UNCALIBRATED_MODEL_FRACTION * math.hypot(1280, 720))


def test_a_markers_tolerance_then_the_pads_then_the_default():
    import dataclasses

    from vlcli.pad import Marker, Pad
    from vlcli.types import Detection

    m1 = Marker(1, 0.1, (0.0, 0.0), "DICT_6X6_250", tolerance_m=0.002)
    m2 = Marker(2, 0.1, (0.3, 0.0), "DICT_6X6_250")
    pad = Pad("p", markers=(m1, m2), tolerance_m=0.0007)
    corners = np.array([[0.0, 0.0], [90.0, 0.0], [90.0, 90.0], [0.0, 90.0]])

    def det(i):
        return Detection(i, corners, np.zeros((4, 3)), 0.1, "aruco", "DICT_6X6_250")

    model = noise.NoiseModel(_camera(), pad)
    assert model.tolerance_mm(det(1)) == pytest.approx(2.0)
    assert model.tolerance_mm(det(2)) == pytest.approx(0.7)
    unstated = noise.NoiseModel(_camera(), dataclasses.replace(pad, tolerance_m=None))
    assert unstated.tolerance_mm(det(2)) == noise.DEFAULT_TOLERANCE_MM
    assert noise.NoiseModel(_camera(), None).tolerance_mm(det(1)) == noise.DEFAULT_TOLERANCE_MM


def test_the_pads_tolerance_is_pixels_at_the_markers_depth():
    """tolerance * f / z exactly, for a marker square to the optical axis at depth z."""
    from vlcli.geometry import look_down_pose
    from vlcli.pad import Marker, Pad
    from vlcli.synth.render import project
    from vlcli.types import Detection

    camera = _camera()
    marker = Marker(3, 0.12, (0.0, 0.0), "DICT_6X6_250")
    pad = Pad("p", markers=(marker,), tolerance_m=0.001)
    for z in (0.3, 1.0, 4.0):
        px = project(marker.corners_pad_m(), camera, look_down_pose(0.0, 0.0, z))
        a = noise.NoiseModel(camera, pad).allowance(
            Detection(3, px, marker.corners_pad_m(), 0.12, "aruco", "DICT_6X6_250"))
        assert a.pad_px == pytest.approx(1.0 * 900.0 / (z * 1000), rel=1e-9)
        assert a.total_px == pytest.approx(math.sqrt(a.detector_px**2 + a.camera_px**2
                                                     + a.pad_px**2))
        assert a.independent_px2 + a.shared_px2 == pytest.approx(a.total_px**2)


def test_whiten_is_the_inverse_square_root_of_the_corner_covariance():
    """A shared offset of variance b over the n corners plus a per corner: |whiten(r)|^2 and
    chi2_of are r' S^-1 r, whiten(J)' whiten(J) is J' S^-1 J."""
    rng = np.random.default_rng(3)
    a, b, n = 0.4, 2.5, 4
    S = a * np.eye(2 * n) + b * np.kron(np.ones((n, n)), np.eye(2))
    r = rng.normal(size=2 * n)
    J = rng.normal(size=(2 * n, 6))
    expected = r @ np.linalg.solve(S, r)
    assert float(noise.whiten(r, a, b) @ noise.whiten(r, a, b)) == pytest.approx(expected)
    assert noise.chi2_of(r.reshape(n, 2), a, b) == pytest.approx(expected)
    Jw = noise.whiten(J, a, b)
    np.testing.assert_allclose(Jw.T @ Jw, J.T @ np.linalg.solve(S, J), rtol=1e-10)


# --- the calibration's projection uncertainty at the pad's pixels (issue 20) -----------------


def _poorly_covered_camera(tmp_path):
    """Seed 002's camera calibrated from views of a board in the middle of the image only,
    written by vl calibrate's own code and read back."""
    import dataclasses

    from support.calibration_views import ViewSpec
    from support.uncertainty_truth import grid_set
    from vlcli.calibration.robust import calibrate_views
    from vlcli.calibration.run import uncertainty_metadata
    from vlcli.calibration.uncertainty import of_calibration
    from vlcli.camera.file import load_camera, save_camera

    truth = load_camera("seed-002")
    specs = [ViewSpec(0.5 + 0.25 * np.cos(k), 0.5 + 0.25 * np.sin(k), 0.6, 25 * (-1) ** k,
                      15 * np.cos(2 * k), 10 * k) for k in range(10)]
    views = grid_set(truth, specs=specs, noise_px=0.2, nx=6, ny=5).views()
    calibration = calibrate_views(views, "pinhole")
    solved = calibration.solution.camera
    meta = {"rms_px": calibration.solution.rms_px,
            **uncertainty_metadata(of_calibration(calibration), (1.0, 10.0))}
    save_camera(dataclasses.replace(solved, name="poor", metadata=meta), tmp_path / "poor.yaml")
    return load_camera(tmp_path / "poor.yaml")


def test_a_pad_at_the_image_corner_of_a_poorly_covered_calibration_gets_a_larger_sigma(
        tmp_path):
    import dataclasses

    from vlcli.camera.file import load_camera
    from vlcli.estimation.joint import JointEstimator
    from vlcli.geometry import look_down_pose
    from vlcli.pad import Marker, Pad
    from vlcli.synth.render import project
    from vlcli.types import Detection

    camera = _poorly_covered_camera(tmp_path)
    marker = Marker(5, 0.2, (0.0, 0.0), "DICT_6X6_250")
    pad = Pad("one", markers=(marker,), tolerance_m=0.0002)
    without_map = dataclasses.replace(camera, metadata={
        k: v for k, v in camera.metadata.items() if k != "projection_sigma_grid"})

    truth = load_camera("seed-002")  # what the lens really does

    def seen_from(pose):
        px = project(marker.corners_pad_m(), truth, pose)
        return Detection(5, px, marker.corners_pad_m(), 0.2, "aruco", "DICT_6X6_250"), px

    centre, centre_px = seen_from(look_down_pose(0.0, 0.0, 3.0))
    corner, corner_px = seen_from(look_down_pose(1.9, -0.9, 3.0))  # the pad near the top-left
    assert corner_px.min() > 0 and corner_px[:, 0].max() < 0.12 * camera.width_px
    assert corner_px[:, 1].max() < 0.15 * camera.height_px

    model = noise.NoiseModel(camera, pad)
    a_centre, a_corner = model.allowance(centre), model.allowance(corner)
    assert a_corner.camera_px > 5 * a_centre.camera_px

    def sigma_xy_m(cam, det):
        est = JointEstimator(pad, cam).estimate([det])
        return float(np.sqrt(est.covariance[0, 0] + est.covariance[1, 1]))

    assert sigma_xy_m(camera, corner) > 3 * sigma_xy_m(camera, centre)
    # the map's doing, not geometry's: without it the corner is not much worse than the centre
    grown_corner = sigma_xy_m(camera, corner) / sigma_xy_m(without_map, corner)
    grown_centre = sigma_xy_m(camera, centre) / sigma_xy_m(without_map, centre)
    assert grown_corner > 3 * grown_centre


def test_the_detectors_measured_scatter_raises_its_part():
    """What the detector measured in the image (its edge fits' scatter) times MEASURED_SCALE
    is the corner noise when it is more than the size prior; never less than the prior."""
    prior = noise.prior_sigma_px(80.0)
    assert noise.detector_sigma_px(80.0) == prior
    assert noise.detector_sigma_px(80.0, float("nan")) == prior
    assert noise.detector_sigma_px(80.0, 0.001) == prior
    assert noise.detector_sigma_px(80.0, 0.4) == pytest.approx(noise.MEASURED_SCALE * 0.4)


def test_an_allowance_takes_the_detections_measured_scatter():
    from vlcli.types import Detection

    square = np.array([[0.0, 0.0], [80.0, 0.0], [80.0, 80.0], [0.0, 80.0]]) + 300
    points = np.zeros((4, 3))
    model = noise.NoiseModel(_camera(), None)
    quiet = model.allowance(Detection(1, square, points, 0.1))
    dim = model.allowance(Detection(1, square, points, 0.1, corner_sigma_px=0.5))
    assert quiet.detector_px == pytest.approx(noise.prior_sigma_px(80.0))
    assert dim.detector_px == pytest.approx(noise.MEASURED_SCALE * 0.5)
    assert dim.camera_px == quiet.camera_px and dim.pad_px == quiet.pad_px
    assert dim.independent_px2 - quiet.independent_px2 == pytest.approx(
        dim.detector_px**2 - quiet.detector_px**2)
