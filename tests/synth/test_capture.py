"""SyntheticCamera: the image and the exact truth of what it shows."""

import numpy as np
import pytest

from vlcli.pad.board import make_board
from vlcli.geometry import look_down_pose
from vlcli.detection.aruco import detect_pad_markers
from vlcli.pad.resolve import resolve_pad
from vlcli.synth import Effects, SyntheticCamera, interpolate_poses, project
from vlcli.synth.effects import quantize
from vlcli.synth.render import render
from vlcli.types import Frame


def test_clean_capture_is_the_quantised_render_and_truth_is_exact(cameras):
    camera, pad = cameras["strong"], resolve_pad("aruco-8")
    pose = look_down_pose(0.02, 0.03, 1.6, 20, 4, -3)
    synthetic = SyntheticCamera(camera, pad, mode="exact")
    image, truth = synthetic.capture(pose, Effects.none())
    assert image.dtype == np.uint8
    assert np.array_equal(image, quantize(render(synthetic.target, camera, pose)))
    assert truth.pose is pose
    assert set(truth.marker_ids) == {m.id for m in pad.markers}  # all eight in view
    for m in truth.markers:
        assert np.allclose(m.corners_px, project(m.marker.corners_pad_m(), camera, pose))
        assert m.occluded == 0.0
    found = {h.marker.id for h in detect_pad_markers(image, pad)}
    assert {1, 2, 3, 246} <= found <= set(truth.marker_ids)


def test_capture_is_reproducible_by_seed(cameras):
    synthetic = SyntheticCamera(cameras["pinhole"], resolve_pad("aruco-single"))
    pose = look_down_pose(0, 0, 0.8)
    effects = Effects(random_occluders=1)
    a, ta = synthetic.capture(pose, effects, np.random.default_rng(4))
    b, tb = synthetic.capture(pose, effects, np.random.default_rng(4))
    c, _ = synthetic.capture(pose, effects, np.random.default_rng(5))
    assert np.array_equal(a, b) and np.array_equal(ta.occluders_px[0], tb.occluders_px[0])
    assert not np.array_equal(a, c)


def test_default_effects_look_like_a_camera(cameras):
    synthetic = SyntheticCamera(cameras["pinhole"], resolve_pad("aruco-single"))
    pose = look_down_pose(0, 0, 0.8)
    clean, _ = synthetic.capture(pose, Effects.none())
    real, _ = synthetic.capture(pose, Effects(), np.random.default_rng(0))
    floor = clean == 96  # the plain floor of Effects.none()
    assert floor.mean() > 0.3
    assert real[floor].std() > 5  # textured floor and noise
    vignetted, _ = synthetic.capture(pose, Effects.none().with_(vignetting=0.3))
    # the principal point is the image centre here, so every corner keeps 70%
    assert vignetted[0, 0] == vignetted[-1, -1] == round(96 * 0.7)
    assert vignetted[90, 10] > vignetted[0, 0]


def test_motion_blur_over_a_trajectory_averages_the_renders(cameras):
    camera, pad = cameras["pinhole"], resolve_pad("aruco-single")
    synthetic = SyntheticCamera(camera, pad, mode="fast")
    start, end = look_down_pose(-0.02, 0, 0.8), look_down_pose(0.02, 0, 0.8, 4)
    poses = interpolate_poses(start, end, 5)
    blurred, truth = synthetic.capture(poses, Effects.none())
    mean = np.mean([render(synthetic.target, camera, p, mode="fast") for p in poses], axis=0)
    assert np.abs(blurred.astype(float) - mean).max() <= 0.5 + 1e-4
    assert truth.pose is poses[2]
    sharp, _ = synthetic.capture(poses[2], Effects.none())
    assert np.abs(blurred.astype(float) - sharp).max() > 50  # edges smeared


def test_occluded_marker_is_reported_and_hidden(cameras):
    camera, pad = cameras["pinhole"], resolve_pad("aruco-single")
    synthetic = SyntheticCamera(camera, pad)
    pose = look_down_pose(0, 0, 0.8)
    corners = project(pad.markers[0].corners_pad_m(), camera, pose)
    cover = corners.mean(axis=0) + 1.3 * (corners - corners.mean(axis=0))  # bigger than it
    image, truth = synthetic.capture(pose, Effects.none().with_(occluders=(cover,)))
    assert truth.markers[0].occluded == 1.0
    assert detect_pad_markers(image, pad) == []
    half = np.array([corners[0], corners[1], corners[1] * 0.5 + corners[2] * 0.5,
                     corners[0] * 0.5 + corners[3] * 0.5])
    _, truth = synthetic.capture(pose, Effects.none().with_(occluders=(half,)))
    assert truth.markers[0].occluded == pytest.approx(0.5, abs=0.03)


def test_board_truth_lists_the_inner_corners_in_view(cameras):
    camera = cameras["pinhole"]
    board = make_board("charuco", "5x4", "40mm", "30mm")
    synthetic = SyntheticCamera(camera, board)
    full, truth = synthetic.capture(look_down_pose(0, 0, 0.5), Effects.none())
    assert list(truth.corner_ids) == list(range(12)) and truth.corners_px.shape == (12, 2)
    assert len(truth.markers) == 10 and not truth.corners_occluded.any()
    _, cut = synthetic.capture(look_down_pose(0.15, 0, 0.3), Effects.none())  # left side out
    assert 0 < len(cut.corner_ids) < 12
    assert (cut.corners_px[:, 0] <= camera.width_px - 1).all()
    frame = Frame(full, 0.0, truth=truth.as_dict())
    assert np.array_equal(frame.truth["corners_px"], truth.corners_px)


def test_capture_needs_a_pose(cameras):
    with pytest.raises(ValueError, match="pose"):
        SyntheticCamera(cameras["pinhole"], resolve_pad("aruco-single")).capture([], Effects.none())
