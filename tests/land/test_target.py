"""The pass-through filter's geometry, exact against a synthetic pose."""

import math

import numpy as np

from vlcli.frames import CameraMount, PadPlacement, camera_pose_in_pad
from vlcli.geometry import rot_x, rot_y, rot_z
from vlcli.land.target import PassThroughFilter
from vlcli.types import Measurement, PoseEstimate


def test_pad_relative_to_the_vehicle_in_level_ned_and_its_yaw():
    pad = PadPlacement(north_m=2.0, east_m=-1.0, down_m=0.1, yaw_deg=40.0)
    mount = CameraMount(roll_deg=3.0, pitch_deg=-4.0, yaw_deg=10.0, forward_m=0.1, right_m=-0.05,
                        down_m=0.03)
    p_vehicle = np.array([1.3, -0.2, -4.5])
    R_ned_body = rot_z(math.radians(70)) @ rot_y(math.radians(6)) @ rot_x(math.radians(-4))
    pose = camera_pose_in_pad(p_vehicle, R_ned_body, mount, pad)
    est = PoseEstimate(pose.R_pad_cam, pose.t_pad_cam_m, np.eye(6) * 1e-6, (1, 2), 0.1, "test")
    f = PassThroughFilter()
    assert f.update(Measurement(5.0, est, R_ned_body, mount.R_body_cam, mount.t_body_cam_m))
    s = f.state
    np.testing.assert_allclose(s.position_ned_m, pad.origin_ned_m - p_vehicle, atol=1e-9)
    assert abs(math.degrees(s.yaw_pad_rad) - 40.0) < 1e-9
    f.predict(5.5)
    assert f.state.valid and f.state.stale_s == 0.5
    f.predict(6.5)
    assert not f.state.valid
