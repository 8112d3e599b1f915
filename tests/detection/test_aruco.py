"""The aruco detector against exact renders: corners, ids, nested markers, small markers.

Tolerances are from measurement (docs/locate.md): on clean 640x360 renders every refined corner
of a marker 15 px wide or more is within ~0.2 px of its true position (0.35 px allowed), of a
smaller one within ~0.4 px (0.6 allowed); with noise sigma 3 and blur 1 px
within ~0.5 px on markers of 20 px and more (0.8 px allowed). aruco-8's 29 mm marker, whose
2 mm quiet zone is half a cell wide, is worse: up to 0.56 px clean (0.7 allowed) and ~1.2 px
with blur, which merges that quiet zone with the marker around it (1.5 allowed).
"""

from __future__ import annotations


import numpy as np
import pytest

from vlcli.camera import FISHEYE, CameraModel
from vlcli.pad import dictionaries
from vlcli.detection.aruco import (
    ArucoPadDetector,
    default_parameters,
    detect_pad_markers,
)
from vlcli.errors import InputError
from vlcli.geometry import look_down_pose
from vlcli.pad import Marker, Pad
from vlcli.pad.resolve import resolve_pad

CLEAN_TOL_PX = 0.35
NOISY_TOL_PX = 0.8
TIGHT_TOL_PX = 0.7  # a nested marker with a quiet zone of half a cell, clean (measured 0.56)
SMALL_TOL_PX = 0.6  # a marker under 15 px wide (under 2 px a cell), clean (measured 0.37)


def _bare_ids(image, pad) -> set[int]:
    import cv2

    detector = cv2.aruco.ArucoDetector(dictionaries.get(pad.dictionaries[0]),
                                       default_parameters())
    _, ids, _ = detector.detectMarkers(image)
    return set() if ids is None else {int(i) for i in ids.ravel()}


@pytest.mark.parametrize("pose", [look_down_pose(0.05, -0.1, 1.0, 30, 8, -5),
                                  look_down_pose(0.1, 0.1, 1.6, -120, 0, 15)],
                         ids=["1.0m", "1.6m"])
def test_corners_match_the_render(synth, aruco8, pose):
    cam = synth.camera()
    image = synth.frame(aruco8, cam, pose)
    detections = ArucoPadDetector(aruco8, cam).detect(image)
    in_view = {m.id for m in aruco8.markers if synth.whole_in_view(m, cam, pose)
               and m.size_m * cam.fx / pose.t_pad_cam_m[2] > 20}
    found = {d.marker_id for d in detections}
    assert in_view and in_view <= found
    for d in detections:
        marker = aruco8.marker(d.marker_id)
        assert d.kind == "aruco" and d.dictionary == "DICT_6X6_250"
        assert d.size_m == marker.size_m
        np.testing.assert_allclose(d.points_pad_m, marker.corners_pad_m())
        small = np.linalg.norm(d.corners_px[0] - d.corners_px[2]) / np.sqrt(2) < 15
        tol = TIGHT_TOL_PX if marker.nested_in is not None else \
            SMALL_TOL_PX if small else CLEAN_TOL_PX
        assert synth.corner_errors_px(d, cam, pose).max() < tol, d.marker_id


def test_corners_with_noise_and_blur(synth, aruco8):
    cam = synth.camera()
    pose = look_down_pose(0.1, 0.1, 1.6, -120, 0, 15)
    image = synth.frame(aruco8, cam, pose, noise=3.0, blur_px=1.0, seed=3)
    detections = ArucoPadDetector(aruco8, cam).detect(image)
    assert len(detections) >= 6
    for d in detections:
        tol = 1.5 if d.marker_id == 164 else NOISY_TOL_PX
        assert synth.corner_errors_px(d, cam, pose).max() < tol, d.marker_id


def test_refined_corners_beat_opencvs_contour_corners(synth, aruco8):
    """OpenCV's unrefined corners lie ~0.5 px inside the marker; the refinement removes that."""
    cam = synth.camera()
    pose = look_down_pose(0.0, 0.0, 1.6, 10, 5, 5)
    image = synth.frame(aruco8, cam, pose)
    raw = ArucoPadDetector(aruco8, cam, refine=False).detect(image)
    refined = ArucoPadDetector(aruco8, cam).detect(image)
    err_raw = np.concatenate([synth.corner_errors_px(d, cam, pose) for d in raw])
    err_refined = np.concatenate([synth.corner_errors_px(d, cam, pose) for d in refined])
    assert np.median(err_refined) < 0.5 * np.median(err_raw)


