"""Local NED, latitude/longitude and the NED -> pad -> camera chain the sim camera renders."""

import math

import numpy as np
import pytest

from vlcli.geometry import R_PAD_CAM_DOWN, look_down_pose, matrix_from_rpy
from vlcli.frames import (LOCATION_SCALING_FACTOR_M, CameraMount, Origin, PadPlacement,
                              R_ned_body_from_quaternion, camera_pose_in_pad, global_to_ned,
                              ned_to_global, quaternion_from_R)


@pytest.mark.parametrize("origin", [Origin(), Origin(0.0, 0.0, 0.0), Origin(64.1, -21.9, 30.0)])
def test_global_round_trip_is_within_the_1e7_degree_quantum(origin):
    rng = np.random.default_rng(0)
    for ned in rng.uniform(-500, 500, (20, 3)):
        back = global_to_ned(origin, *ned_to_global(origin, ned))
        assert np.abs(back[:2] - ned[:2]).max() < 0.0062  # half of 1.1 cm
        assert back[2] == pytest.approx(ned[2], abs=1e-9)


def test_arducopter_scaling():
    o = Origin(60.0, 10.0, 100.0)
    lat, lon, alt = ned_to_global(o, (100.0, 100.0, -20.0))
    assert lat - 600000000 == round(100.0 / LOCATION_SCALING_FACTOR_M)
    east_m = (lon - 100000000) * LOCATION_SCALING_FACTOR_M
    assert east_m == pytest.approx(200.0, rel=1e-4)  # 100 m / cos 60
    assert alt == 120.0


def test_quaternions():
    R = matrix_from_rpy(0.2, -0.4, 2.5)
    q = quaternion_from_R(R)
    assert q[0] >= 0 and np.linalg.norm(q) == pytest.approx(1.0)
    assert R_ned_body_from_quaternion(q) == pytest.approx(R, abs=1e-12)
    assert R_ned_body_from_quaternion((1, 0, 0, 0)) == pytest.approx(np.eye(3))


def heading(yaw_deg):
    return matrix_from_rpy(0.0, 0.0, math.radians(yaw_deg))


@pytest.mark.parametrize("yaw_deg", [0.0, 37.0, -120.0])
def test_level_over_the_pad_with_its_heading_sees_it_as_printed(yaw_deg):
    pad = PadPlacement(3.0, -2.0, 0.1, yaw_deg)
    pose = camera_pose_in_pad((3.0, -2.0, -1.9), heading(yaw_deg), CameraMount(), pad)
    assert pose.R_pad_cam == pytest.approx(R_PAD_CAM_DOWN, abs=1e-12)
    assert pose.t_pad_cam_m == pytest.approx([0.0, 0.0, 2.0])


def test_pad_axes_on_the_compass():
    pad = PadPlacement(0.0, 0.0, 0.0, 0.0)  # top edge north, right edge east
    assert pad.ned_to_pad([[1.0, 0, 0], [0, 1.0, 0], [0, 0, -1.0]]) == pytest.approx(
        np.array([[0, 1, 0], [1, 0, 0], [0, 0, 1]]))
    pad = PadPlacement(0.0, 0.0, 0.0, 90.0)  # top edge east, right edge south
    assert pad.ned_to_pad([[0, 1.0, 0], [-1.0, 0, 0]]) == pytest.approx(
        np.array([[0, 1, 0], [1, 0, 0]]), abs=1e-12)
    # heading north over that pad, the image top (north) is the pad's -x: camera yaw +90
    pose = camera_pose_in_pad((0, 0, -2.0), heading(0.0), CameraMount(), pad)
    assert pose.R_pad_cam == pytest.approx(look_down_pose(yaw_deg=90).R_pad_cam, abs=1e-12)


def test_body_tilt_tilts_the_camera():
    pad = PadPlacement()
    pitch = camera_pose_in_pad((0, 0, -2), matrix_from_rpy(0, math.radians(8), 0), CameraMount(),
                               pad)
    assert pitch.R_pad_cam == pytest.approx(look_down_pose(tilt_x_deg=8).R_pad_cam, abs=1e-12)
    roll = camera_pose_in_pad((0, 0, -2), matrix_from_rpy(math.radians(8), 0, 0), CameraMount(),
                              pad)
    assert roll.R_pad_cam == pytest.approx(look_down_pose(tilt_y_deg=-8).R_pad_cam, abs=1e-12)


def test_mount_offset_and_rotation():
    pad = PadPlacement()
    mount = CameraMount(forward_m=0.2, right_m=-0.1, down_m=0.05)
    pose = camera_pose_in_pad((0, 0, -2), heading(90.0), mount, pad)
    # heading east: forward is east (pad +x), right is south (pad -y)
    assert pose.t_pad_cam_m == pytest.approx([0.2, 0.1, 1.95])
    tilted = CameraMount(pitch_deg=15.0)
    pose = camera_pose_in_pad((0, 0, -2), heading(0.0), tilted, pad)
    assert pose.R_pad_cam == pytest.approx(look_down_pose(tilt_x_deg=15).R_pad_cam, abs=1e-12)
