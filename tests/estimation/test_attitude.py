"""The autopilot's roll and pitch as a direction of down in the camera frame."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vlcli.estimation.attitude import Attitude, as_attitude, attitude_of, down_cam_of
from vlcli.geometry import look_down_pose, rot_x


@pytest.mark.parametrize("yaw, tx, ty", [(0, 0, 0), (37, 4, -7), (-120, -15, 10), (200, 25, 0)])
def test_attitude_of_a_pose_points_down_where_the_pose_does(yaw, tx, ty):
    pose = look_down_pose(0.2, -0.1, 1.5, yaw_deg=yaw, tilt_x_deg=tx, tilt_y_deg=ty)
    att = attitude_of(pose.R_pad_cam)
    assert np.allclose(att.down_cam(), down_cam_of(pose.R_pad_cam), atol=1e-12)
    # for the default mount the optical axis is the body z axis: cos(tilt) = cos(roll)cos(pitch)
    assert att.down_cam()[2] == pytest.approx(math.cos(att.roll_rad) * math.cos(att.pitch_rad))


def test_level_camera_looks_straight_down_and_tilts_the_way_the_vehicle_does():
    assert np.allclose(Attitude(0.0, 0.0).down_cam(), [0, 0, 1])
    # rolling right (right wing down) swings the belly, and the camera's view, to the left:
    # down drifts to the image's right (camera +x, the right wing)
    assert Attitude(math.radians(10), 0.0).down_cam()[0] == pytest.approx(math.sin(0.1745), 1e-3)
    # pitching nose up moves the view toward the nose (image top): down drifts to image bottom
    assert Attitude(0.0, math.radians(10)).down_cam()[1] > 0


def test_as_attitude_accepts_tuples_mappings_and_none():
    assert as_attitude(None) is None
    a = Attitude(0.1, -0.2)
    assert as_attitude(a) is a
    assert np.allclose(as_attitude((0.1, -0.2)).down_cam(), a.down_cam())
    assert np.allclose(as_attitude({"roll_rad": 0.1, "pitch_rad": -0.2}).down_cam(), a.down_cam())


def test_down_cam_of_a_camera_tilted_about_its_x_axis():
    R = rot_x(math.radians(180 + 20))  # looking down, tilted 20 deg about camera x
    d = down_cam_of(R)
    assert math.degrees(math.acos(d[2])) == pytest.approx(20.0)