def test_nested_marker_found_with_its_outer_marker(synth, aruco8):
    cam = synth.camera()
    pose = look_down_pose(0.0, 0.0, 0.5, 10, 0, 0)
    image = synth.frame(aruco8, cam, pose)
    assert _bare_ids(image, aruco8) == {164}, "OpenCV alone should miss the outer marker here"
    detections = {d.marker_id: d for d in ArucoPadDetector(aruco8, cam).detect(image)}
    assert set(detections) == {164, 246}
    for d in detections.values():
        assert synth.corner_errors_px(d, cam, pose).max() < CLEAN_TOL_PX


def test_nested_marker_with_noise_and_blur(synth, aruco8):
    cam = synth.camera()
    pose = look_down_pose(0.0, 0.03, 0.45, 75, 5, 5)
    image = synth.frame(aruco8, cam, pose, noise=3.0, blur_px=1.0, seed=5)
    detections = {d.marker_id: d for d in ArucoPadDetector(aruco8, cam).detect(image)}
    assert set(detections) == {164, 246}
    assert synth.corner_errors_px(detections[246], cam, pose).max() < NOISY_TOL_PX
    assert synth.corner_errors_px(detections[164], cam, pose).max() < 1.5


def test_recursively_nested_pad(synth):
    pad = resolve_pad("aruco-nested")
    cam = synth.camera()
    for height_m, expected in ((0.35, {55, 164}), (2.0, {5, 21})):
        pose = look_down_pose(0.0, 0.0, height_m, 20, 0, 0)
        image = synth.frame(pad, cam, pose)
        found = {d.marker_id: d for d in ArucoPadDetector(pad, cam).detect(image)}
        assert expected <= set(found)
        for d in found.values():
            tol = TIGHT_TOL_PX if d.marker_id in (55, 164) else CLEAN_TOL_PX
            assert synth.corner_errors_px(d, cam, pose).max() < tol, d.marker_id


def test_marker_filling_its_sheet_is_found(synth):
    """aruco-nested's 1 m marker from 8 m, its sheet ending 2 px outside it."""
    pad = resolve_pad("aruco-nested")
    cam = synth.camera(1280, 720)
    pose = look_down_pose(0.0, 0.0, 8.0, 20, 5, 0)
    found = {d.marker_id: d for d in ArucoPadDetector(pad, cam).detect(
        synth.frame(pad, cam, pose, mode="fast"))}
    assert set(found) == {5, 21}
    assert synth.corner_errors_px(found[5], cam, pose).max() < CLEAN_TOL_PX


WIDE_LENSES = {  # the synthetic camera's strong barrel and fisheye lenses (tests/synth), at 640x480
    "strong": CameraModel(240, 180, 200.0, 200.0, 121.3, 88.2, (-0.35, 0.12, 0.001, -0.001, 0.0),
                          name="strong").scaled(640, 480),
    "fisheye": CameraModel(240, 180, 130.0, 130.0, 120.4, 89.6, (0.05, -0.01, 0.002, -0.001),
                           FISHEYE, name="fisheye").scaled(640, 480),
}


@pytest.mark.parametrize("lens", WIDE_LENSES)
def test_corners_under_strong_distortion(synth, lens):
    """Edges are fitted where they are straight, on undistorted points: a 200 mm marker seen
    40-160 px wide anywhere in a wide lens's image has its corners within 0.35 px of the
    truth (measured 0.13 px), where lines fitted in distorted pixels put them up to ~1.6 px off
    (and the camera model is what makes the difference)."""
    pad = resolve_pad("aruco-single")
    cam = WIDE_LENSES[lens]
    worst, worst_without = 0.0, 0.0
    for height_m in (0.6, 0.9, 1.3):
        for reach in (0.0, 0.25, 0.45, 0.65):
            pose = look_down_pose(reach * height_m, 0.6 * reach * height_m, height_m, 25, 0, 0)
            if not synth.whole_in_view(pad.markers[0], cam, pose):
                continue
            image = synth.frame(pad, cam, pose)
            (d,) = ArucoPadDetector(pad, cam).detect(image)
            worst = max(worst, synth.corner_errors_px(d, cam, pose).max())
            (plain,) = ArucoPadDetector(pad).detect(image)
            worst_without = max(worst_without, synth.corner_errors_px(plain, cam, pose).max())
    assert worst < CLEAN_TOL_PX
    assert worst_without > 2 * CLEAN_TOL_PX  # the lens does bend these edges that much


