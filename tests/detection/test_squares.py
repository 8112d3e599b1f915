"""The squares detector (seed 001's pipeline) against exact renders of the nested-squares pad.

Measured on 640x360 renders with noise sigma 3: the inner squares' corners within ~0.55 px, the
outer square's within ~0.65 px (its sheet ends 10 mm outside it, which leaves its edge search
little room); 0.6 and 1.0 px are allowed.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from vlcli.detection.squares import SquaresPadDetector
from vlcli.errors import InputError
from vlcli.geometry import look_down_pose, rot_z
from vlcli.pad.resolve import resolve_pad

INNER_TOL_PX = 0.6
OUTER_TOL_PX = 1.0
TILT_TOL_DEG = 5.0  # measured up to 4.0 deg from 5 m (a 58 px pattern), 3.3 deg below 1 m


@pytest.fixture(scope="module")
def pad():
    return resolve_pad("nested-squares")


@pytest.mark.parametrize("yaw_deg", [0, 90, 180, 270, 17, -123])
def test_pattern_found_and_yaw_resolved(synth, pad, yaw_deg):
    """Every corner is paired with the right pad point whatever the yaw: a pairing a quarter
    turn off would put points tens of pixels from where they are seen."""
    cam = synth.camera()
    pose = look_down_pose(0.04, -0.03, 1.9, yaw_deg, 6, -4)
    image = synth.frame(pad, cam, pose, noise=3.0, seed=yaw_deg % 360)
    (d,) = SquaresPadDetector(pad, cam).detect(image)
    assert d.kind == "squares" and d.marker_id == 0
    assert d.size_m == pytest.approx(0.64)  # the outer square is whole in view
    assert len(d.corners_px) == len(d.points_pad_m) >= 16
    errors = synth.corner_errors_px(d, cam, pose)
    assert errors[:4].max() < OUTER_TOL_PX
    assert errors[4:].max() < INNER_TOL_PX
    # points come square by square, outermost first, in the pattern's corner order
    np.testing.assert_allclose(d.points_pad_m[:4, :2], [[-0.32, 0.32], [0.32, 0.32],
                                                        [0.32, -0.32], [-0.32, -0.32]])


def test_outer_square_out_of_view(synth, pad):
    """Close up the outer square is cut by the image edge: the next one is the outer one."""
    cam = synth.camera()
    pose = look_down_pose(0.0, 0.0, 0.75, 200, 0, 0)
    (d,) = SquaresPadDetector(pad, cam).detect(synth.frame(pad, cam, pose, noise=3.0))
    assert d.size_m == pytest.approx(0.32)
    assert synth.corner_errors_px(d, cam, pose).max() < INNER_TOL_PX


def test_hidden_cue_leaves_yaw_unresolved(synth, pad):
    """Without its orientation cue the pattern repeats every quarter turn: a pad that has a cue
    gives no detection; a pad without one is read with the yaw nearest zero (docs/locate.md)."""

    uncued = dataclasses.replace(pad, nested_squares=(
        dataclasses.replace(pad.nested_squares[0], cue=None),))
    cam = synth.camera()
    for yaw_deg in (30, 120):
        pose = look_down_pose(0.0, 0.0, 1.9, yaw_deg, 0, 0)
        image = synth.frame(uncued, cam, pose)
        assert SquaresPadDetector(pad, cam).detect(image) == []
        (d,) = SquaresPadDetector(uncued, cam).detect(image)
        seen_as = look_down_pose(0.0, 0.0, 1.9, 30, 0, 0)  # 120 deg reads as 30 deg
        assert synth.corner_errors_px(d, cam, seen_as).max() < OUTER_TOL_PX


def test_unrelated_squares_are_not_a_pattern(pad):
    """Squares with the wrong area ratios, or not sharing a centre, are not taken for the pad."""
    import cv2

    image = np.full((360, 640), 230, np.uint8)
    cv2.rectangle(image, (40, 40), (200, 200), 0, -1)  # 160 px black square ...
    cv2.rectangle(image, (80, 80), (160, 160), 255, -1)  # ... 80 px white: a 2x ratio, but
    cv2.circle(image, (120, 120), 12, 0, -1)  # not the innermost pair, nor a square inside it
    cv2.rectangle(image, (300, 60), (460, 220), 0, -1)
    cv2.rectangle(image, (355, 115), (405, 165), 255, -1)  # 3.2x ratio: not the pattern's 2x
    cv2.rectangle(image, (500, 250), (560, 310), 0, -1)
    cv2.rectangle(image, (530, 280), (550, 300), 255, -1)  # 2x ratio, off centre
    assert SquaresPadDetector(pad).detect(image) == []


def test_innermost_pair_alone_is_the_pattern(pad):
    """Two squares, black and white at half its edge, with nothing inside: the innermost pair
    close up, whose quarter turn nothing shows."""
    import cv2

    image = np.full((360, 640), 230, np.uint8)
    cv2.rectangle(image, (200, 100), (360, 260), 0, -1)
    cv2.rectangle(image, (240, 140), (320, 220), 255, -1)
    (d,) = SquaresPadDetector(pad).detect(image)
    assert d.size_m == pytest.approx(0.04) and not d.yaw_resolved
    np.testing.assert_allclose(d.points_pad_m[4:, :2], 0.5 * d.points_pad_m[:4, :2])


def _quarter_turn(d, cam, pose, synth):
    """The quarter turn about the pattern's centre (here the pad's origin) that pairs the
    detection's points with the truth, and the corner errors then."""
    errors = [synth.corner_errors_px(dataclasses.replace(
        d, points_pad_m=d.points_pad_m @ rot_z(k * np.pi / 2).T), cam, pose) for k in range(4)]
    k = int(np.argmin([e.max() for e in errors]))
    return k, errors[k]


