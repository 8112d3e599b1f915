"""Seed 000's ground-plane positioning: homography fit, cross-ratio, focal length, camera."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vlcli.camera import CameraModel
from vlcli.errors import InputError, VlError
from vlcli.estimation.planar import (ReferenceLine, _check_general_position,
                                     camera_from_homography, cross_ratio_locate,
                                     estimate_focal_px, fit_ground_homography, image_to_ground)
from vlcli.geometry import look_down_pose

# Seed 000, Table 1: reference points, world (m) and image (pixel) coordinates.
TABLE_1 = {
    "A": ((0.0, 0.90), (51.50, 90.50)),
    "P1": ((0.0, 1.80), (60.25, 47.65)),
    "P2": ((1.2, 1.80), (164.50, 58.15)),
    "P3": ((2.4, 1.80), (260.75, 70.50)),
    "N1": ((0.0, 0.0), (37.25, 138.25)),
    "N2": ((1.20, 0.0), (160.75, 152.25)),
    "N3": ((2.40, 0.0), (290.50, 165.25)),
}
NAMES = list(TABLE_1)
WORLD = np.array([TABLE_1[n][0] for n in NAMES])
IMAGE = np.array([TABLE_1[n][1] for n in NAMES])

# A distortion-free camera for exact synthetic checks.
PINHOLE = CameraModel(1280, 720, 900.0, 900.0, 639.5, 359.5)


def _dlt(world, image):
    """Seed 002 eq. 10-11 / seed 000's DLT, written out: the null vector of A (normalised)."""
    def norm(p):
        c = p.mean(axis=0)
        s = math.sqrt(2) / np.mean(np.linalg.norm(p - c, axis=1))
        return np.array([[s, 0, -s * c[0]], [0, s, -s * c[1]], [0, 0, 1]])

    Tw, Ti = norm(world), norm(image)
    w = np.column_stack([world, np.ones(len(world))]) @ Tw.T
    i = np.column_stack([image, np.ones(len(image))]) @ Ti.T
    rows = []
    for (x, y, _), (u, v, _) in zip(w, i):
        rows.append([x, y, 1, 0, 0, 0, -u * x, -u * y, -u])
        rows.append([0, 0, 0, x, y, 1, -v * x, -v * y, -v])
    H = np.linalg.svd(np.array(rows))[2][-1].reshape(3, 3)
    return np.linalg.inv(Ti) @ H @ Tw  # ground -> image


def _reprojection_rms(H_gi, world, image):
    p = np.column_stack([world, np.ones(len(world))]) @ H_gi.T
    return float(np.sqrt(np.mean(np.sum((p[:, :2] / p[:, 2:] - image) ** 2, axis=1))))


def test_table_1_fits_with_about_two_pixels_rms():
    fit = fit_ground_homography(WORLD, IMAGE, names=NAMES)
    # The seed's Table 1 is measured data: about 1.9 px RMS in the image.
    assert 1.8 < fit.rms_px < 2.0
    assert fit.rms_px == pytest.approx(math.sqrt(np.mean(np.sum(fit.residuals_px**2, axis=1))))
    # Least squares in the image: no worse than the plain DLT of the seeds ...
    assert fit.rms_px <= _reprojection_rms(_dlt(WORLD, IMAGE), WORLD, IMAGE) + 1e-9
    # ... and a local minimum: nudging H any way makes it worse.
    rng = np.random.default_rng(0)
    H_gi = fit.H_ground_to_image
    for _ in range(20):
        nudged = H_gi * (1 + 1e-4 * rng.normal(size=(3, 3)))
        assert _reprojection_rms(nudged, WORLD, IMAGE) > fit.rms_px - 1e-9
    # residuals_m: mapped image points minus true ground points, centimetre-level here
    assert np.allclose(image_to_ground(fit.H, IMAGE) - WORLD, fit.residuals_m)
    assert np.abs(fit.residuals_m).max() < 0.05


def test_cross_ratio_locates_reference_a_from_the_two_lines():
    p_line = ReferenceLine(WORLD[1:4], IMAGE[1:4])
    n_line = ReferenceLine(WORLD[4:7], IMAGE[4:7])
    a = cross_ratio_locate(p_line, n_line, IMAGE[0])
    # A = (0, 0.90) was not used: within the noise of the table (a few cm on the ground)
    assert np.linalg.norm(a - WORLD[0]) < 0.04


def _synthetic(pose, world):
    pts = np.column_stack([world, np.zeros(len(world))])
    return PINHOLE.project(pose.pad_to_cam(pts))


