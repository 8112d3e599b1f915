"""The clock offset between a video and a telemetry log, from the motion both saw: the
vehicle's roll, pitch and yaw turns as the autopilot logged them against the same angles of
the camera relative to the (level, still) pad, from each frame's pose.

``vehicle time = video time + offset``. The search tries every offset at which the frames with
a pose overlap the telemetry, coarse then fine, and keeps the one where the two agree best
(yaw compared after removing the mean difference: the pad's heading is not known)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vlcli.frames import CameraMount
from vlcli.geometry import rpy_from_matrix

# pad frame (x right, y top, z up) to a pad-aligned NED-like frame (x top, y right, z down)
R_LEVEL_PAD = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
MIN_POSES = 10
COARSE_STEP_S = 0.05
FINE_STEP_S = 0.002


@dataclass(frozen=True)
class Alignment:
    offset_s: float
    rms_rad: float  # agreement at that offset
    frames: int  # frames with a pose that took part
    how: str  # one line for the report


def vision_angles(poses: list, mount: CameraMount) -> np.ndarray:
    """(N, 3) roll, pitch, yaw of the body relative to the pad-aligned level frame."""
    R_cam_body = mount.R_body_cam.T
    out = []
    for pose in poses:
        R = R_LEVEL_PAD @ np.asarray(pose.R_pad_cam, dtype=float) @ R_cam_body
        out.append(rpy_from_matrix(R))
    return np.asarray(out, dtype=float).reshape(-1, 3)


def align(times_s: np.ndarray, poses: list, mount: CameraMount, telemetry_times_s: np.ndarray,
          telemetry_rpy: np.ndarray) -> Alignment | None:
    """``times_s`` on the video's clock, ``poses`` the frames' PoseEstimates (same length);
    the telemetry's vehicle times and (M, 3) roll, pitch, yaw. None: too little to go on."""
    t = np.asarray(times_s, dtype=float)
    if len(t) < MIN_POSES or len(telemetry_times_s) < 2:
        return None
    v = vision_angles(poses, mount)
    v[:, 2] = np.unwrap(v[:, 2])
    tt = np.asarray(telemetry_times_s, dtype=float)
    order = np.argsort(tt)
    tt, att = tt[order], np.asarray(telemetry_rpy, dtype=float)[order]
    att = att.copy()
    att[:, 2] = np.unwrap(att[:, 2])
    lo, hi = tt[0] - t[0], tt[-1] - t[-1]  # offsets with the whole video inside the log
    if hi < lo:  # the video is longer than the log: demand half of it inside
        span = t[-1] - t[0]
        lo, hi = tt[0] - t[0] - span / 2, tt[-1] - t[-1] + span / 2
        if hi < lo:
            return None

    def cost(offset: float) -> float:
        s = t + offset
        inside = (s >= tt[0]) & (s <= tt[-1])
        if inside.sum() < max(MIN_POSES, len(t) // 2):
            return math.inf
        a = np.column_stack([np.interp(s[inside], tt, att[:, k]) for k in range(3)])
        d = v[inside] - a
        d[:, 2] -= d[:, 2].mean()
        return float(np.sqrt(np.mean(d**2)))

    coarse = np.arange(lo, hi + COARSE_STEP_S, COARSE_STEP_S)
    costs = np.array([cost(o) for o in coarse])
    if not np.isfinite(costs).any():
        return None
    best = float(coarse[int(np.argmin(costs))])
    fine = np.arange(best - COARSE_STEP_S, best + COARSE_STEP_S + FINE_STEP_S, FINE_STEP_S)
    fine_costs = np.array([cost(o) for o in fine])
    best = float(fine[int(np.argmin(fine_costs))])
    rms = float(np.min(fine_costs))
    return Alignment(best, rms, len(t), f"clock offset {best:+.3f} s found from the motion "
                     f"(attitude against the pad's apparent rotation, {len(t)} frames, "
                     f"{math.degrees(rms):.2f} deg rms)")
