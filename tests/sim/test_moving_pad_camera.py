"""The sim camera renders a moving pad where it is and tilted as it is at each capture time:
`vl locate`'s pipeline on the frames gives the pad's true pose at that time."""

import math

import cv2
import numpy as np
import pytest

from vlcli import plugins
from vlcli.camera.file import load_camera
from vlcli.frames import CameraMount, PadPlacement
from vlcli.mavlink.link import Link
from vlcli.pad.resolve import resolve_pad
from vlcli.sim.camera_source import BodyCamera, TruePose
from vlcli.sim.pad_motion import PadMotion, from_scenario


def located_pad(frame_image, truth: TruePose, mount: CameraMount, pad, camera):
    """The pad's pose in NED from the frame (detector + joint estimator), given the vehicle's."""
    registry = plugins.registry()
    detections = registry.get("detectors", "aruco").factory(pad, camera).detect(frame_image)
    est = registry.get("estimators", "joint").factory(pad, camera).estimate(detections)
    assert est is not None and len(est.marker_ids) >= 4
    R_ned_cam = truth.R_ned_body @ mount.R_body_cam
    p_cam = truth.p_ned_m + truth.R_ned_body @ mount.t_body_cam_m
    R_ned_pad = R_ned_cam @ est.R_pad_cam.T
    return p_cam - R_ned_pad @ est.t_pad_cam_m, R_ned_pad


def test_a_heaving_rolling_moving_deck_is_located_where_the_truth_has_it_at_each_capture():
    camera = load_camera("seed-002").scaled(640, 360)
    pad = resolve_pad("aruco-8")
    motion = PadMotion(1.0, 0.5, 0.1, 20.0, kind="deck", speed_mps=2.0, course_deg=60.0,
                       accel_mps2=0.0, heave_m=0.4, roll_deg=8.0, pitch_deg=5.0, period_s=5.0,
                       bounds_m=pad.bounds_m, seed=3)
    mount = CameraMount()
    view = BodyCamera(camera, pad, PadPlacement(1.0, 0.5, 0.1, 20.0), mount, pad_motion=motion)
    tilts = []
    for t in (0.4, 1.3, 2.9):
        pad_then = motion.at(t)
        above = pad_then.origin_ned_m + np.array([0.05, -0.04, -1.6])  # hovering over it
        truth = TruePose(t, above, np.eye(3), np.zeros(3), np.zeros(3))
        image, shown = view.render(truth)
        origin, R = located_pad(image, truth, mount, pad, camera)
        assert np.linalg.norm(origin - pad_then.origin_ned_m) < 0.01
        angle = math.degrees(np.linalg.norm(cv2.Rodrigues(R.T @ pad_then.R_ned_pad)[0]))
        assert angle < 0.3
        tilts.append(pad_then.tilt_deg)
        # the pad a still world would have drawn is far from there
        assert np.linalg.norm(origin - np.array([1.0, 0.5, 0.1])) > 0.5
    assert max(tilts) > 3.0  # tilted, not merely moved


def test_frames_from_vl_sim_carry_the_pad_where_it_was_at_capture(start_sim):
    server = start_sim({"camera.width_px": 320, "camera.height_px": 180,
                        "pad.motion.kind": "circle", "pad.motion.speed_mps": 3.0,
                        "pad.motion.radius_m": 6.0, "pad.motion.accel_mps2": 0.0},
                       speedup=20.0)
    motion = from_scenario(server.scenario)
    with Link.open(server.endpoints[0].address) as link:
        link.request_streams()
        cam = plugins.registry().get("camera_sources", "sim").factory(
            "sim", None, link=link, scenario=server.scenario)
        try:
            frames = [next(cam) for _ in range(3)]
        finally:
            cam.close()
    for f in frames:
        then = motion.at(f.t_capture_s)
        assert f.truth["pad_ned_m"] == pytest.approx(then.origin_ned_m, abs=1e-9)
        assert f.truth["pad_v_ned_mps"] == pytest.approx(then.v_ned_mps, abs=1e-6)
        assert f.truth["pad_yaw_deg"] == pytest.approx(then.yaw_deg)
        assert np.linalg.norm(then.v_ned_mps) == pytest.approx(3.0, abs=1e-4)
    assert frames[-1].truth["pad_ned_m"] != pytest.approx(frames[0].truth["pad_ned_m"])
