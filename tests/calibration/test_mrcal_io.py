"""mrcal interchange (issue 20): corners files both ways, .cameramodel files, and a corners file
written by vl calibrated by mrcal-calibrate-cameras to vl's camera within the uncertainty."""

import json
import subprocess

import numpy as np
import pytest

from support import mrcal_reference
from support.calibration_views import WIDE_CAMERA
from support.uncertainty_truth import grid_set
from vlcli.calibration.crossval import projection_diff_px
from vlcli.calibration.mrcal_io import cameramodel_text, corners_text, read_corners
from vlcli.calibration.robust import calibrate_views
from vlcli.calibration.uncertainty import (
    image_grid,
    of_calibration,
    projection_covariance,
    worst_direction_px,
)
from vlcli.errors import InputError

needs_mrcal = pytest.mark.skipif(mrcal_reference.missing() is not None,
                                 reason=str(mrcal_reference.missing()))


def some_views():
    truth = grid_set(WIDE_CAMERA, 12, 0.3, 2, distance_m=0.35)
    views = truth.views()
    v = views[4]
    keep = np.arange(v.count) % 3 != 0  # a view that lost some corners
    views[4] = type(v)(v.source, v.image_size, v.ids[keep], v.corners_px[keep],
                       v.points_board_m[keep])
    return truth, views


def test_a_corners_file_reads_back_as_the_views_it_was_written_from():
    truth, views = some_views()
    text = corners_text(views, truth.board())
    assert text.startswith("# filename x y level\n")
    assert text.count("\n") == 1 + len(views) * truth.nx * truth.ny
    assert "view04.png - - -" in text
    back = read_corners(text, truth.board(), WIDE_CAMERA.size)
    assert [v.source for v in back] == [v.source for v in views]
    for a, b in zip(views, back):
        np.testing.assert_array_equal(a.ids, b.ids)
        np.testing.assert_allclose(a.corners_px, b.corners_px, atol=1e-6)
        np.testing.assert_allclose(a.points_board_m, b.points_board_m)


@pytest.mark.parametrize("text, message", [
    ("a.png 1 2 0\n" * 71, "more than the board's 70 corners"),
    ("a.png 1 2 0\n" * 69, "a.png has 69 rows, the board has 70 corners"),
    ("a.png 1 two 0\n" + "a.png - - -\n" * 69, "must be numbers or '-'"),
    ("a.png 1\n", "a row is 'filename x y level'"),
])
def test_a_bad_corners_file_is_one_error_naming_the_line(text, message):
    truth, _ = some_views()
    with pytest.raises(InputError) as err:
        read_corners(text, truth.board(), WIDE_CAMERA.size, "c.vnl")
    assert message in str(err.value) and "c.vnl" in str(err.value)


@needs_mrcal
def test_vl_corners_calibrate_in_mrcal_to_vls_camera_within_the_uncertainty(tmp_path):
    truth, views = some_views()
    (tmp_path / "corners.vnl").write_text(corners_text(views, truth.board()))
    model = mrcal_reference.calibrate(
        tmp_path / "corners.vnl", tmp_path / "mrcal", lensmodel="LENSMODEL_OPENCV5",
        focal_px=500, spacing_m=truth.spacing_m, nx=truth.nx, ny=truth.ny, size=WIDE_CAMERA.size,
        extra=("--skip-calobject-warp-solve",))  # vl solves a flat board (no --board-warp)
    calibration = calibrate_views(views, "pinhole", rule=None)
    ours = calibration.solution.camera
    theirs = mrcal_reference.uncertainty(model, np.zeros((1, 2)), [None])["intrinsics"]
    mrcal_camera = type(ours)(ours.width_px, ours.height_px, *theirs[:4], tuple(theirs[4:]))
    xs, ys = image_grid(ours.width_px, ours.height_px, 60)
    gx, gy = np.meshgrid(xs, ys)
    q = np.column_stack([gx.ravel(), gy.ravel()])
    diff = np.hypot(*projection_diff_px(ours, mrcal_camera, q).T)
    sigma = worst_direction_px(projection_covariance(of_calibration(calibration), q, None))
    # the same corners, the same model: mrcal's solve (lightly regularised) sits far inside
    # vl's uncertainty over the image (0.02 px apart at most)
    assert np.sqrt(np.mean((diff / sigma) ** 2)) < 0.25
    assert abs(theirs[0] - ours.fx) < 3 * calibration.solution.std["fx"]


@needs_mrcal
def test_a_cameramodel_written_by_vl_projects_in_mrcal_as_in_vl(tmp_path):
    cam = WIDE_CAMERA
    path = tmp_path / "wide.cameramodel"
    path.write_text(cameramodel_text(cam))
    points = np.array([[0.1, -0.05, 1.0], [-0.4, 0.3, 1.0], [0.6, 0.45, 1.2]])
    script = ("import sys, json, numpy as np, mrcal; m = mrcal.cameramodel(sys.argv[1]); "
              "print(json.dumps(mrcal.project(np.array(json.loads(sys.argv[2])), "
              "*m.intrinsics()).tolist()))")
    out = subprocess.run([mrcal_reference.SYSTEM_PYTHON, "-c", script, str(path),
                          json.dumps(points.tolist())], capture_output=True, text=True,
                         check=True)
    np.testing.assert_allclose(np.array(json.loads(out.stdout)), cam.project(points), atol=1e-6)
