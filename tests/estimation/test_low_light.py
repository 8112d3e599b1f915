"""Low light (issue 17): at dusk the camera's gain multiplies the read noise, the corners
scatter several times what the size prior allows, and the gate takes the detector's own
measure of it (its edge fits' scatter); wrong pad files stay refused."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from vlcli.detection.aruco import ArucoPadDetector
from vlcli.estimation.gate import PoseGate
from vlcli.geometry import look_down_pose
from vlcli.synth import Effects, SyntheticCamera
from vlcli.synth.wrong_pads import wrong_pad

DUSK = Effects.none().with_(noise_sigma=3.0, shot_noise=0.02, blur_sigma_px=1.0,
                            light_level=0.04)  # 4 % of daylight: the read noise 25x
# Where the frames look from: over the pad's centre, and toward its largest marker (the
# wrong size file's)
POSES = {"centre": look_down_pose(0.027, -0.046, 1.5, 14.8, -9.7, 6.3),
         "large": look_down_pose(0.0, 0.228, 1.5, 14.8, -9.7, 6.3)}


@pytest.fixture(scope="module")
def dusk_frames(pad, camera):
    synth = SyntheticCamera(camera, pad)
    return {k: synth.capture(p, DUSK, np.random.default_rng(100)) for k, p in POSES.items()}


def _gate(scenes, pad, camera):
    return PoseGate(scenes.estimator("joint", pad, camera), camera, "joint")


@pytest.mark.parametrize("where", sorted(POSES))
def test_a_good_frame_at_dusk_is_accepted(pad, camera, scenes, dusk_frames, where):
    """Every marker found is used, the pose within 10 cm (the corners err ~0.9 px RMS); the
    same detections without the detector's measure (the size prior alone) are refused. (At
    5 % of daylight the detector's corners since its low-light refinement err 0.46-0.76 px,
    and the prior alone takes one of the two frames.)"""
    image, truth = dusk_frames[where]
    dets = ArucoPadDetector(pad, camera).detect(image)
    assert len(dets) >= 4
    errors = np.concatenate([d.corners_px - truth.marker(d.marker_id).corners_px for d in dets])
    assert np.sqrt(np.mean(errors**2)) > 0.5  # far beyond the prior's ~0.1 px
    assert all(d.corner_sigma_px is not None for d in dets)
    result = _gate(scenes, pad, camera).estimate(dets)
    assert result.found and not result.rejected_ids
    assert np.linalg.norm(result.pose.t_pad_cam_m - POSES[where].t_pad_cam_m) < 0.1
    prior_only = [dataclasses.replace(d, corner_sigma_px=None) for d in dets]
    assert not _gate(scenes, pad, camera).estimate(prior_only).found


@pytest.mark.parametrize("kind", ["layout", "size", "swapped"])
def test_a_wrong_pad_at_dusk_is_still_refused(pad, camera, scenes, dusk_frames, kind):
    wrong = wrong_pad(pad, kind)
    tested = 0
    for image, _ in dusk_frames.values():
        dets = ArucoPadDetector(wrong.pad_file, camera).detect(image)
        if not wrong.testable(d.marker_id for d in dets):
            continue
        tested += 1
        assert wrong.caught(_gate(scenes, wrong.pad_file, camera).estimate(dets))
    assert tested
