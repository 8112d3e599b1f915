"""The squares detector (seed 001's pipeline) against exact renders of the nested-squares pad.

Measured on 640x360 renders with noise sigma 3: the inner squares' corners within ~0.55 px, the
outer square's within ~0.65 px (its sheet ends 10 mm outside it, which leaves its edge search
little room); 0.6 and 1.0 px are allowed.
"""

from __future__ import annotations

import numpy as np
import pytest

from vlcli.detection.squares import SquaresPadDetector
from vlcli.errors import InputError
from vlcli.geometry import look_down_pose
from vlcli.pad.resolve import resolve_pad

INNER_TOL_PX = 0.6
OUTER_TOL_PX = 1.0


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
    import dataclasses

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
    cv2.rectangle(image, (300, 60), (460, 220), 0, -1)  # no third level shares the centre
    cv2.rectangle(image, (355, 115), (405, 165), 255, -1)  # 3.2x ratio: not the pattern's 2x
    cv2.rectangle(image, (500, 250), (560, 310), 0, -1)
    cv2.rectangle(image, (530, 280), (550, 300), 255, -1)  # 2x ratio, off centre
    assert SquaresPadDetector(pad).detect(image) == []


def test_blank_image_gives_nothing(pad):
    assert SquaresPadDetector(pad).detect(np.full((360, 640), 128, np.uint8)) == []


def test_pad_without_squares_is_refused():
    with pytest.raises(InputError, match="no nested-squares pattern"):
        SquaresPadDetector(resolve_pad("aruco-8"))
