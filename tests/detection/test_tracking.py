"""Tracking (vlcli.detection.tracking): regions predicted from the frames before, against the
whole-image search on the same frames."""

from __future__ import annotations

import functools

import numpy as np

from tests.detection.conftest import camera
from vlcli.detection.aruco import ArucoPadDetector
from vlcli.detection.tracking import FULL_EVERY
from vlcli.pad import dictionaries
from vlcli.pad.resolve import resolve_pad
from vlcli.pipeline.pipeline import Pipeline
from vlcli.synth.effects import add_noise, gaussian_blur, quantize
from vlcli.synth.poses import descent_poses
from vlcli.synth.render import render
from vlcli.synth.target import PlanarTarget
from vlcli.types import DetectionHint, Frame

N = 36  # frames of the descent, 20 m -> 0.2 m


@functools.cache
def _descent():
    """A descent of aruco-nested (20 m -> 0.2 m, swaying, rolling and pitching), 640x360."""
    pad, cam = resolve_pad("aruco-nested"), camera()
    target = PlanarTarget.from_pad(pad)
    frames = []
    poses = descent_poses(N, seed=3, rate_hz=30.0)
    for i, (t_s, pose) in enumerate(poses):
        image = gaussian_blur(render(target, cam, pose, oversample=2, mode="fast"), 1.0)
        frames.append(Frame(quantize(add_noise(image, np.random.default_rng(i), 3.0)), t_s, i))
    return pad, cam, frames, [p for _, p in poses]


def _ids(detections):
    return {d.marker_id for d in detections}


def test_tracking_keeps_every_marker_through_a_descent():
    pad, cam, frames, poses = _descent()
    full = Pipeline.from_plugins(pad, cam)
    tracked = Pipeline.from_plugins(pad, cam, tracking=True)
    regions = 0
    for frame in frames:
        want = _ids(full.measure(frame).detections)
        got = _ids(tracked.measure(frame).detections)
        assert want, f"frame {frame.index}: the whole-image search finds nothing"
        assert got == want, f"frame {frame.index}"
        regions += tracked.tracker.reason == "tracking"
    # most frames were searched in regions only, not whole
    assert regions >= N // 2
    assert {5, 21, 55, 164} <= set().union(*(_ids(full.measure(f).detections) for f in frames))


def test_results_equal_the_whole_image_search_where_both_find_a_marker():
    """Bit for bit (assert_array_equal, no tolerance: both searches hand the same OpenCV
    corners to the same refinement, so anything but identity is a bug), with every region
    searched at full resolution, at 1/2 and at 1/4 (a marker found downscaled is found again
    at full resolution just around it), and with the tracker's own hints."""
    pad, cam, frames, poses = _descent()
    detector = ArucoPadDetector(pad, cam)
    tracked = Pipeline.from_plugins(pad, cam, tracking=True)
    compared = {1: 0, 2: 0, 4: 0, "tracked": 0}
    for frame in frames:
        hint = tracked.tracker.hint(frame.t_capture_s, cam.size)
        whole = {d.marker_id: d.corners_px for d in detector.detect(frame.image)}
        if hint is not None:
            for scale in (1, 2, 4):
                forced = DetectionHint(hint.regions_px, (scale,) * len(hint.scales),
                                       hint.tracked)
                for d in detector.detect(frame.image, forced):
                    if d.marker_id in whole:
                        np.testing.assert_array_equal(d.corners_px, whole[d.marker_id],
                                                      f"frame {frame.index}, 1/{scale}")
                        compared[scale] += 1
        found = detector.detect(frame.image, hint) if hint is not None else \
            detector.detect(frame.image)
        if hint is not None and tracked.tracker.search_whole(found):
            found = detector.detect(frame.image)
            hint = None
        if hint is not None:
            for d in found:
                np.testing.assert_array_equal(d.corners_px, whole[d.marker_id])
                compared["tracked"] += 1
        tracked.tracker.update(found, frame.t_capture_s, hint is None)
    # (at 1/4, the smaller markers are too small to be found)
    assert compared[1] >= N and compared["tracked"] >= N, compared
    assert compared[2] >= N // 2 and compared[4] >= N // 4, compared


