"""The pipeline's inputs for a rolling shutter (issue 17): the vehicle's attitude, body rates
and velocity become the camera's motion through the mount, and undo the skew of a frame."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from vlcli.camera.file import load_camera
from vlcli.estimation.rolling_shutter import CameraMotion
from vlcli.frames import CameraMount
from vlcli.geometry import look_down_pose
from vlcli.mavlink.telemetry import Attitude
from vlcli.pad.resolve import resolve_pad
from vlcli.pipeline.pipeline import Pipeline
from vlcli.synth import Effects, SyntheticCamera
from vlcli.synth.world import Motion
from vlcli.types import Frame

READOUT_MS = 30.0


@pytest.fixture(scope="module")
def scene():
    """A level vehicle, nose north, 0.6 m over aruco-8, drifting 0.7 m/s
    north-east and sinking, turning 0.15 rad/s, through a 30 ms readout: the frame, the
    vehicle's telemetry at its capture, and the true pose."""
    pad = resolve_pad("aruco-8")
    true_camera = load_camera("seed-002")
    mount = CameraMount()
    R_ned_cam = mount.R_body_cam  # level, nose north: body axes are NED's
    v_ned = np.array([0.5, 0.5, 0.3])
    rates_frd = np.array([0.05, -0.1, 0.15])
    v_cam, omega_cam = R_ned_cam.T @ v_ned, mount.R_body_cam.T @ rates_frd
    pose = look_down_pose(0.03, -0.02, 0.6, 0.0, 0.0, 0.0)
    motion = Motion(tuple(pose.R_pad_cam @ v_cam), tuple(omega_cam))
    effects = Effects.none().with_(noise_sigma=1.5, blur_sigma_px=0.7,
                                   rolling_shutter_s=READOUT_MS / 1000)
    image, _ = SyntheticCamera(true_camera, pad).capture(pose, effects,
                                                         np.random.default_rng(2),
                                                         motion=motion)
    att = Attitude(0.0, 0.0, 0.0, 0.0, 0.0, *rates_frd)
    camera = dataclasses.replace(true_camera, metadata={"rolling_shutter_ms": READOUT_MS})
    return pad, camera, mount, Frame(image, 0.0), att, tuple(v_ned), pose, (v_cam, omega_cam)


def test_the_vehicles_motion_reaches_the_camera(scene):
    pad, camera, mount, _, att, v_ned, _, (v_cam, omega_cam) = scene
    pipeline = Pipeline.from_plugins(pad, camera, mount, filter=None)
    motion = pipeline.camera_motion(att, v_ned)
    assert isinstance(motion, CameraMotion)
    assert motion.v_cam_mps == pytest.approx(tuple(v_cam), abs=1e-12)
    assert motion.omega_cam_radps == pytest.approx(tuple(omega_cam), abs=1e-12)
    assert pipeline.camera_motion(att, None) is None
    assert pipeline.camera_motion(None, v_ned) is None


def test_the_velocity_undoes_the_skew(scene):
    """With the velocity the pose is within 3 mm; without it (the skew only allowed for) it
    is off by more than 1 cm."""
    pad, camera, mount, frame, att, v_ned, pose, _ = scene
    pipeline = Pipeline.from_plugins(pad, camera, mount, filter=None)
    told = pipeline.measure(frame, att, velocity_ned_mps=v_ned)
    blind = pipeline.measure(frame, att)
    assert told.pose is not None and blind.pose is not None
    assert np.linalg.norm(told.pose.t_pad_cam_m - pose.t_pad_cam_m) < 0.003
    assert np.linalg.norm(blind.pose.t_pad_cam_m - pose.t_pad_cam_m) > 0.01


def test_each_frames_attitude_reaches_the_filter_and_the_tracker(scene):
    """R_ned_body is worked out once per attitude (the tracker and the filter both use it):
    another attitude in the next frame, or an equal one anew, gives its own."""
    pad, camera, mount, frame, _, _, _, _ = scene
    pipeline = Pipeline.from_plugins(pad, camera, mount, filter="none", tracking=True)
    seen = []
    update = pipeline.filter.update
    pipeline.filter.update = lambda m: seen.append(m.R_ned_body) or update(m)
    turns = [Attitude(0.0, 0.0, 0.0, 0.0, 0.0), Attitude(0.0, 0.0, 0.05, -0.03, 0.2),
             Attitude(0.0, 0.0, 0.05, -0.03, 0.2), Attitude(0.0, 0.0, 0.0, 0.0, 0.0)]
    for i, att in enumerate(turns):
        result = pipeline.process(Frame(frame.image, i / 30, i), att)
        assert result.pose is not None
        assert np.array_equal(seen[-1], att.R_ned_body)
        assert np.array_equal(pipeline.tracker._R_ned_cam, att.R_ned_body @ mount.R_body_cam)
    assert not np.array_equal(seen[0], seen[1])