def test_exact_data_gives_exact_homography_cross_ratio_and_camera():
    pose = look_down_pose(-1.0, -2.5, 2.0, yaw_deg=10.0, tilt_x_deg=35.0, tilt_y_deg=5.0)
    world = WORLD.copy()
    image = _synthetic(pose, world)
    fit = fit_ground_homography(world, image)
    assert fit.rms_px < 1e-8
    rng = np.random.default_rng(1)
    targets = rng.uniform([0, 0], [2.4, 1.8], (10, 2))
    targets_px = _synthetic(pose, targets)
    assert np.allclose(image_to_ground(fit.H, targets_px), targets, atol=1e-8)
    p_line = ReferenceLine(world[1:4], image[1:4])
    n_line = ReferenceLine(world[4:7], image[4:7])
    for t, t_px in zip(targets, targets_px):
        assert np.allclose(cross_ratio_locate(p_line, n_line, t_px), t, atol=1e-7)
    # With the camera's K: its ground point and height exactly.
    known = camera_from_homography(fit, PINHOLE)
    assert not known.focal_estimated
    assert np.allclose(known.ground_point_m, pose.t_pad_cam_m[:2], atol=1e-7)
    assert known.height_m == pytest.approx(2.0, abs=1e-7)
    assert np.allclose(known.pose.R_pad_cam, pose.R_pad_cam, atol=1e-7)
    # Without it: the focal length from the homography (square pixels, central principal point).
    unknown = camera_from_homography(fit, None, image_size_px=(1280, 720))
    assert unknown.focal_estimated
    assert unknown.focal_px == pytest.approx(900.0, rel=1e-6)
    assert unknown.height_m == pytest.approx(2.0, abs=1e-6)


def test_focal_length_needs_perspective():
    pose = look_down_pose(1.2, 0.9, 3.0)  # square-on: no perspective at all
    image = _synthetic(pose, WORLD)
    fit = fit_ground_homography(WORLD, image)
    with pytest.raises(VlError, match="focal length"):
        estimate_focal_px(fit.H_ground_to_image, (639.5, 359.5))
    with pytest.raises(InputError, match="image size"):
        camera_from_homography(fit)


@pytest.mark.parametrize("indices, message", [
    ([0, 1, 2], "at least 4 reference points, got 3"),
    ([1, 2, 3, 0], "world points P1, P2, P3 are collinear"),
    ([1, 2, 3, 4, 0, 0], "world points A and A are the same point"),
])
def test_degenerate_references_are_refused(indices, message):
    names = [NAMES[i] for i in indices]
    with pytest.raises(InputError, match=message) as err:
        fit_ground_homography(WORLD[indices], IMAGE[indices], names=names, source="refs.csv")
    assert str(err.value).startswith("refs.csv: ")


def test_all_but_one_collinear_is_refused_and_bad_shapes_are_input_errors():
    world = np.array([[0, 0], [1, 0], [2, 0], [3, 0], [1, 1]], dtype=float)
    image = world * 50 + [[0, 0], [1, 0], [0, 1], [2, 1], [0, 0]]
    with pytest.raises(InputError, match="collinear"):
        fit_ground_homography(world, image)
    with pytest.raises(InputError, match="4 world points but 3 image points"):
        fit_ground_homography(WORLD[:4], IMAGE[:3])
    with pytest.raises(InputError, match="N rows of 2 numbers"):
        fit_ground_homography(WORLD[:, :1], IMAGE[:, :1])
    with pytest.raises(InputError, match="not a finite number"):
        fit_ground_homography(np.where(WORLD == 0.9, np.nan, WORLD), IMAGE)



def test_many_references_are_checked_and_fitted_in_bounded_memory():
    """50,000 references in a process limited to 1.5 GB of address space: the all-pairs
    distance and collinearity checks this replaced needed tens of gigabytes."""
    import subprocess
    import sys

    code = """
import resource
resource.setrlimit(resource.RLIMIT_AS, (1536 * 2**20, 1536 * 2**20))
import numpy as np
from vlcli.camera import CameraModel
from vlcli.errors import InputError
from vlcli.estimation.planar import fit_ground_homography, image_to_ground
from vlcli.geometry import look_down_pose
from vlcli.synth.ground_points import ground_references
cam = CameraModel(1280, 720, 900.0, 900.0, 639.5, 359.5)
refs = ground_references(cam, look_down_pose(0.3, -0.2, 20.0, 15.0, tilt_x_deg=25.0), 50000,
                         0.0, np.random.default_rng(3))
fit = fit_ground_homography(refs.world_xy_m, refs.exact_px)
print(np.abs(image_to_ground(fit.H, refs.exact_px) - refs.world_xy_m).max())
image = refs.exact_px.copy()
image[40000] = image[123]
try:
    fit_ground_homography(refs.world_xy_m, image)
except InputError as exc:
    print(exc)
"""
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=600)
    assert done.returncode == 0, done.stderr
    error_m, repeat = done.stdout.splitlines()
    assert float(error_m) < 1e-9
    assert repeat.startswith("image points #124 and #40001 are the same point")


def test_collinear_checks_see_any_line_holding_all_but_one_point():
    line = np.column_stack([np.arange(200.0), 2 * np.arange(200.0) + 1])
    for off in (0, 3, 199):  # the one point off the line first, among the first four, last
        pts = line.copy()
        pts[off] += [5.0, -7.0]
        with pytest.raises(InputError, match="are collinear"):
            fit_ground_homography(pts, pts)
    pts = line.copy()
    pts[[3, 150]] += [[5.0, -7.0], [-2.0, 9.0]]  # two off the line: a homography can follow
    _check_general_position(pts, "world points", None, None)  # no error