# Nesting levels of aruco-nested (host, nested) and the heights where the nested marker
# decodes while the host can be whole in view (seed 002's camera, 1280x720).
HAND_OVER_M = {(5, 21): (2.6, 13.0), (21, 55): (0.6, 3.2), (55, 164): (0.15, 0.8)}


@pytest.mark.parametrize("mode, levels", [("area", lv) for lv in HAND_OVER_M]
                         + [("exact", (5, 21))], ids=lambda v: v if isinstance(v, str)
                         else f"{v[0]}-{v[1]}")
def test_host_found_across_each_hand_over(synth, levels, mode):
    """Whenever the nested marker is found and its host is whole in view, the host is found
    too, at every height of each level's hand-over, with area-sampled renders (as a sensor
    integrates) as well as the tests' usual 3x3 ones. Before the second pass dropped OpenCV's
    distance-to-border check on its crops, 1 m marker 5 was missed in 2-3 of these 28 views
    (4.9-8.8 m)."""
    import math

    pad = resolve_pad("aruco-nested")
    cam = synth.camera(1280, 720)
    detector = ArucoPadDetector(pad, cam)
    host, nested = levels
    lo, hi = HAND_OVER_M[levels]
    rng = np.random.default_rng(host)
    checked = 0
    for _ in range(40):
        height_m = math.exp(rng.uniform(math.log(lo), math.log(hi)))
        pose = look_down_pose(rng.uniform(-0.3, 0.3) * height_m, rng.uniform(-0.2, 0.2) * height_m,
                              height_m, rng.uniform(0, 360), *rng.uniform(-14, 14, 2))
        if not synth.whole_in_view(pad.marker(host), cam, pose):
            continue
        found = {d.marker_id: d for d in detector.detect(
            synth.frame(pad, cam, pose, noise=3.0, seed=checked, mode=mode))}
        if nested in found:
            checked += 1
            assert host in found, f"host {host} missed at {height_m:.2f} m"
            assert synth.corner_errors_px(found[host], cam, pose).max() < NOISY_TOL_PX
    assert checked >= 20


@pytest.mark.parametrize("height_m", [9.0, 12.0])
def test_host_found_from_9_and_12_m(synth, height_m):
    """Straight down over aruco-nested, area-sampled, at every yaw: the 1 m marker with its
    241.7 mm nested one (18-25 px); before, at 9 m and yaw 40 deg, only the nested one."""
    pad = resolve_pad("aruco-nested")
    cam = synth.camera(1280, 720)
    detector = ArucoPadDetector(pad, cam)
    for yaw_deg in range(0, 90, 10):
        pose = look_down_pose(0.0, 0.0, height_m, yaw_deg, 0, 0)
        found = {d.marker_id: d for d in detector.detect(synth.frame(pad, cam, pose,
                                                                     mode="area"))}
        assert set(found) == {5, 21}, yaw_deg
        assert synth.corner_errors_px(found[5], cam, pose).max() < CLEAN_TOL_PX


def test_only_pad_ids_are_accepted(synth):
    """A marker printed beside the pad but not on it is ignored (also by the small-marker
    reader, even though it looks just like the pad's own markers)."""
    on_pad = Marker(1, 0.15, (-0.15, 0.0), "DICT_6X6_250")
    stranger = Marker(42, 0.15, (0.15, 0.0), "DICT_6X6_250")
    printed = Pad("printed", markers=(on_pad, stranger), bounds_m=(-0.3, -0.15, 0.3, 0.15))
    pad = Pad("pad", markers=(on_pad,), bounds_m=printed.bounds_m)
    cam = synth.camera()
    for height_m in (0.6, 3.5):  # big markers, and ~19 px ones read by the small-marker reader
        pose = look_down_pose(0.0, 0.0, height_m, 15, 0, 0)
        image = synth.frame(printed, cam, pose, noise=3.0, blur_px=1.0, seed=7)
        assert {d.marker_id for d in ArucoPadDetector(printed, cam).detect(image)} == {1, 42}
        assert [d.marker_id for d in ArucoPadDetector(pad, cam).detect(image)] == [1]


