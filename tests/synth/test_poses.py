"""What a pose sees of the target, and poses picked for it."""

import numpy as np
import pytest

from vlcli.geometry import look_down_pose
from vlcli.pad.resolve import resolve_pad
from vlcli.synth import PlanarTarget, project, sample_pose, view_of, visible_markers
from vlcli.synth.poses import interpolate_poses


@pytest.fixture
def aruco8():
    return PlanarTarget.from_pad(resolve_pad("aruco-8"))


def test_view_of_full_partial_none(cameras, aruco8):
    camera = cameras["pinhole"]  # 240x180, f 200: 1.2 x 0.9 of the height in view
    assert view_of(aruco8, camera, look_down_pose(0, 0, 2.0)) == "full"
    assert view_of(aruco8, camera, look_down_pose(0, 0, 1.0)) == "partial"  # ring cut
    assert view_of(aruco8, camera, look_down_pose(3.0, 0, 1.0)) == "none"
    assert view_of(aruco8, camera, look_down_pose(0, 0, 1.0, 0, 120, 0)) == "none"


def test_visible_markers_are_those_wholly_in_the_image(cameras, aruco8):
    camera = cameras["strong"]
    pose = look_down_pose(0.33, 0.19, 0.35, 0, 0, 0)  # over marker 2, marker 1 cut off
    seen = visible_markers(aruco8, camera, pose)
    ids = {m.id for m, _ in seen}
    assert ids == {2}
    marker, corners = seen[0]
    assert np.allclose(corners, project(marker.corners_pad_m(), camera, pose))
    one = aruco8.markers[[m.id for m in aruco8.markers].index(1)]
    px = project(one.corners_pad_m(), camera, pose)
    inside = (px[:, 0] >= 0) & (px[:, 0] <= 239) & (px[:, 1] >= 0) & (px[:, 1] <= 179)
    assert 0 < inside.sum() < 4 or not inside.any()  # marker 1 is cut, hence not listed


@pytest.mark.parametrize("view", ["full", "partial"])
def test_sampled_poses_have_the_view_asked_for(cameras, aruco8, view):
    rng = np.random.default_rng(11)
    camera = cameras["fisheye"]
    poses = [sample_pose(rng, aruco8, camera, view, height_m=(0.8, 3.0)) for _ in range(4)]
    assert all(view_of(aruco8, camera, p) == view for p in poses)
    again = sample_pose(np.random.default_rng(11), aruco8, camera, view, height_m=(0.8, 3.0))
    assert np.array_equal(again.t_pad_cam_m, poses[0].t_pad_cam_m)


def test_impossible_views_are_refused(cameras, aruco8):
    with pytest.raises(ValueError, match="full view"):
        sample_pose(np.random.default_rng(0), aruco8, cameras["pinhole"], "full",
                    height_m=(0.2, 0.3), attempts=50)


def test_interpolated_poses_run_from_start_to_end():
    a, b = look_down_pose(0, 0, 1.0, 0), look_down_pose(0.1, 0, 1.2, 30, 6, 0)
    poses = interpolate_poses(a, b, 3)
    assert np.allclose(poses[0].R_pad_cam, a.R_pad_cam)
    assert np.allclose(poses[-1].R_pad_cam, b.R_pad_cam)
    assert np.allclose(poses[1].t_pad_cam_m, [0.05, 0, 1.1])
    import cv2

    angle = lambda R: np.linalg.norm(cv2.Rodrigues(R)[0])
    assert angle(a.R_pad_cam.T @ poses[1].R_pad_cam) == pytest.approx(
        angle(a.R_pad_cam.T @ b.R_pad_cam) / 2)
