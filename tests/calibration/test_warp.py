"""Board warp (issue 20): a synthetic bent board's deflection is recovered, and solving for it
gives back the camera a flat solve gets wrong."""

import numpy as np
import pytest

from support.calibration_views import WIDE_CAMERA
from support.uncertainty_truth import GridSet, grid_set
from vlcli.calibration.robust import calibrate_views
from vlcli.calibration.uncertainty import of_calibration, summarise
from vlcli.calibration.warp import (
    board_extent,
    refine_with_warp,
    warp_basis,
    warp_columns,
    warped,
)

BENT_M = (0.002, 0.001)  # 2 mm along x, 1 mm along y: 3 mm at the centre


def bent_views(w_m=BENT_M, noise_px=0.1, seed=0):
    truth = grid_set(WIDE_CAMERA, 14, 0.0, seed)
    extent = board_extent(truth.views())
    bent = warped(truth.points_board_m, extent, w_m)
    rng = np.random.default_rng(seed)
    corners = [WIDE_CAMERA.project(bent @ R.T + t) + rng.normal(0, noise_px, bent.shape[:1] + (2,))
               for R, t in zip(truth.R_cam_board, truth.t_cam_board_m)]
    return GridSet(WIDE_CAMERA, truth.points_board_m, corners, truth.R_cam_board,
                   truth.t_cam_board_m, truth.nx, truth.ny, truth.spacing_m).views()


def test_the_warp_is_a_parabola_zero_at_the_edges():
    pts = np.array([[0.0, 0.0, 0], [1.0, 0.5, 0], [0.5, 0.5, 0], [0.5, 1.0, 0]])
    basis = warp_basis(pts, (0.0, 1.0, 0.0, 1.0))
    np.testing.assert_allclose(basis, [[0, 0], [0, 1], [1, 1], [1, 0]])


def test_a_bent_board_is_measured_and_the_camera_comes_back():
    views = bent_views()
    flat = calibrate_views(views, "pinhole", rule=None)
    refined, warp = refine_with_warp(flat.solution, flat.views)
    assert warp.w_m[0] == pytest.approx(BENT_M[0], abs=1e-4)
    assert warp.w_m[1] == pytest.approx(BENT_M[1], abs=1e-4)
    assert warp.centre_mm == pytest.approx(3.0, abs=0.15)
    assert max(warp.std_m) < 1e-4
    # the flat solve's focal length is off by percent; the warped one is back within 0.1 %
    assert abs(flat.solution.camera.fx - WIDE_CAMERA.fx) > 0.01 * WIDE_CAMERA.fx
    assert abs(refined.camera.fx - WIDE_CAMERA.fx) < 0.001 * WIDE_CAMERA.fx
    assert refined.rms_px < 0.16 < flat.solution.rms_px
    # the warp's two more parameters make the uncertainty larger, never smaller, than the
    # same corners would give with the warp taken as known
    import dataclasses

    from vlcli.calibration.uncertainty import linearise

    cal = dataclasses.replace(flat, solution=refined)
    with_warp = summarise(of_calibration(cal, *warp_columns(refined, flat.views, warp)))
    points = [warped(v.points_board_m, warp.extent_m, warp.w_m) for v in flat.views]
    known = summarise(linearise(refined.camera, points, [v.corners_px for v in flat.views],
                                refined.rvecs, refined.tvecs))
    assert with_warp.p95_px >= known.p95_px * 0.999
    assert with_warp.center_px == pytest.approx(known.center_px, rel=0.5)


def test_a_flat_board_gives_no_warp():
    views = bent_views(w_m=(0.0, 0.0))
    flat = calibrate_views(views, "pinhole", rule=None)
    _, warp = refine_with_warp(flat.solution, flat.views)
    assert abs(warp.centre_mm) < 0.1