def _marker(id_: int, side_px: int) -> np.ndarray:
    import cv2

    cells = cv2.aruco.generateImageMarker(dictionaries.get("6x6_250"), id_, 8 * 10)
    white = np.full((100, 100), 255, np.uint8)
    white[10:90, 10:90] = cells
    return cv2.resize(white, (side_px, side_px), interpolation=cv2.INTER_AREA)


def _scene(markers: list[tuple[int, int, int, int]]) -> np.ndarray:
    """A grey 640x360 frame with ArUco markers (id, x, y, side px) pasted in, blurred."""
    import cv2

    image = np.full((360, 640), 110, np.uint8)
    for id_, x, y, side in markers:
        image[y:y + side, x:x + side] = _marker(id_, side)
    return cv2.GaussianBlur(image, (0, 0), 0.8)


def test_a_marker_appearing_outside_the_regions_is_found_within_n_frames():
    """aruco-8's markers 1 and 2, marker 2 pasted far from where the layout puts it beside 1:
    no region covers it, the next whole-image search (every FULL_EVERY frames) finds it."""
    pad = resolve_pad("aruco-8")
    pipeline = Pipeline.from_plugins(pad, camera(), tracking=True)
    appear = 3
    found_at = None
    for i in range(appear + FULL_EVERY + 1):
        scene = [(1, 300 + i, 150, 90)] + ([(2, 20, 20, 80)] if i >= appear else [])
        ids = _ids(pipeline.measure(Frame(_scene(scene), i / 30, i)).detections)
        assert 1 in ids
        if 2 in ids:
            found_at = i
            break
    assert found_at is not None, "marker 2 never found"
    assert appear < found_at <= appear + FULL_EVERY, found_at  # not at once: outside the regions


def test_a_lost_pad_is_searched_in_the_whole_image_at_once():
    pad = resolve_pad("aruco-8")
    pipeline = Pipeline.from_plugins(pad, camera(), tracking=True)
    for i in range(4):
        pipeline.measure(Frame(_scene([(1, 100 + 2 * i, 100, 90)]), i / 30, i))
    assert pipeline.tracker.reason == "tracking"
    before = pipeline.tracker.full_searches
    jumped = pipeline.measure(Frame(_scene([(1, 500, 230, 90)]), 4 / 30, 4))
    assert _ids(jumped.detections) == {1}  # found in the same frame
    assert pipeline.tracker.full_searches == before + 1
    assert pipeline.tracker.reason == "nothing in the regions"


def test_tracking_is_off_for_a_detector_without_hints_and_for_locate():
    pad, cam, frames, poses = _descent()
    assert Pipeline.from_plugins(pad, cam).tracker is None
    squares = resolve_pad("nested-squares")
    assert Pipeline.from_plugins(squares, cam, detector="squares", tracking=True).tracker is None
    assert Pipeline.from_plugins(pad, cam, tracking=True).tracker is not None


def test_the_prediction_follows_the_camera_rotation_between_frames():
    """The vehicle turns between two frames (no image motion before): each marker is predicted
    where the turned camera sees it, exactly (a pure rotation moves pixels without depth)."""
    from vlcli.detection.tracking import Tracker
    from vlcli.geometry import CameraPose, look_down_pose, rot_x, rot_y
    from vlcli.synth.render import project
    from vlcli.types import Detection

    pad, cam = resolve_pad("aruco-nested"), camera()
    marker = pad.marker(5)
    before = look_down_pose(0.3, -0.2, 6.0, 30.0, 2.0, -1.0)
    after = CameraPose(before.R_pad_cam @ rot_x(np.radians(3.0)) @ rot_y(np.radians(-2.0)),
                       before.t_pad_cam_m)
    R_ned_pad = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
    tracker = Tracker(pad, cam)
    seen = Detection(5, project(marker.corners_pad_m(), cam, before), marker.corners_pad_m(),
                     marker.size_m, dictionary=marker.dictionary)
    tracker.update([seen], 0.0, True, R_ned_pad @ before.R_pad_cam)
    assert tracker.hint(1 / 30, cam.size, R_ned_pad @ after.R_pad_cam) is not None
    corners, _ = tracker.predicted[(marker.dictionary, 5)]
    truth = project(marker.corners_pad_m(), cam, after)
    assert np.abs(corners - truth).max() < 1e-6
    assert np.abs(seen.corners_px - truth).max() > 10  # the turn moved it that much
    # without the attitude it is predicted where it was
    tracker = Tracker(pad, cam)
    tracker.update([seen], 0.0, True)
    tracker.hint(1 / 30, cam.size)
    np.testing.assert_array_equal(tracker.predicted[(marker.dictionary, 5)][0], seen.corners_px)