def test_descent_finds_the_pattern_in_every_frame(synth, pad):
    """From 5 m down to 0.1 m (the outer squares leaving the frame one by one, the innermost
    pair alone at the end): every frame found, every point paired with its own square's corner,
    and the pose from those points where the truth has it. Close up, where the cue is out of
    view, the points are paired up to a quarter turn about the pattern's centre (and say so);
    the pad's centre in the camera frame and the camera's tilt are exact either way."""
    import cv2

    cam = synth.camera()
    rng = np.random.default_rng(8)
    sizes_seen, unresolved = set(), 0
    for height_m in np.geomspace(5.0, 0.1, 40):
        yaw_deg, bearing = rng.uniform(0, 360), rng.uniform(0, 2 * np.pi)
        tilt_x, tilt_y = rng.uniform(-3, 3, 2)
        drift_m = 0.02 * height_m
        pose = look_down_pose(drift_m * np.cos(bearing), drift_m * np.sin(bearing), height_m,
                              yaw_deg, tilt_x, tilt_y)
        image = synth.frame(pad, cam, pose, noise=3.0, seed=int(height_m * 1000))
        found = SquaresPadDetector(pad, cam).detect(image)
        assert len(found) == 1, f"nothing found at {height_m:.3f} m"
        (d,) = found
        turn, errors = _quarter_turn(d, cam, pose, synth)
        assert errors.max() < OUTER_TOL_PX, height_m
        if d.yaw_resolved:
            assert turn == 0, height_m
        unresolved += not d.yaw_resolved
        sizes_seen.add(round(d.size_m, 3))
        ok, rvec, tvec = cv2.solvePnP(d.points_pad_m, d.corners_px, cam.K, cam.D,
                                      flags=cv2.SOLVEPNP_IPPE)
        R_cam_pad = cv2.Rodrigues(rvec)[0]
        pad_centre_cam = pose.pad_to_cam(np.zeros((1, 3)))[0]
        assert ok and np.linalg.norm(tvec.ravel() - pad_centre_cam) < 0.006 * height_m, height_m
        # the tilt (one pattern near nadir fixes it to a few degrees), and the turn about the
        # optical axis to the quarter turn the points were paired with
        normal_error = np.arccos(np.clip(R_cam_pad[:, 2] @ pose.R_pad_cam[2], -1, 1))
        assert np.degrees(normal_error) < TILT_TOL_DEG, height_m
        x_seen = R_cam_pad @ rot_z(-turn * np.pi / 2)[:, 0]
        x_true = pose.R_pad_cam.T[:, 0]
        turn_error = np.angle(complex(*x_seen[:2]) / complex(*x_true[:2]))
        assert abs(np.degrees(turn_error)) < 1.0, height_m
    assert sizes_seen == {0.64, 0.32, 0.16, 0.08, 0.04}  # every pair of levels took its turn
    assert 0 < unresolved < 40


def test_blank_image_gives_nothing(pad):
    assert SquaresPadDetector(pad).detect(np.full((360, 640), 128, np.uint8)) == []


def test_pad_without_squares_is_refused():
    with pytest.raises(InputError, match="no nested-squares pattern"):
        SquaresPadDetector(resolve_pad("aruco-8"))
