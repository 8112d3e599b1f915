"""The renderer against ground truth: a brute-force ray trace, exact edge positions, and
markers found where :func:`project` puts them."""

import numpy as np
import pytest

from vlcli.pad.board import make_board
from vlcli.geometry import look_down_pose
from vlcli.detection.aruco import detect_pad_markers
from vlcli.pad.drawing import BLACK, Polygon
from vlcli.pad.resolve import resolve_pad
from vlcli.synth import PlanarTarget, project
from vlcli.synth.effects import quantize
from vlcli.synth.render import render, sample_offsets

TARGETS = {
    "aruco-8": lambda: PlanarTarget.from_pad(resolve_pad("aruco-8")),
    "nested-squares": lambda: PlanarTarget.from_pad(resolve_pad("nested-squares")),
    "charuco": lambda: PlanarTarget.from_board(make_board("charuco", "5x4", "40mm", "30mm")),
}
POSES = {  # a tilted close-up of the centre; a steep oblique view, in units of the target size
    "close": lambda size_m: look_down_pose(0.013, -0.021, 0.35, 23, 12, -7),
    "oblique": lambda size_m: look_down_pose(0.18 * size_m, -0.21 * size_m, 0.63 * size_m, 140,
                                             35, 10),
}


def pose_for(pose_name: str, target: PlanarTarget):
    xmin, ymin, xmax, ymax = target.bounds_m
    return POSES[pose_name](max(xmax - xmin, ymax - ymin))


@pytest.mark.parametrize("camera_name", ["pinhole", "strong", "fisheye"])
@pytest.mark.parametrize("target_name", TARGETS)
@pytest.mark.parametrize("pose_name", POSES)
def test_exact_mode_is_the_brute_force_ray_trace(camera_name, target_name, pose_name, cameras,
                                                 reference):
    camera, target = cameras[camera_name], TARGETS[target_name]()
    pose = pose_for(pose_name, target)
    image = render(target, camera, pose, oversample=3)
    expected = reference(target, camera, pose, sample_offsets(3))
    # Identical but where a sample lies within ~1e-7 px of an edge (none expected here).
    assert np.abs(image - expected).max() < 1e-3
    assert image.std() > 20  # the view did contain the target


@pytest.mark.parametrize("camera_name", ["pinhole", "strong", "fisheye"])
def test_fast_mode_is_the_same_samples(camera_name, cameras, reference):
    camera, target = cameras[camera_name], TARGETS["aruco-8"]()
    pose = pose_for("close", target)
    image = render(target, camera, pose, oversample=3, mode="fast")
    diff = np.abs(image - reference(target, camera, pose, sample_offsets(3)))
    # Fast mode decides samples by the outline polygon through projected vertices instead
    # of tracing them: a sample within ~1e-3 px of an edge may flip (one flip = 255 / 9).
    assert (diff > 0.01).mean() < 0.001
    assert diff.max() <= 2 * 255 / 9 + 0.01
    assert image.std() > 20


def left_edge_px(row: np.ndarray) -> float:
    """Where a light-to-dark edge lies along a row that starts light: a box-filtered image
    holds the light length exactly, so the edge is at -0.5 + sum(lightness) up to it."""
    dark = int(np.argmax(row < 128)) + 3
    return -0.5 + float(np.sum(row[:dark]) / 255)


@pytest.mark.parametrize("mode", ["exact", "fast"])
@pytest.mark.parametrize("k", [3, 8])
def test_edges_sit_where_projected_to_the_sampling_resolution(cameras, mode, k):
    # Straight down at a black square: its left edge runs along a pixel column, the worst
    # case for a k x k grid of samples, which places it to 1/(2k) px.
    camera = cameras["pinhole"]
    square = np.array([[-0.1, 0.1], [0.1, 0.1], [0.1, -0.1], [-0.1, -0.1]])
    target = PlanarTarget((Polygon(square, BLACK),), (-0.4, -0.4, 0.4, 0.4))
    errors = []
    for x_m in np.linspace(0.0, 0.003, 11):  # the edge at many sub-pixel phases
        pose = look_down_pose(x_m, 0.0, 0.6)
        image = render(target, camera, pose, oversample=k, mode=mode)
        truth = project(np.array([[-0.1, 0.0, 0.0]]), camera, pose)[0, 0]
        errors.append(left_edge_px(image[90]) - truth)
    assert np.abs(errors).max() <= 1 / (2 * k) + 1e-4
    assert np.abs(errors).max() > 1 / (8 * k)  # the sampling does show


def test_clean_render_markers_detected_where_projected(cameras):
    """A large marker, clean and finely sampled: the detector's corners agree with
    :func:`project` to its own accuracy (measured 0.06 px max with vl's detector)."""
    camera = cameras["pinhole"]
    pad = resolve_pad("aruco-single")
    target = PlanarTarget.from_pad(pad)
    rng = np.random.default_rng(5)
    errors = []
    for _ in range(3):
        pose = look_down_pose(*rng.uniform(-0.02, 0.02, 2), rng.uniform(0.45, 0.55),
                              rng.uniform(-180, 180), *rng.uniform(-8, 8, 2))
        hits = detect_pad_markers(quantize(render(target, camera, pose, oversample=6)), pad)
        assert [h.marker.id for h in hits] == [0]
        errors.append(np.abs(hits[0].corners_px - project(pad.markers[0].corners_pad_m(),
                                                          camera, pose)).max())
    assert max(errors) < 0.12


