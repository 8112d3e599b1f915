"""A rolling shutter (issue 17): corners moved back to the frame's time by the camera's motion,
against the synthetic camera's exact truth, and the validity gate with it (motion known: the
corners undone; unknown: the skew allowed for; neither: refused, as before)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from vlcli.estimation import noise
from vlcli.estimation import rolling_shutter as rs
from vlcli.estimation.gate import PoseGate
from vlcli.frames import CameraMount
from vlcli.geometry import look_down_pose, matrix_from_rpy
from vlcli.synth import Effects, SyntheticCamera
from vlcli.synth.world import Motion
from vlcli.synth.wrong_pads import wrong_pad
from vlcli.types import Detection

READOUT_S = 0.03
MOTION = Motion((0.6, -0.4, -0.5), (0.1, -0.1, 0.1))  # pad frame m/s, camera frame rad/s


def _told(pose, motion=MOTION) -> rs.CameraMotion:
    """The motion as the pipeline is told it: the velocity in the camera frame."""
    return rs.CameraMotion(tuple(pose.R_pad_cam.T @ np.asarray(motion.v_pad_mps)),
                           motion.omega_cam_radps)


def _with_readout(camera, ms=1000 * READOUT_S):
    return dataclasses.replace(camera, metadata={**camera.metadata, "rolling_shutter_ms": ms})


def _detections(truth, pad_file=None, seed=1, sigma_scale=1.0):
    """The truth's markers as a detector reports them, with the size prior's noise, read as
    ``pad_file``'s markers of the same ids (default: the printed ones)."""
    rng = np.random.default_rng(seed)
    out = []
    for m in truth.markers:
        on_file = m.marker if pad_file is None else pad_file.marker(m.marker.id)
        sigma = sigma_scale * noise.prior_sigma_px(noise.side_px(m.corners_px))
        out.append(Detection(m.marker.id, m.corners_px + rng.normal(0, sigma, (4, 2)),
                             on_file.corners_pad_m(), on_file.size_m, "aruco",
                             on_file.dictionary))
    return out


def test_undone_corners_are_the_global_shutter_corners(pad, camera, monkeypatch):
    """Exact corners seen through a 30 ms readout at 0.35-1 m, moving 0.9 m/s and 0.17 rad/s,
    are pixels from the global shutter's; undone they are within 0.005 px of them (the
    synthetic camera's own row times solved to 1e-6 px here: its default leaves 0.01 px at
    0.35 m and this speed)."""
    import vlcli.synth.world

    monkeypatch.setattr(vlcli.synth.world, "RS_ITERATIONS", 8)
    synth = SyntheticCamera(camera, pad)
    for height in (0.35, 0.6, 1.0):
        pose = look_down_pose(0.05, -0.1, height, 30.0, 8.0, -5.0)
        rolling = synth.truth(pose, motion=MOTION, readout_s=READOUT_S)
        still = synth.truth(pose)
        dets = _detections(rolling, sigma_scale=0.0)
        assert dets
        undone = rs.undo(dets, camera, _told(pose), READOUT_S)
        raw = max(np.abs(d.corners_px - still.marker(d.marker_id).corners_px).max()
                  for d in dets)
        assert raw > 2.0
        for d, u in zip(dets, undone):
            assert np.abs(u.corners_px - still.marker(u.marker_id).corners_px).max() < 0.005
            assert u.points_pad_m is d.points_pad_m


def test_a_rendered_rolling_shutter_frame_undone(pad, camera):
    """A render through the readout, detected: the corners undone lie within the detector's
    own error (0.3 px) of the global-shutter truth, where the raw ones are pixels off."""
    from vlcli.detection.aruco import ArucoPadDetector

    pose = look_down_pose(0.02, -0.05, 0.6, 20.0, 5.0, -4.0)
    synth = SyntheticCamera(camera, pad)
    effects = Effects.none().with_(noise_sigma=1.5, blur_sigma_px=0.7,
                                   rolling_shutter_s=READOUT_S)
    image, truth = synth.capture(pose, effects, np.random.default_rng(3), motion=MOTION)
    still = synth.truth(pose)
    dets = ArucoPadDetector(pad, camera).detect(image)
    assert len(dets) >= 2
    undone = rs.undo(dets, camera, _told(pose), READOUT_S)
    assert max(np.abs(d.corners_px - still.marker(d.marker_id).corners_px).max()
               for d in dets) > 3.0
    for u in undone:
        exact = still.marker(u.marker_id).corners_px
        assert np.sqrt(np.mean((u.corners_px - exact) ** 2)) < 0.3


def test_nothing_to_undo():
    dets = [Detection(1, np.zeros((4, 2)), np.zeros((4, 3)), 0.1)]
    assert rs.undo(dets, None, None, READOUT_S) == dets
    assert rs.undo(dets, None, rs.CameraMotion(), 0.0) == dets
    assert rs.undo(dets, None, rs.CameraMotion((float("nan"), 0, 0)), READOUT_S) == dets


