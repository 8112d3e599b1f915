"""Projection uncertainty (issue 20): calibrated against the truth of synthetic view sets, and
within a factor 1.5 of mrcal's on the same corners."""

import numpy as np
import pytest

from support import mrcal_reference
from support.calibration_views import FISHEYE_CAMERA, WIDE_CAMERA, ViewSpec
from support.uncertainty_truth import grid_set, true_error_px
from vlcli.calibration.mrcal_io import corners_text
from vlcli.calibration.solve import solve
from vlcli.calibration.uncertainty import (
    image_grid,
    linearise,
    projection_covariance,
    summarise,
    worst_direction_px,
)


def solved(truth, model):
    n = len(truth.corners_px)
    sol = solve([truth.points_board_m] * n, truth.corners_px, truth.camera.size, model)
    bundle = linearise(sol.camera, [truth.points_board_m] * n, truth.corners_px, sol.rvecs,
                       sol.tvecs)
    return sol, bundle


def grid_pixels(camera, step_px):
    xs, ys = image_grid(camera.width_px, camera.height_px, step_px)
    gx, gy = np.meshgrid(xs, ys)
    return np.column_stack([gx.ravel(), gy.ravel()])


@pytest.mark.parametrize("camera, model, distance, views", [
    (WIDE_CAMERA, "pinhole", None, 12), (WIDE_CAMERA, "pinhole", 1.0, 12),
    (WIDE_CAMERA, "rational", 1.0, 20), (FISHEYE_CAMERA, "fisheye", None, 12)])
def test_the_true_projection_error_matches_the_predicted_one(camera, model, distance, views):
    """As NEES checks a filter: the true error whitened by the predicted covariance has an RMS
    of 1 per axis, over the image and over independent view sets."""
    nees = []
    for seed in range(6):
        truth = grid_set(camera, views, 0.3, seed,
                         distance_m=0.25 if model == "fisheye" else 0.35)
        sol, bundle = solved(truth, model)
        q = grid_pixels(camera, 100)
        C = projection_covariance(bundle, q, distance)
        e = true_error_px(sol.camera, sol.rvecs, sol.tvecs, truth, q, distance)
        nees.append(np.mean(np.einsum("gi,gij,gj->g", e, np.linalg.inv(C), e)) / 2)
    ratio = float(np.sqrt(np.mean(nees)))
    assert 0.7 <= ratio <= 1.4, ratio


def test_the_noise_is_estimated_from_the_residuals_and_scales_the_uncertainty():
    quiet = solved(grid_set(WIDE_CAMERA, 12, 0.1, 3), "pinhole")[1]
    noisy = solved(grid_set(WIDE_CAMERA, 12, 0.4, 3), "pinhole")[1]
    assert quiet.sigma_px == pytest.approx(0.1, rel=0.1)
    assert noisy.sigma_px == pytest.approx(0.4, rel=0.1)
    a, b = summarise(quiet), summarise(noisy)
    assert b.center_px / a.center_px == pytest.approx(4.0, rel=0.15)


def test_a_corner_no_view_reached_is_far_less_certain_than_the_centre():
    centre_only = [ViewSpec(0.5 + 0.05 * np.cos(k), 0.5 + 0.05 * np.sin(k), 0.5,
                            25 * (-1) ** k, 15 * np.cos(2 * k), 10 * k) for k in range(10)]
    _, bundle = solved(grid_set(WIDE_CAMERA, specs=centre_only, nx=6, ny=5), "pinhole")
    summary = summarise(bundle)
    assert summary.worst_corner_px > 10 * summary.center_px
    assert summary.center_px <= summary.p95_px <= summary.map_px.max()


def test_at_infinity_the_board_positions_do_not_matter_only_their_rotations():
    _, bundle = solved(grid_set(WIDE_CAMERA, 10, 0.3, 1), "pinhole")
    q = np.array([[400.0, 300.0], [50.0, 40.0]])
    far = worst_direction_px(projection_covariance(bundle, q, 1e7))
    inf = worst_direction_px(projection_covariance(bundle, q, None))
    np.testing.assert_allclose(far, inf, rtol=1e-4)


@pytest.mark.skipif(mrcal_reference.missing() is not None,
                    reason=str(mrcal_reference.missing()))
def test_within_a_factor_1_5_of_mrcal_on_the_same_corners(tmp_path, seed=0):
    """(bench/calibrate_uncertainty.py compares more view sets.)"""
    truth = grid_set(WIDE_CAMERA, 12, 0.3, seed, distance_m=0.35)
    _, bundle = solved(truth, "pinhole")
    corners = tmp_path / "corners.vnl"
    corners.write_text(corners_text(truth.views(), truth.board()))
    model = mrcal_reference.calibrate(corners, tmp_path / "mrcal", lensmodel="LENSMODEL_OPENCV5",
                                      focal_px=500, spacing_m=truth.spacing_m, nx=truth.nx,
                                      ny=truth.ny, size=WIDE_CAMERA.size)
    w, h = WIDE_CAMERA.size
    for distance in (None, 1.0):
        ours = summarise(bundle, distance)
        q = np.vstack([[[(w - 1) / 2, (h - 1) / 2]],
                       [[x, y] for y in (ours.ys[0], ours.ys[-1]) for x in (ours.xs[0], ours.xs[-1])],
                       grid_pixels(WIDE_CAMERA, 20)])
        theirs = np.array(mrcal_reference.uncertainty(model, q, [distance])[str(distance)])
        pairs = {"centre": (ours.center_px, theirs[0]),
                 "worst corner": (ours.worst_corner_px, theirs[1:5].max()),
                 "p95": (ours.p95_px, np.percentile(theirs[5:], 95))}
        for name, (a, b) in pairs.items():
            assert 1 / 1.5 <= a / b <= 1.5, (distance, name, a, b)
