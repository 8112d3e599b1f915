"""The imperfect world's geometry and light, each checked against its exact truth."""

import dataclasses
import math

import numpy as np
import pytest

from vlcli.camera.file import load_camera
from vlcli.geometry import look_down_pose
from vlcli.pad.resolve import resolve_pad
from vlcli.synth import Effects, SyntheticCamera
from vlcli.synth.as_built import build
from vlcli.synth.world import (
    Motion,
    camera_points,
    mirror_point,
    project_scene,
    row_time_s,
    shadow_polygons,
    sun_direction,
)


@pytest.fixture(scope="module")
def camera():
    return load_camera("seed-002").scaled(640, 360)


@pytest.fixture(scope="module")
def pinhole(camera):
    return dataclasses.replace(camera, distortion=())


@pytest.fixture(scope="module")
def pad():
    return resolve_pad("aruco-8")


def test_rolling_shutter_shifts_each_row_by_velocity_times_its_row_time(pinhole, pad):
    """A level camera moving along image x at v: a point seen at row r is where it is at time
    t(r), so it moves -fx v t(r) / h pixels; its row does not change."""
    h_m, v = 1.5, 2.0
    pose = look_down_pose(0.0, 0.0, h_m, 0.0)
    right = pose.R_pad_cam[:, 0]  # image +x in the pad frame
    motion = Motion(v_pad_mps=tuple(v * right))
    readout = 0.03
    corners = np.concatenate([m.corners_pad_m()[:, :2] for m in pad.markers[:4]])
    still = project_scene(corners, pinhole, pose)
    rolling = project_scene(corners, pinhole, pose, motion=motion, readout_s=readout)
    t = row_time_s(still[:, 1], pinhole, readout)
    np.testing.assert_allclose(rolling[:, 1], still[:, 1], atol=1e-9)
    np.testing.assert_allclose(rolling[:, 0] - still[:, 0], -pinhole.fx * v * t / h_m, atol=1e-9)
    assert np.abs(rolling[:, 0] - still[:, 0]).max() > 1.0


def test_rolling_shutter_render_is_the_still_image_shifted_row_by_row(pinhole, pad):
    """Moving along image x, row r of the rolling-shutter image is row r of the still image
    shifted by -fx v t(r) / h: the render draws what the truth says."""
    h_m, v, readout = 0.8, 3.0, 0.03
    pose = look_down_pose(0.0, 0.3, h_m, 0.0)
    motion = Motion(v_pad_mps=tuple(v * pose.R_pad_cam[:, 0]))
    synth = SyntheticCamera(pinhole, pad)
    still = synth.scene(pose, Effects.none())
    rolling = synth.scene(pose, Effects.none().with_(rolling_shutter_s=readout), motion)
    cols = np.arange(pinhole.width_px, dtype=float)
    shifted = np.empty_like(still)
    for r in range(pinhole.height_px):
        shift = -pinhole.fx * v * row_time_s(r, pinhole, readout) / h_m
        shifted[r] = np.interp(cols - shift, cols, still[r])
    inner = np.s_[:, 40:-40]  # the rows' ends shift in from outside the still image
    moved = np.abs(rolling - still)[inner].mean()
    assert moved > 2.0
    assert np.abs(rolling - shifted)[inner].mean() < 0.05 * moved


def test_camera_points_follow_the_moved_pose(pad):
    pose = look_down_pose(0.2, -0.1, 2.0, 30.0, tilt_x_deg=5)
    motion = Motion((0.5, -1.0, 0.3), (0.4, -0.2, 1.0))
    pts = np.column_stack([np.random.default_rng(1).uniform(-0.5, 0.5, (6, 2)), np.zeros(6)])
    for dt in (-0.02, 0.013):
        np.testing.assert_allclose(camera_points(pts, pose, motion, dt),
                                   motion.pose_at(pose, dt).pad_to_cam(pts), atol=1e-12)


def test_curl_moves_corners_as_the_lifted_points_project(camera, pad):
    built = build(pad, seed=4, curl_mm=5.0)
    synth = SyntheticCamera(camera, built.pad, surface=built.height_m)
    pose = look_down_pose(0.25, 0.2, 0.8, 10.0)
    _, truth = synth.capture(pose, Effects.none(), np.random.default_rng(0))
    assert truth.markers
    lifted = 0
    for m in truth.markers:
        xy = m.marker.corners_pad_m()[:, :2]
        z = built.height_m(xy)
        want = camera.project(pose.pad_to_cam(np.column_stack([xy, z])))
        np.testing.assert_allclose(m.corners_px, want, atol=1e-9)
        lifted += bool(np.any(z > 1e-4))
    assert lifted


def test_shadow_darkens_exactly_by_its_depth_inside_and_not_outside(pinhole, pad):
    pose = look_down_pose(0.0, 0.0, 0.6, 0.0)
    synth = SyntheticCamera(pinhole, pad, oversample=1)
    plain = synth.scene(pose, Effects.none())
    fx = Effects.none().with_(shadow_depth=0.6, sun_elevation_deg=70.0, sun_azimuth_deg=0.0)
    shaded = synth.scene(pose, fx)
    sun = sun_direction(70.0, 0.0)
    body = shadow_polygons(pose, sun, fx.vehicle_span_m)[0][0]
    centre_px = pinhole.project(pose.pad_to_cam(np.append(body.mean(axis=0), 0.0)[None]))[0]
    u, v = np.rint(centre_px).astype(int)
    assert shaded[v, u] == pytest.approx(0.4 * plain[v, u], rel=1e-5)
    lit = plain > 10
    ratio = shaded[lit] / plain[lit]
    assert ratio.min() == pytest.approx(0.4, abs=1e-3)
    assert (ratio >= 0.4 - 1e-3).all() and (ratio <= 1 + 1e-5).all()
    # Away from the vehicle's outline nothing changes: most of the image is in the sun.
    assert 0.5 < np.mean(ratio == 1.0) < 0.99
    # The shadow lies away from the sun: its centre is at -h * cot(elevation) along the sun.
    np.testing.assert_allclose(body.mean(axis=0), [-0.6 / math.tan(math.radians(70)), 0.0],
                               atol=1e-12)