@pytest.mark.parametrize("camera_name", ["strong", "fisheye"])
def test_distorted_corners_follow_the_lens_not_the_pinhole(camera_name, cameras):
    import cv2

    camera = cameras[camera_name]
    target = PlanarTarget.from_board(make_board("chessboard", "4x3", "25mm"))
    x_m, y_m = {"strong": (-0.1, 0.07), "fisheye": (-0.13, 0.09)}[camera_name]
    pose = look_down_pose(x_m, y_m, 0.3, 15, 4, -3)  # the board near an image corner
    image = render(target, camera, pose, oversample=6)
    truth = project(target.points_m, camera, pose)
    pin = pose.pad_to_cam(target.points_m) @ camera.K.T
    pinhole = pin[:, :2] / pin[:, 2:]
    assert np.abs(pinhole - truth).max() > 8  # the lens moves these corners a lot
    start = np.rint(truth).astype(np.float32).reshape(-1, 1, 2)
    found = cv2.cornerSubPix(cv2.GaussianBlur(image, (0, 0), 1.5), start, (4, 4), (-1, -1),
                             (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 100, 1e-6))
    assert np.abs(found.reshape(-1, 2) - truth).max() < 0.1  # measured: 0.06
    # The marker detector fits straight edges, so under this much distortion it is off by
    # ~1 px, still far closer to the distorted projection than to the pinhole one.
    pad = resolve_pad("aruco-single")
    marker_pose = look_down_pose(0.1, -0.08, 0.5, 10, 0, 0)
    hits = detect_pad_markers(quantize(render(PlanarTarget.from_pad(pad), camera, marker_pose)),
                              pad)
    corners = pad.markers[0].corners_pad_m()
    true_px = project(corners, camera, marker_pose)
    pin = marker_pose.pad_to_cam(corners) @ camera.K.T
    assert len(hits) == 1
    err_lens = np.abs(hits[0].corners_px - true_px).max()
    err_pinhole = np.abs(hits[0].corners_px - pin[:, :2] / pin[:, 2:]).max()
    assert err_lens < 2.5 and err_pinhole > 3 * err_lens


def test_nested_markers_all_found_at_their_projection(cameras):
    camera = cameras["pinhole"].scaled(480, 360)
    pad = resolve_pad("aruco-nested")
    pose = look_down_pose(0.004, -0.003, 0.45, 30, 3, -2)
    hits = {h.marker.id: h for h in detect_pad_markers(
        quantize(render(PlanarTarget.from_pad(pad), camera, pose, oversample=4)), pad)}
    assert {21, 55} <= set(hits)
    for marker_id in (21, 55):
        truth = project(hits[marker_id].marker.corners_pad_m(), camera, pose)
        assert np.abs(hits[marker_id].corners_px - truth).max() < 0.3


def test_background_image_shows_off_the_sheet_only(cameras):
    camera = cameras["pinhole"]
    target = TARGETS["nested-squares"]()
    pose = look_down_pose(0.3, 0.2, 1.2, 10)  # the sheet's corner in view
    floor = np.random.default_rng(0).uniform(0, 255, (camera.height_px, camera.width_px))
    plain = render(target, camera, pose, background=0.0)
    textured = render(target, camera, pose, background=floor)
    grey = render(target, camera, pose, background=floor.mean())
    off_sheet = render(PlanarTarget((), target.bounds_m), camera, pose, background=0.0) == 0
    assert 0.1 < off_sheet.mean() < 0.9
    assert np.allclose(textured[off_sheet], floor[off_sheet], atol=1e-3)
    on_sheet = render(PlanarTarget((), target.bounds_m), camera, pose, background=0.0) == 255
    assert np.allclose(textured[on_sheet], plain[on_sheet])
    assert not np.allclose(textured, grey)
    # fast mode mixes the floor in the same way
    fast = render(target, camera, pose, background=floor, mode="fast")
    assert np.allclose(fast[off_sheet], floor[off_sheet], atol=0.01)


def test_pad_partly_out_of_view_renders_what_is_seen(cameras, reference):
    camera = cameras["strong"]
    target = TARGETS["aruco-8"]()
    pose = look_down_pose(0.62, -0.55, 0.7, 35, -10, 20)  # the ring's edge crosses the image
    image = render(target, camera, pose)
    assert np.abs(image - reference(target, camera, pose, sample_offsets(3))).max() < 1e-3
    assert (image > 250).mean() > 0.05 and (image < 100).mean() > 0.05


def test_camera_looking_away_sees_only_background(cameras):
    pose = look_down_pose(0, 0, 1.0, 0, 120, 0)  # tilted past the horizon
    image = render(TARGETS["aruco-8"](), cameras["pinhole"], pose, background=77.0)
    assert np.all(image == 77.0)


def test_unknown_mode_is_refused(cameras):
    with pytest.raises(ValueError, match="mode"):
        render(TARGETS["aruco-8"](), cameras["pinhole"], look_down_pose(), mode="quick")


@pytest.mark.parametrize("camera_name", ["pinhole", "strong"])
def test_area_sampling_is_the_render_at_4x_averaged_down(camera_name, cameras):
    """Area sampling as a sensor integrates (issue 8: 4x4 supersampling, then cv2.INTER_AREA)
    is ``oversample=4``: the same image as a point-sampled render at 4 times the resolution
    averaged down, but where one of the 16 samples lies within ~1e-3 px of an edge."""
    import cv2

    camera, target = cameras[camera_name], TARGETS["aruco-8"]()
    pose = pose_for("close", target)
    fine_camera = camera.scaled(4 * camera.width_px, 4 * camera.height_px)
    fine = render(target, fine_camera, pose, oversample=1, mode="exact")
    expected = cv2.resize(fine, camera.size, interpolation=cv2.INTER_AREA)
    for mode in ("fast", "exact"):
        diff = np.abs(render(target, camera, pose, oversample=4, mode=mode) - expected)
        assert (diff > 0.01).mean() < 0.002, mode
        assert diff.max() <= 2 * 255 / 16 + 0.01, mode
