"""Exact synthetic truth for the filters (the tests' and bench/filters.py's): a vehicle moving
and tilting over a pad.

The pad's position relative to the vehicle follows the filter's own model (constant velocity
driven by white acceleration, sampled exactly), so a consistent filter's normalised errors
follow the chi-square distribution. Poses come from vlcli.frames.camera_pose_in_pad with
noise drawn from the covariance they carry; the reported attitude gets roll/pitch noise too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from filterpy.common import Q_continuous_white_noise
from scipy.spatial.transform import Rotation

from vlcli.filtering.measurement import skew
from vlcli.frames import CameraMount, PadPlacement, camera_pose_in_pad
from vlcli.geometry import matrix_from_rpy
from vlcli.types import Measurement, PoseEstimate

MOUNT = CameraMount(pitch_deg=5.0, forward_m=0.12, right_m=-0.03, down_m=0.06)


@dataclass(frozen=True)
class Step:
    t_s: float
    x_true: np.ndarray  # (6,) pad minus vehicle, NED, then its rate
    yaw_pad_rad: float
    measurement: Measurement
    R_ned_body_true: np.ndarray


def noisy_pose(R_pad_cam, C, rng, *, sigma_xy_m, sigma_z_m, sigma_rad, marker_ids=(0,)):
    """A pose whose error is drawn from the covariance it reports: the pad's position in the
    camera (OpenCV's tvec) per camera axis, the rotation vector in the pad frame."""
    cov0 = np.diag([sigma_xy_m**2, sigma_xy_m**2, sigma_z_m**2] + [sigma_rad**2] * 3)
    M = np.zeros((6, 6))
    M[:3, :3], M[:3, 3:], M[3:, 3:] = -R_pad_cam, -skew(C), np.eye(3)
    d = rng.standard_normal(6) * np.sqrt(np.diag(cov0))
    R = Rotation.from_rotvec(d[3:]).as_matrix() @ R_pad_cam
    tvec = -R_pad_cam.T @ C + d[:3]
    return PoseEstimate(R, -R @ tvec, M @ cov0 @ M.T, tuple(marker_ids), 0.1, "synthetic")


def fly(seed=0, *, n=90, dt_s=1 / 30, accel_sigma_mps2=1.0, v0_sigma_mps=0.5,
        start=(0.8, -0.5, 6.0), v0=(0.0, 0.0, 0.0), pad=PadPlacement(3.0, -2.0, 0.0, 30.0),
        mount=MOUNT, attitude_sigma_rad=math.radians(0.5), pose_rel=(0.003, 0.01),
        sigma_rad=0.01, rangefinder_sigma_m=None, vehicle_yaw_deg=70.0, t0_s=100.0,
        height_bias_m=0.0):
    """``n`` camera frames of one flight; ``pose_rel`` scales the pose noise with the range."""
    rng = np.random.default_rng(seed)
    x = np.concatenate([np.asarray(start, float),
                        np.asarray(v0, float) + rng.standard_normal(3) * v0_sigma_mps])
    F = np.eye(6)
    F[:3, 3:] = np.eye(3) * dt_s
    Q = Q_continuous_white_noise(dim=2, dt=dt_s, spectral_density=accel_sigma_mps2**2,
                                 block_size=3, order_by_dim=False)
    L = np.linalg.cholesky(Q)
    steps = []
    for k in range(n):
        t = t0_s + k * dt_s
        roll, pitch = math.radians(6.0) * math.sin(3.1 * t), math.radians(4.0) * math.cos(1.7 * t)
        yaw = math.radians(vehicle_yaw_deg) + math.radians(15.0) * math.sin(0.4 * t)
        R_true = matrix_from_rpy(roll, pitch, yaw)
        p_vehicle = pad.origin_ned_m - x[:3]
        cam = camera_pose_in_pad(p_vehicle, R_true, mount, pad)
        rng_m = float(np.linalg.norm(cam.t_pad_cam_m))
        pose = noisy_pose(cam.R_pad_cam, cam.t_pad_cam_m, rng, sigma_xy_m=pose_rel[0] * rng_m,
                          sigma_z_m=pose_rel[1] * rng_m, sigma_rad=sigma_rad)
        if height_bias_m:
            pose = PoseEstimate(pose.R_pad_cam, pose.t_pad_cam_m + [0, 0, height_bias_m],
                                pose.covariance, pose.marker_ids, 0.1, "biased")
        tilt_noise = np.append(rng.standard_normal(2) * attitude_sigma_rad, 0.0)
        R_reported = Rotation.from_rotvec(tilt_noise).as_matrix() @ R_true
        rangefinder = None
        if rangefinder_sigma_m is not None:
            rangefinder = x[2] / R_true[2, 2] + rng.standard_normal() * rangefinder_sigma_m
        m = Measurement(t, pose, R_reported, mount.R_body_cam, mount.t_body_cam_m, rangefinder)
        steps.append(Step(t, x.copy(), math.radians(pad.yaw_deg), m, R_true))
        x = F @ x + L @ rng.standard_normal(6)
    return steps


def fly_moving(seed=0, *, n=150, dt_s=1 / 30, pad_velocity=(2.0, 0.0, 0.0),
               heave_m=0.0, heave_period_s=6.0, vehicle_lag=0.7, start_rel=(0.8, -0.5, 5.0),
               pad_start=(3.0, -2.0, 0.0, 30.0), mount=MOUNT, pose_rel=(0.003, 0.01),
               sigma_rad=0.01, attitude_sigma_rad=math.radians(0.5),
               vehicle_velocity_sigma_mps=0.0, t0_s=100.0, with_velocity=True):
    """A pad moving over ground (``pad_velocity``, m/s NED, plus a heave of ``heave_m``
    amplitude) and a vehicle chasing it: its velocity starts at zero and swings toward the
    pad's (``vehicle_lag`` of it, plus a weave), changing linearly between frames so that the
    vehicle's position is the exact trapezoid of the velocities the measurements carry. Each
    Step's ``x_true`` is the pad minus the vehicle and its rate; ``pad_velocity_true`` the
    pad's own velocity over ground."""
    rng = np.random.default_rng(seed)
    v_pad = np.asarray(pad_velocity, float)
    pad0 = np.asarray(pad_start[:3], float)
    vehicle = pad0 - np.asarray(start_rel, float)
    w = 2 * math.pi / heave_period_s

    def pad_at(t):
        return pad0 + v_pad * t + np.array([0.0, 0.0, heave_m * math.sin(w * t)])

    def pad_v_at(t):
        return v_pad + np.array([0.0, 0.0, heave_m * w * math.cos(w * t)])

    def vehicle_v_at(t):
        ramp = min(1.0, t / 2.0)
        weave = np.array([0.3 * math.sin(1.3 * t), 0.3 * math.cos(0.9 * t), 0.1 * math.sin(t)])
        return ramp * vehicle_lag * v_pad + weave

    steps = []
    for k in range(n):
        tk = k * dt_s
        if k > 0:
            vehicle = vehicle + 0.5 * (vehicle_v_at(tk - dt_s) + vehicle_v_at(tk)) * dt_s
        t = t0_s + tk
        roll, pitch = math.radians(6.0) * math.sin(3.1 * t), math.radians(4.0) * math.cos(1.7 * t)
        yaw = math.radians(70.0) + math.radians(15.0) * math.sin(0.4 * t)
        R_true = matrix_from_rpy(roll, pitch, yaw)
        pad = PadPlacement(*pad_at(tk), pad_start[3])
        cam = camera_pose_in_pad(vehicle, R_true, mount, pad)
        rng_m = float(np.linalg.norm(cam.t_pad_cam_m))
        pose = noisy_pose(cam.R_pad_cam, cam.t_pad_cam_m, rng, sigma_xy_m=pose_rel[0] * rng_m,
                          sigma_z_m=pose_rel[1] * rng_m, sigma_rad=sigma_rad)
        tilt_noise = np.append(rng.standard_normal(2) * attitude_sigma_rad, 0.0)
        R_reported = Rotation.from_rotvec(tilt_noise).as_matrix() @ R_true
        v_vehicle = vehicle_v_at(tk)
        reported = v_vehicle + rng.standard_normal(3) * vehicle_velocity_sigma_mps
        m = Measurement(t, pose, R_reported, mount.R_body_cam, mount.t_body_cam_m, None,
                        reported if with_velocity else None)
        x_true = np.concatenate([pad.origin_ned_m - vehicle, pad_v_at(tk) - v_vehicle])
        steps.append(MovingStep(t, x_true, math.radians(pad_start[3]), m, R_true,
                                pad_v_at(tk)))
    return steps


@dataclass(frozen=True)
class MovingStep(Step):
    pad_velocity_true: np.ndarray = None
