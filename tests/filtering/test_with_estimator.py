"""The filter on what the `joint` estimator really reports: corners projected exactly from a
known vehicle pose over the aruco-8 pad (seed 002's camera), noised, estimated, fused. The
estimator's covariance convention and the filter's must agree for these errors to stay within
the covariance the filter reports."""

import dataclasses
import math

import numpy as np
from scipy.stats import chi2

from vlcli import plugins
from vlcli.camera.file import load_camera
from vlcli.filtering.kf import KalmanTargetFilter
from vlcli.filtering.measurement import pad_fix
from vlcli.frames import CameraMount, PadPlacement, camera_pose_in_pad
from vlcli.geometry import matrix_from_rpy
from vlcli.pad.resolve import resolve_pad
from vlcli.synth.render import project
from vlcli.types import Detection, Measurement


def detections(pad, camera, cam_pose, rng, sigma_px):
    found = []
    for m in pad.markers:
        corners = m.corners_pad_m()
        if np.any(cam_pose.pad_to_cam(corners)[:, 2] <= 0):
            continue
        px = project(corners, camera, cam_pose)
        if np.all((px >= 0) & (px < [camera.width_px, camera.height_px])):
            found.append(Detection(m.id, px + rng.standard_normal(px.shape) * sigma_px, corners,
                                   m.size_m, "aruco", m.dictionary))
    return found


def test_joint_poses_through_the_filter_stay_within_its_covariance():
    # an exact world: the files say so (no calibration error, the pad exactly as its file), so
    # the covariance is the corner noise's alone and must match the scatter it describes
    pad = dataclasses.replace(resolve_pad("aruco-8"), tolerance_m=0.0)
    camera = load_camera("seed-002")
    camera = dataclasses.replace(camera, metadata={**(camera.metadata or {}),
                                                   "projection_sigma_px": 0.0})
    estimator = plugins.registry().get("estimators", "joint").factory(pad, camera)
    placement = PadPlacement(2.0, 1.0, 0.0, -60.0)
    mount = CameraMount(pitch_deg=3.0, forward_m=0.1, down_m=0.05)
    rng = np.random.default_rng(5)
    f = KalmanTargetFilter()
    fix_nees, kf_nees = [], []
    for k in range(40):
        t = 10.0 + k / 30
        R = matrix_from_rpy(math.radians(5 * math.sin(3 * t)), math.radians(4 * math.cos(2 * t)),
                            math.radians(-50.0))
        p_vehicle = placement.origin_ned_m + [0.3, -0.2, -3.0]  # hovering 3 m up
        dets = detections(pad, camera, camera_pose_in_pad(p_vehicle, R, mount, placement), rng,
                          0.15)
        assert len(dets) >= 4
        pose = estimator.estimate(dets, attitude=None)
        m = Measurement(t, pose, R, mount.R_body_cam, mount.t_body_cam_m)
        truth = placement.origin_ned_m - p_vehicle
        fix = pad_fix(m)
        e = fix.position_ned_m - truth
        fix_nees.append(e @ np.linalg.solve(fix.covariance, e))
        f.update(m)
        e = f.state.position_ned_m - truth
        kf_nees.append(e @ np.linalg.solve(f.state.covariance[:3, :3], e))
        yaw_err = math.remainder(fix.yaw_pad_rad - math.radians(-60.0), 2 * math.pi)
        assert yaw_err**2 < chi2.ppf(0.9999, 1) * fix.yaw_variance
    print(f"mean NEES of the fixes {np.mean(fix_nees):.2f} (3 if exact)")
    # docs/estimators.md: joint's covariance is conservative at 1-10 m (NEES 0.3-0.6 of 1)
    assert 0.05 * 3 < np.mean(fix_nees) < 1.5 * 3
    assert np.max(kf_nees) < chi2.ppf(0.9999, 3)