def test_an_attitude_of_nan_predicts_nothing_wrong():
    """Telemetry with NaN in it must not turn the prediction into NaN boxes."""
    from vlcli.detection.tracking import Tracker
    from vlcli.types import Detection

    pad, cam = resolve_pad("aruco-8"), camera()
    marker = pad.marker(1)
    corners = np.array([[100.0, 100.0], [190.0, 100.0], [190.0, 190.0], [100.0, 190.0]])
    tracker = Tracker(pad, cam)
    tracker.update([Detection(1, corners, marker.corners_pad_m(), marker.size_m,
                              dictionary=marker.dictionary)], 0.0, True, np.eye(3))
    hint = tracker.hint(1 / 30, cam.size, np.full((3, 3), np.nan))
    assert hint is not None and np.isfinite(np.array(hint.regions_px)).all()



def test_outer_markers_are_the_whole_image_search_s_at_1280x720():
    """At 1280x720 from 3.6 to 2.7 m, aruco-nested's 1 m marker is 240-350 px wide. Tracking
    looks for it in a box around its own track's prediction at full resolution; a new track
    (or a box that misses it) looks around where its nested marker puts it at 1/4 and finds
    it again at full resolution: both give the whole-image search's corners, bit for bit."""
    pad = resolve_pad("aruco-nested")
    cam = camera().scaled(1280, 720)
    target = PlanarTarget.from_pad(pad)
    poses = descent_poses(90, seed=1)[31:40]  # bench/tracking.py's descent
    detector = ArucoPadDetector(pad, cam)
    tracked = Pipeline.from_plugins(pad, cam, tracking=True)
    key = (pad.marker(5).dictionary, 5)
    boxed = quartered = 0
    for i, (t_s, pose) in enumerate(poses):
        image = gaussian_blur(render(target, cam, pose, oversample=2, mode="fast"), 1.0)
        frame = Frame(quantize(add_noise(image, np.random.default_rng(i), 3.0)), t_s, i)
        whole = {d.marker_id: d.corners_px for d in detector.detect(frame.image)}
        hint = tracked.tracker.hint(t_s, cam.size)
        if hint is not None and key in hint.tracked:
            boxed += dict(zip(hint.tracked, hint.scales))[key] == 1  # its motion measured
            quarter = DetectionHint(hint.regions_px, tuple(
                4 if k == key else s for k, s in zip(hint.tracked, hint.scales)), hint.tracked)
            d = next(d for d in detector.detect(frame.image, quarter) if d.marker_id == 5)
            np.testing.assert_array_equal(d.corners_px, whole[5])
            quartered += 1
        got = detector.detect(frame.image, hint) if hint is not None else \
            detector.detect(frame.image)
        if hint is not None and tracked.tracker.search_whole(got):
            got, hint = detector.detect(frame.image), None
        tracked.tracker.update(got, t_s, hint is None)
        assert _ids(got) == set(whole), f"frame {i}"
        for d in got:
            np.testing.assert_array_equal(d.corners_px, whole[d.marker_id])
    assert boxed >= 4 and quartered >= 5, (boxed, quartered)


def test_region_scales_are_powers_of_two():
    """A hint's scale of 3 is searched at 1/2 (the pyramid halves), the box a multiple of 2."""
    from vlcli.detection.aruco import merge_regions

    boxes, scales = merge_regions(DetectionHint(((10, 10, 111, 60), (0, 0, 9, 9)), (3, 1)),
                                  640, 360)
    assert scales == [2, 1]
    assert boxes[0] == (10, 10, 110, 60) and boxes[1] == (0, 0, 9, 9)