def test_the_vehicles_motion_in_the_camera_frame():
    """The default mount (looking down, the image's top toward the nose): flying north with
    the nose north moves the camera toward its -y; a yaw rate turns it about its optical axis
    (FRD z down = camera z); the camera's offset ahead of the centre adds omega x offset."""
    mount = CameraMount(forward_m=0.2)
    level_north = matrix_from_rpy(0.0, 0.0, 0.0)
    m = rs.CameraMotion.of_vehicle(level_north, (1.0, 0.0, 0.0), (0.0, 0.0, 0.5),
                                   mount.R_body_cam, mount.t_body_cam_m)
    # body velocity (1, 0, 0) + (0, 0, 0.5) x (0.2, 0, 0) = (1, 0.1, 0): forward and right
    assert m.v_cam_mps == pytest.approx((0.1, -1.0, 0.0))
    assert m.omega_cam_radps == pytest.approx((0.0, 0.0, 0.5))
    east = matrix_from_rpy(0.0, 0.0, np.pi / 2)  # nose east: north is to its left
    m = rs.CameraMotion.of_vehicle(east, (1.0, 0.0, 0.0), (0.0, 0.0, 0.0), mount.R_body_cam)
    assert m.v_cam_mps == pytest.approx((-1.0, 0.0, 0.0))


def test_readout_from_the_camera_file(camera):
    assert rs.readout_s(camera) == 0.0
    assert rs.readout_s(_with_readout(camera, 25.0)) == pytest.approx(0.025)


@pytest.mark.parametrize("height", [0.5, 1.0])
def test_the_gate_with_a_rolling_shutter(pad, camera, scenes, height):
    """The same frame, 0.5-1 m over the pad, moving through a 30 ms readout: refused when the
    camera file states no readout (as before); accepted with the motion known, to about a
    millimetre; accepted with it unknown, the skew allowed for (the pose then carries it,
    tens of mm), the reason naming the rolling shutter when it is shown."""
    pose = look_down_pose(0.02, -0.03, height, 20.0, 5.0, -4.0)
    truth = SyntheticCamera(camera, pad).truth(pose, motion=MOTION, readout_s=READOUT_S)
    dets = _detections(truth)
    assert len(dets) >= 3

    def gate(cam):
        return PoseGate(scenes.estimator("joint", pad, cam), cam, "joint")

    assert not gate(camera).estimate(dets).found
    stated = _with_readout(camera)
    known = gate(stated).estimate(dets, motion=_told(pose))
    assert known.found and not known.rejected_ids
    assert np.linalg.norm(known.pose.t_pad_cam_m - pose.t_pad_cam_m) < 0.003
    g = gate(stated)
    unknown = g.estimate(dets)
    assert unknown.found and not unknown.rejected_ids
    text = g.noise.describe(g.noise.allowances(dets))
    assert "rolling shutter" in text and "30 ms readout, the camera's motion unknown" in text


def test_shutter_allowance(camera):
    """Nothing with a global shutter; with a readout it grows as the marker comes closer and
    away from the middle row, and is several times smaller with the motion known."""
    stated = _with_readout(camera)
    square = np.array([[0, 0], [40, 0], [40, 40], [0, 40]], float)
    mid = square + [600, 340]
    top = square + [600, 10]
    assert noise.shutter_px(top, 0.1, camera, 0.0, False) == (0.0, 0.0)
    shared_mid, spread_mid = noise.shutter_px(mid, 0.1, stated, READOUT_S, False)
    shared_top, spread_top = noise.shutter_px(top, 0.1, stated, READOUT_S, False)
    assert shared_mid < 0.1 * shared_top
    assert spread_mid == pytest.approx(spread_top, rel=0.3)  # farther from the centre at the top
    near = noise.shutter_px(top * 3 - [1200, 0], 0.1, stated, READOUT_S, False)  # 3x larger
    assert near[1] > 2 * spread_top
    known = noise.shutter_px(top, 0.1, stated, READOUT_S, True)
    assert known[0] < shared_top / 3 and known[1] < spread_top / 3


@pytest.mark.parametrize("kind", ["size", "swapped"])
def test_a_wrong_pad_is_still_refused_through_a_rolling_shutter(pad, camera, scenes, kind):
    """Wrong pad files through the same readout, motion known or not: never a pose that rests
    on a wrong marker."""
    wrong = wrong_pad(pad, kind)
    stated = _with_readout(camera)
    for height in (0.7, 1.0, 1.5):
        pose = look_down_pose(0.02, -0.03, height, 20.0, 5.0, -4.0)
        truth = SyntheticCamera(camera, pad).truth(pose, motion=MOTION, readout_s=READOUT_S)
        dets = _detections(truth, wrong.pad_file)
        if not wrong.testable(d.marker_id for d in dets):
            continue
        for motion in (_told(pose), None):
            gate = PoseGate(scenes.estimator("joint", wrong.pad_file, stated), stated, "joint")
            assert wrong.caught(gate.estimate(dets, motion=motion)), (kind, height, motion)