def test_small_far_markers_are_read(synth, aruco8):
    """At 7.5 m seed 002's 1280x720 camera sees the 135 mm marker ~16 px wide."""
    cam = synth.camera(1280, 720)
    pose = look_down_pose(0.0, 0.0, 7.5, 40, 10, -10)
    image = synth.frame(aruco8, cam, pose, noise=3.0, blur_px=1.0, seed=11, mode="fast")
    without = {d.marker_id for d in ArucoPadDetector(aruco8, cam, read_small=False).detect(image)}
    detections = ArucoPadDetector(aruco8, cam).detect(image)
    found = {d.marker_id for d in detections}
    assert {1, 246} <= found and len(found) > len(without)
    for d in detections:
        assert synth.corner_errors_px(d, cam, pose).max() < 1.0, d.marker_id


def test_apriltag_dictionary(synth):
    pad = resolve_pad("apriltag-single")
    cam = synth.camera()
    pose = look_down_pose(0.02, -0.03, 0.9, -35, 10, 0)
    (d,) = ArucoPadDetector(pad, cam).detect(synth.frame(pad, cam, pose))
    assert d.marker_id == 0 and d.dictionary == "DICT_APRILTAG_36H11"
    assert synth.corner_errors_px(d, cam, pose).max() < CLEAN_TOL_PX


def test_colour_and_grey_images_give_the_same_corners(synth, aruco8):
    import cv2

    cam = synth.camera()
    grey = synth.frame(aruco8, cam, look_down_pose(0.0, 0.0, 1.2, 0, 0, 0))
    detector = ArucoPadDetector(aruco8, cam)
    a = {d.marker_id: d.corners_px for d in detector.detect(grey)}
    b = {d.marker_id: d.corners_px for d in detector.detect(cv2.cvtColor(grey, cv2.COLOR_GRAY2BGR))}
    assert a.keys() == b.keys() and a
    for k in a:
        np.testing.assert_allclose(a[k], b[k], atol=1e-9)


def test_blank_image_gives_nothing(aruco8):
    assert ArucoPadDetector(aruco8).detect(np.full((360, 640), 200, np.uint8)) == []


def test_pad_without_markers_is_refused():
    with pytest.raises(InputError, match="no ArUco/AprilTag markers"):
        ArucoPadDetector(resolve_pad("nested-squares"))


def test_detect_pad_markers_still_works(synth, aruco8):
    cam = synth.camera()
    pose = look_down_pose(0.0, 0.0, 0.5, 10, 0, 0)
    hits = detect_pad_markers(synth.frame(aruco8, cam, pose), aruco8)
    assert {h.marker.id for h in hits} == {164, 246}


@pytest.mark.parametrize("photo", ["33369213973_9d9bb4cc96_c", "34085369442_304b6bafd9_c",
                                   "34139872896_defdb2f8d9_c"])
def test_real_photos_match_the_reference_detector(photo, realdata):
    """NASA photos with many tag36h11 id-0 tags: the tag found (a pad holds each id once) is
    one the AprilTag library found, corners within 0.75 px (measured 0.4-0.63 px; the library's
    own corners are not exact either). Its corners put pixel centres at +0.5, ours at 0."""
    import re

    import cv2

    folder = realdata / "apriltag_nasa"
    refs = [np.array([float(v) for v in re.findall(r"[-\d.]+", line)[1:]]).reshape(4, 2) - 0.5
            for line in (folder / f"{photo}.txt").read_text().splitlines() if line.strip()]
    pad = Pad("tag", markers=(Marker(0, 0.16, (0.0, 0.0), "DICT_APRILTAG_36H11"),))
    (d,) = ArucoPadDetector(pad).detect(cv2.imread(str(folder / f"{photo}.jpg")))
    error = min(np.abs(np.roll(q[::s], k, axis=0) - d.corners_px).max()
                for q in refs for k in range(4) for s in (1, -1))
    assert error < 0.75
