"""vl locate's core: inputs (files, globs, videos), the pipeline per image, rpy_deg, results."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from vlcli.camera import CameraModel
from vlcli.camera.file import load_camera
from vlcli.geometry import (
    R_PAD_CAM_DOWN,
    R_pad_cam_from_rpy_deg,
    camera_rpy_deg,
    look_down_pose,
    rot_z,
)
from vlcli.pipeline.inputs import Item
from vlcli.pad.resolve import resolve_pad
from vlcli.pipeline.locate import Located, Locator, exit_status
from vlcli.synth.render import render
from vlcli.synth.target import PlanarTarget

CAMERA = load_camera("seed-002").scaled(640, 360)
# A camera exactly as the uncalibrated path assumes: square pixels, centred, no distortion.
IDEAL = CameraModel(640, 360, 460.0, 460.0, 319.5, 179.5)


def _frame(pad, camera, pose, noise=0.0, seed=0) -> np.ndarray:
    image = render(PlanarTarget.from_pad(pad), camera, pose, oversample=3)
    if noise:
        image = image + np.random.default_rng(seed).normal(0, noise, image.shape)
    return np.clip(np.round(image), 0, 255).astype(np.uint8)


@pytest.fixture(scope="module")
def aruco8():
    return resolve_pad("aruco-8")


# --- rpy_deg ---------------------------------------------------------------------------------


def test_straight_down_image_top_to_pad_top_reads_zero():
    assert camera_rpy_deg(R_PAD_CAM_DOWN) == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)


@pytest.mark.parametrize("yaw, tilt_x, tilt_y", [(30, 0, 0), (-150, 0, 0), (0, 12, 0),
                                                 (0, 0, -9), (75, 14, -18), (200, -5, 7)])
def test_rpy_matches_look_down_pose(yaw, tilt_x, tilt_y):
    pose = look_down_pose(0.3, -0.2, 2.0, yaw, tilt_x, tilt_y)
    roll, pitch, got_yaw = camera_rpy_deg(pose.R_pad_cam)
    assert (roll, pitch) == pytest.approx((-tilt_y, tilt_x), abs=1e-9)
    assert math.remainder(got_yaw - yaw, 360) == pytest.approx(0, abs=1e-9)
    np.testing.assert_allclose(R_pad_cam_from_rpy_deg(roll, pitch, got_yaw), pose.R_pad_cam,
                               atol=1e-12)


def test_yaw_is_counter_clockwise_seen_from_above():
    # the image top (-y of the camera) turns from pad +y toward pad -x: counter-clockwise
    R = rot_z(math.radians(10)) @ R_PAD_CAM_DOWN
    image_top_in_pad = R @ np.array([0.0, -1.0, 0.0])
    assert image_top_in_pad[0] < 0 and camera_rpy_deg(R)[2] == pytest.approx(10)


def test_pitch_turns_the_view_toward_the_image_top():
    R = R_pad_cam_from_rpy_deg(0, 10, 0)
    optical_axis = R[:, 2]
    assert optical_axis[1] > 0  # looks ahead of the camera, toward pad +y (the image top)
    R = R_pad_cam_from_rpy_deg(10, 0, 0)
    assert (R @ np.array([1.0, 0.0, 0.0]))[2] < 0  # the image's right side goes down


# --- the pipeline ----------------------------------------------------------------------------


def test_calibrated_position_and_attitude(aruco8):
    pose = look_down_pose(0.1, -0.05, 1.2, 20, 12, -8)
    locator = Locator(aruco8, CAMERA)
    assert locator.estimator_name == "joint" and locator.calibrated
    r = locator.locate(Item("frame", _frame(aruco8, CAMERA, pose, noise=2.0, seed=1)))
    assert r.found and r.error is None and len(r.pose.marker_ids) >= 4
    # measured: 1 mm and 0.05 deg with noise sigma 2
    np.testing.assert_allclose(r.position_m, pose.t_pad_cam_m, atol=0.005)
    np.testing.assert_allclose(r.rpy_deg, (8.0, 12.0, 20.0), atol=0.3)


def test_uncalibrated_planar_path(aruco8):
    """No camera file: the planar estimator, its focal length from the homography. With a
    camera as it assumes (square pixels, centred principal point, no distortion) it finds the
    pose; measured within 1 mm and 0.1 deg here (the focal length is only as good as the
    perspective the markers show: with fewer, closer markers errors of centimetres)."""
    pose = look_down_pose(0.0, -0.4, 1.2, 20, 35, 0)
    locator = Locator(aruco8, None)
    assert locator.estimator_name == "planar" and not locator.calibrated
    r = locator.locate(Item("frame", _frame(aruco8, IDEAL, pose)))
    assert r.found and not r.calibrated
    assert any("uncalibrated" in note for note in r.pose.notes)
    np.testing.assert_allclose(r.position_m, pose.t_pad_cam_m, atol=0.01)
    np.testing.assert_allclose(r.rpy_deg, camera_rpy_deg(pose.R_pad_cam), atol=0.5)
    assert r.to_json()["calibrated"] is False


def test_squares_detector_through_the_pipeline():
    pad = resolve_pad("nested-squares")
    pose = look_down_pose(0.05, 0.02, 1.8, 33, 6, -4)
    r = Locator(pad, CAMERA, "squares", "joint").locate(
        Item("frame", _frame(pad, CAMERA, pose, noise=2.0)))
    assert r.found and r.detections[0].kind == "squares"
    np.testing.assert_allclose(r.position_m, pose.t_pad_cam_m, atol=0.01)
    np.testing.assert_allclose(r.rpy_deg[2], 33.0, atol=0.5)


def test_problems_per_item(aruco8):
    locator = Locator(aruco8, CAMERA, camera_label="cam.yaml")
    wrong_size = locator.locate(Item("big.png", np.zeros((720, 1280, 3), np.uint8)))
    assert not wrong_size.found
    assert wrong_size.error == "image is 1280x720 px but the camera file cam.yaml is for " \
                               "640x360 px"
    unread = locator.locate(Item("x.png", error="no such file"))
    assert unread.error == "no such file" and unread.size_px is None
    blank = locator.locate(Item("blank.png", np.full((360, 640, 3), 200, np.uint8)))
    assert not blank.found and blank.error is None and blank.reason == "no pad marker found"


def test_unknown_plugins_and_unusable_pads(aruco8):
    from vlcli.errors import InputError

    with pytest.raises(InputError, match="unknown detector 'nope'"):
        Locator(aruco8, CAMERA, "nope")
    with pytest.raises(InputError, match="needs a camera file"):
        Locator(aruco8, None, "aruco", "joint")
    with pytest.raises(InputError, match="no ArUco/AprilTag markers"):
        Locator(resolve_pad("nested-squares"), CAMERA, "aruco")


def test_exit_status():
    ok = Located("a", True)
    none = Located("b", False, reason="no pad marker found")
    bad = Located("c", False, error="no such file")
    assert exit_status([ok, ok]) == 0
    assert exit_status([ok, none]) == 1
    assert exit_status([none, bad, ok]) == 2
    assert exit_status([]) == 0


def test_json_object_fields(aruco8):
    pose = look_down_pose(0.0, 0.0, 1.0, -45, 5, 5)
    r = Locator(aruco8, CAMERA).locate(Item("f.png", _frame(aruco8, CAMERA, pose)))
    obj = json.loads(json.dumps(r.to_json()))
    for key in ("image", "found", "position_m", "rpy_deg", "marker_ids", "reprojection_px",
                "estimator"):
        assert key in obj
    assert obj["image"] == "f.png" and obj["found"] is True and obj["estimator"] == "joint"
    assert obj["position_m"] == pytest.approx(list(pose.t_pad_cam_m), abs=0.005)
    assert obj["rpy_deg"] == pytest.approx([-5.0, 5.0, -45.0], abs=0.3)
    assert sorted(obj["marker_ids"]) == sorted(d["id"] for d in obj["detections"])
    assert 0 <= obj["reprojection_px"] < 0.5
    assert obj["size_px"] == [640, 360]


def test_annotated_file_names():
    from pathlib import Path

    from vlcli.pipeline.annotate import output_path

    taken: set[str] = set()
    names = ["clip.mp4#3", "shot#1.png", "a/x.png", "b/x.png", "v#2.mkv#12"]
    assert [output_path(Path("out"), n, taken).name for n in names] == \
        ["clip_000003.png", "shot#1.png", "x.png", "x-2.png", "v#2_000012.png"]


# --- the validity gate: a pose is either consistent or refused (issue 8 item 1) ----------------


def _shot(target, pose, camera=CAMERA, noise=2.0, seed=0) -> np.ndarray:
    image = render(target, camera, pose, oversample=3)
    image = image + np.random.default_rng(seed).normal(0, noise, image.shape)
    return np.clip(np.round(image), 0, 255).astype(np.uint8)


def _moved(pad, **changes_by_id):
    """``pad`` with some markers changed: ``_moved(pad, m2=dict(size_m=0.08))``."""
    import dataclasses

    markers = tuple(dataclasses.replace(m, **changes_by_id.get(f"m{m.id}", {}))
                    for m in pad.markers)
    return dataclasses.replace(pad, markers=markers)


def test_a_charuco_board_is_not_the_pad(aruco8):
    """A ChArUco calibration board (DICT_6X6_250, ids 0-16) seen with --pad aruco-8: ids 1-7
    match, the layout does not. Before: found, ~70 px reprojection error."""
    from vlcli.pad.board import CHARUCO, Board

    board = PlanarTarget.from_board(Board(CHARUCO, 5, 7, 0.04, 0.02, "DICT_6X6_250"))
    pose = look_down_pose(0.0, 0.0, 0.45, yaw_deg=10.0, tilt_x_deg=12.0)
    r = Locator(aruco8, CAMERA).locate(Item("board.png", _shot(board, pose)))
    ids = sorted(d.marker_id for d in r.detections)
    assert len(ids) >= 3 and set(ids) <= {1, 2, 3, 4, 6, 7}
    assert not r.found and r.pose is None and r.error is None
    assert r.reason.startswith("no consistent pose: markers ")
    assert all(str(i) in r.reason for i in ids) and "px RMS" in r.reason
    assert sorted(r.rejected_ids) == ids
    assert exit_status([r]) == 1
    obj = r.to_json()
    assert obj["found"] is False and sorted(obj["rejected_ids"]) == ids


def test_a_marker_printed_at_the_wrong_size(aruco8):
    """Marker 2 printed 80 mm instead of 110 mm: rejected and named, the pose from the rest."""
    printed = _moved(aruco8, m2=dict(size_m=0.08))
    pose = look_down_pose(0.1, 0.0, 1.2, yaw_deg=20.0, tilt_x_deg=6.0)
    r = Locator(aruco8, CAMERA).locate(Item("f.png", _shot(PlanarTarget.from_pad(printed),
                                                            pose)))
    assert 2 in [d.marker_id for d in r.detections]
    assert r.found
    np.testing.assert_allclose(r.position_m, pose.t_pad_cam_m, atol=0.005)
    assert r.rejected_ids == (2,) and 2 not in r.pose.marker_ids
    assert any(n.startswith("marker 2 rejected") for n in r.pose.notes)
    assert r.to_json()["rejected_ids"] == [2]


def test_a_pad_file_that_does_not_match_the_print(aruco8):
    """The file has the outer markers turned 60 deg about the centre from where they are
    printed: they disagree with the centre pair and with one another."""
    turned = {}
    for m in aruco8.markers:
        if m.nested_in is None and m.id != 246:
            c, s = math.cos(math.radians(60)), math.sin(math.radians(60))
            x, y = m.center_m
            turned[f"m{m.id}"] = dict(center_m=(c * x - s * y, s * x + c * y))
    pad_file = _moved(aruco8, **turned)
    pose = look_down_pose(0.0, 0.0, 1.4, yaw_deg=-30.0, tilt_x_deg=5.0)
    r = Locator(pad_file, CAMERA).locate(Item("f.png", _shot(PlanarTarget.from_pad(aruco8),
                                                              pose)))
    outer = sorted(d.marker_id for d in r.detections if d.marker_id not in (164, 246))
    assert len(outer) >= 4
    if r.found:
        assert sorted(r.pose.marker_ids) == [164, 246] and sorted(r.rejected_ids) == outer
        e = r.position_m - pose.t_pad_cam_m
        assert e @ np.linalg.solve(r.pose.covariance[:3, :3], e) < 16.3  # chi2(3), p 0.001
    else:
        assert set(outer) <= set(r.rejected_ids) and "no consistent pose" in r.reason


def test_the_same_id_twice_in_view(aruco8):
    """A second, larger print of marker 3 beside the pad: the detector reports one marker 3
    (the larger); it disagrees with the pad and is rejected, the pose is the true one."""
    import dataclasses

    stray = dataclasses.replace(aruco8.marker(3), size_m=0.15, center_m=(-0.5, -0.5))
    printed = dataclasses.replace(aruco8, markers=(*aruco8.markers, stray),
                                  bounds_m=(-0.8, -0.8, 0.8, 0.8))
    pose = look_down_pose(-0.1, -0.1, 1.5, yaw_deg=0.0, tilt_x_deg=4.0)
    r = Locator(aruco8, CAMERA).locate(Item("f.png", _shot(PlanarTarget.from_pad(printed),
                                                            pose)))
    assert r.found
    np.testing.assert_allclose(r.position_m, pose.t_pad_cam_m, atol=0.005)
    assert r.rejected_ids == (3,) and 3 not in r.pose.marker_ids


def test_real_charuco_photos_refused_as_aruco8_located_as_their_board(realdata):
    """OpenCV's four real ChArUco photos (5x7 squares, 20 mm markers, DICT_6X6_250) with their
    published calibration: as aruco-8 (ids 1-7 match, nothing else) every one is refused
    (before: found, ~70 px reprojection error); with a pad made of the board's own markers every
    one is located from all 17 markers, none rejected (the gate passes real corner noise)."""
    import dataclasses

    import cv2

    from vlcli.pad.board import CHARUCO, Board

    folder = realdata / "opencv_charuco_calib"
    camera = load_camera(str(folder / "tutorial_camera_charuco.yml"))
    target = PlanarTarget.from_board(Board(CHARUCO, 5, 7, 0.04, 0.02, "DICT_6X6_250"))
    board_pad = dataclasses.replace(resolve_pad("aruco-8"), name="charuco", markers=target.markers,
                                    bounds_m=target.bounds_m)
    as_aruco8 = Locator(resolve_pad("aruco-8"), camera)
    as_board = Locator(board_pad, camera)
    for path in sorted(folder.glob("img_*.jpg")):
        item = Item(path.name, cv2.imread(str(path)))
        wrong = as_aruco8.locate(item)
        assert not wrong.found and "no consistent pose" in wrong.reason, path.name
        right = as_board.locate(item)
        assert right.found and right.rejected_ids == () and len(right.pose.marker_ids) == 17
        assert right.position_m[2] > 0.2