def test_glare_peaks_at_the_suns_mirror_point(pinhole, pad):
    pose = look_down_pose(0.0, 0.0, 1.2, 0.0)
    synth = SyntheticCamera(pinhole, pad, oversample=1)
    plain = synth.scene(pose, Effects.none())
    fx = Effects.none().with_(glare_level=80.0, glare_width_deg=3.0, sun_elevation_deg=75.0,
                              sun_azimuth_deg=120.0)
    added = synth.scene(pose, fx) - plain
    sun = sun_direction(75.0, 120.0)
    p = mirror_point(pose, sun)
    want = pinhole.project(pose.pad_to_cam(np.append(p, 0.0)[None]))[0]
    v, u = np.unravel_index(np.argmax(added), added.shape)
    assert math.hypot(u - want[0], v - want[1]) <= 2.0
    assert added.max() == pytest.approx(80.0, rel=0.02)
    # The reflection is the sun's mirror: opposite the shadow about the nadir.
    np.testing.assert_allclose(p, 1.2 * sun[:2] / sun[2])


@pytest.mark.parametrize("size", [(1280, 720), (1000, 563)])
def test_blur_near_is_the_whole_frames_blur_bit_for_bit(size):
    import cv2

    from vlcli.synth.world import blur_near

    w, h = size
    rng = np.random.default_rng(3)
    patches = [(0, h, 0, w), (0, 9, 0, 9), (h - 5, h, w - 70, w), (300, 301, 640, 641)]
    patches += [tuple(sorted(rng.integers(0, h, 2))) + tuple(sorted(rng.integers(0, w, 2)))
                for _ in range(30)]
    for i, (r0, r1, c0, c1) in enumerate(patches):
        shade = np.zeros((h, w), np.float32)
        shade[r0:r1 + 1, c0:c1 + 1] = rng.uniform(0, 1, (min(r1 + 1, h) - r0,
                                                         min(c1 + 1, w) - c0))
        sigma = [0.31, 0.8, 2.0, 5.5][i % 4]
        whole = cv2.GaussianBlur(shade, (0, 0), sigma, borderType=cv2.BORDER_REPLICATE)
        assert blur_near(shade, sigma).tobytes() == whole.tobytes(), (r0, r1, c0, c1, sigma)
    empty = np.zeros((h, w), np.float32)
    assert not blur_near(empty, 1.5).any()


def test_glare_is_the_same_with_its_camera_grid_cached_or_not(camera, pad):
    from vlcli.synth.world import _glare_grid, glare

    sun = sun_direction(60.0, 40.0)
    args = (sun, 70.0, 4.0, pad.bounds_m)
    first = glare(camera, look_down_pose(0.1, -0.2, 1.5, 0.3), *args)
    glare(camera, look_down_pose(-0.4, 0.3, 0.8, 1.0), *args)  # another pose between
    _glare_grid.cache_clear()
    again = glare(camera, look_down_pose(0.1, -0.2, 1.5, 0.3), *args)
    assert first.max() > 10 and first.tobytes() == again.tobytes()
    with pytest.raises(ValueError):
        _glare_grid(camera, 4)[1][0, 0] = 1.0  # the cached rays cannot be changed


def test_shadow_factor_is_the_whole_frames_bit_for_bit(camera):
    """Worked over the shadow's window only, it equals the whole frame's masks averaged down
    and blurred (the reference below), at heights where the shadow is small, large, cut by
    the image edge or out of view."""
    import cv2

    from vlcli.synth.outline import to_pixels, visible_polygons
    from vlcli.synth.raster import paint
    from vlcli.synth.world import SUN_DIAMETER_RAD, shadow_factor

    h, w, k = camera.height_px, camera.width_px, 2
    sun = sun_direction(50.0, 200.0)
    shaded = 0
    for x, y, height, yaw in ((0.0, 0.0, 0.5, 0), (0.2, -0.1, 1.3, 30), (0.0, 0.0, 4.0, 80),
                              (1.1, 0.4, 0.9, 10), (0.3, 0.0, 0.25, 45)):
        pose = look_down_pose(x, y, height, yaw)
        pieces = shadow_polygons(pose, sun, 0.45)
        keep, visible = visible_polygons([p for p, _ in pieces], camera, pose)
        shade = np.zeros((h, w), np.float32)
        outlines = to_pixels(visible, camera, pose)
        for opacity in sorted({pieces[i][1] for i in keep}):
            group = [o for i, o in zip(keep, outlines) if pieces[i][1] == opacity]
            mask = paint(np.zeros((h * k, w * k), np.uint8), group, [255] * len(group), scale=k)
            alpha = cv2.resize(mask, (w, h), interpolation=cv2.INTER_AREA).astype(np.float32)
            shade = np.maximum(shade, alpha / 255 * opacity)
        sigma_px = 0.5 * SUN_DIAMETER_RAD * height / sun[2] * camera.fx / height
        if sigma_px > 0.3:
            shade = cv2.GaussianBlur(shade, (0, 0), sigma_px, borderType=cv2.BORDER_REPLICATE)
        got = shadow_factor(camera, pose, sun, 0.6, 0.45, oversample=k)
        assert got.tobytes() == (1 - 0.6 * shade).tobytes(), (x, y, height)
        shaded += bool((got < 1).any())
    assert shaded >= 3
