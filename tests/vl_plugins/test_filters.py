"""The built-in ``filters`` plugin registers ``kf`` and ``none`` through the entry point."""

import numpy as np

from vlcli import plugins
from vlcli.filtering import FilterConfig
from vlcli.frames import CameraMount, PadPlacement, camera_pose_in_pad
from vlcli.types import Measurement, PoseEstimate


def test_kf_and_none_are_registered_and_track_the_pad():
    registry = plugins.registry()
    assert {"kf", "none"} <= set(registry.names("filters"))
    mount, pad = CameraMount(), PadPlacement(1.0, 2.0, 0.0, 45.0)
    p_vehicle = np.array([0.5, 1.5, -3.0])
    cam = camera_pose_in_pad(p_vehicle, np.eye(3), mount, pad)
    pose = PoseEstimate(cam.R_pad_cam, cam.t_pad_cam_m, np.eye(6) * 1e-4, (1, 2), 0.2, "x")
    for name in ("kf", "none"):
        item = registry.get("filters", name)
        assert item.kind == "filter" and item.plugin.name == "filters"
        f = item.factory(FilterConfig(stale_limit_s=0.5))
        assert f.config.stale_limit_s == 0.5
        assert f.update(Measurement(10.0, pose, np.eye(3), mount.R_body_cam, mount.t_body_cam_m))
        s = f.state
        assert s.valid and s.marker_ids == (1, 2)
        assert np.allclose(s.position_ned_m, pad.origin_ned_m - p_vehicle)
        assert np.isclose(s.yaw_pad_rad, np.radians(45.0))
        assert item.factory(None).config == FilterConfig()
