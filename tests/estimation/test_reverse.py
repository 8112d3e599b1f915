"""Seed 000's reverse self-positioning: the camera's position from ground references, in each
mode, against the true camera of the synthetic camera (0.3 px noise, 1-3 m, tilt 0-30 deg)."""

from __future__ import annotations

import numpy as np
import pytest

from vlcli.camera import CameraModel
from vlcli.errors import InputError
from vlcli.estimation import reverse
from vlcli.estimation.focal import MAX_FOCAL_SIGMA, FocalUnobservable
from vlcli.estimation.planar import fit_ground_homography
from vlcli.geometry import look_down_pose
from vlcli.synth.ground_points import ground_references

PINHOLE = CameraModel(1280, 720, 900.0, 900.0, 639.5, 359.5)
SIZE = PINHOLE.size
HEIGHTS_M = (1.0, 2.0, 3.0)
TILTS_DEG = (0.0, 1.0, 2.0, 5.0, 10.0, 20.0, 30.0)
NEAR_NADIR_DEG = 5.0


def _view(height_m, tilt_deg, seed=0):
    rng = np.random.default_rng(seed + int(100 * height_m) + int(10 * tilt_deg))
    pose = look_down_pose(0.7, -0.4, height_m, yaw_deg=35.0, tilt_x_deg=0.8 * tilt_deg,
                          tilt_y_deg=-0.6 * tilt_deg)
    refs = ground_references(PINHOLE, pose, 16, 0.3, rng)
    return pose.t_pad_cam_m, refs, fit_ground_homography(refs.world_xy_m, refs.observed_px)


@pytest.mark.parametrize("height_m", HEIGHTS_M)
@pytest.mark.parametrize("tilt_deg", TILTS_DEG)
def test_constant_altitude_within_2_percent_of_the_height(height_m, tilt_deg):
    truth, refs, fit = _view(height_m, tilt_deg)
    c = reverse.constant_altitude(fit, refs.world_xy_m, SIZE, height_m)
    assert c.method == "constant-altitude" and c.position_m[2] == height_m
    err = np.linalg.norm(c.position_m[:2] - truth[:2])
    assert err < 0.02 * height_m
    assert err < 4 * np.linalg.norm(c.sigma_m[:2])
    assert c.focal_px == pytest.approx(900.0, rel=0.02)


@pytest.mark.parametrize("height_m", HEIGHTS_M)
@pytest.mark.parametrize("tilt_deg", TILTS_DEG)
def test_variable_altitude_refused_near_nadir_else_right(height_m, tilt_deg):
    truth, refs, fit = _view(height_m, tilt_deg)
    if tilt_deg <= NEAR_NADIR_DEG:
        with pytest.raises(FocalUnobservable, match="--height-m"):
            reverse.variable_altitude(fit, refs.world_xy_m, SIZE)
        return
    try:
        v = reverse.variable_altitude(fit, refs.world_xy_m, SIZE)
    except FocalUnobservable:
        assert tilt_deg < 30  # 30 deg shows perspective enough at every height
        return
    assert v.focal_sigma_rel <= MAX_FOCAL_SIGMA
    err = v.position_m - truth
    assert abs(err[2]) < 3 * MAX_FOCAL_SIGMA * height_m
    assert np.linalg.norm(err) < 4 * np.linalg.norm(v.sigma_m)


@pytest.mark.parametrize("height_m", HEIGHTS_M)
@pytest.mark.parametrize("tilt_deg", TILTS_DEG)
def test_variable_altitude_with_the_focal_length_and_calibrated(height_m, tilt_deg):
    truth, refs, fit = _view(height_m, tilt_deg)
    given = reverse.variable_altitude(fit, refs.world_xy_m, SIZE, focal_px=900.0)
    calibrated = reverse.calibrated(refs.world_xy_m, refs.observed_px, PINHOLE)
    assert calibrated.method == "calibrated"
    for c in (given, calibrated):
        err = np.linalg.norm(c.position_m - truth)
        assert err < 0.01 * height_m
        assert err < 4 * np.linalg.norm(c.sigma_m)


def test_a_height_the_geometry_contradicts_is_refused():
    truth, refs, fit = _view(2.0, 30.0)
    with pytest.raises(InputError, match="contradicts the references, which put the camera at"):
        reverse.constant_altitude(fit, refs.world_xy_m, SIZE, 2.5, source="refs.csv")
    with pytest.raises(InputError, match="no focal length puts the camera that high"):
        reverse.constant_altitude(fit, refs.world_xy_m, SIZE, 4.0)
    with pytest.raises(InputError, match="must be positive"):
        reverse.constant_altitude(fit, refs.world_xy_m, SIZE, -1.0)
    # within the geometry's own uncertainty it is taken, and the note says what it implies
    c = reverse.constant_altitude(fit, refs.world_xy_m, SIZE, 2.05)
    assert "the references alone put the camera at 2.0" in c.note


def test_references_beyond_the_horizon_are_named():
    pose = look_down_pose(0.0, 0.0, 2.0, tilt_x_deg=40.0)
    refs = ground_references(PINHOLE, pose, 8, 0.0, np.random.default_rng(3))
    # a ground point behind the camera, "projected" through it: seen upside down, above the
    # horizon, which no camera does
    behind = pose.t_pad_cam_m[:2] - 6.0 * pose.R_pad_cam[:2, 2]
    cam = pose.pad_to_cam(np.append(behind, 0.0)[None])
    image = np.vstack([refs.exact_px, cam[:, :2] / cam[:, 2:] * 900.0 + [639.5, 359.5]])
    world = np.vstack([refs.world_xy_m, behind])
    names = [f"line {i + 2}" for i in range(9)]
    with pytest.raises(InputError, match="references line 10 lie beyond the horizon"):
        fit_ground_homography(world, image, names=names)
