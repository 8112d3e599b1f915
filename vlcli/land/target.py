"""From a camera pose in the pad frame to the pad relative to the vehicle (level NED frame),
and the pass-through filter ``none`` that does just that for each accepted frame."""

from __future__ import annotations

import math

import numpy as np

from vlcli.types import Measurement, TargetState

STALE_AFTER_S = 1.0  # a pass-through state is invalid this long after its last fix


def pad_from_vehicle_ned(m: Measurement) -> tuple[np.ndarray, float]:
    """(pad centre minus vehicle centre in NED, metres; the pad's +y heading, radians) from a
    measurement with a pose and an attitude."""
    R_pad_cam = np.asarray(m.pose.R_pad_cam, dtype=float)
    t_pad_cam = np.asarray(m.pose.t_pad_cam_m, dtype=float)
    pad_in_cam = -R_pad_cam.T @ t_pad_cam
    pad_in_body = m.R_body_cam @ pad_in_cam + m.t_body_cam_m
    position = m.R_ned_body @ pad_in_body
    R_ned_pad = m.R_ned_body @ m.R_body_cam @ R_pad_cam.T
    y_axis = R_ned_pad[:, 1]
    return position, math.atan2(y_axis[1], y_axis[0])


class PassThroughFilter:
    """Filter ``none``: each accepted pose as it is, no smoothing, no prediction."""

    def __init__(self, config: dict | None = None):
        config = config or {}
        self.stale_after_s = float(config.get("stale_after_s", STALE_AFTER_S))
        self._state = TargetState(0.0, np.full(3, np.nan), np.zeros(3), np.eye(6) * 1e6, None,
                                  math.inf, False)
        self._fix_t_s: float | None = None

    def predict(self, t_s: float) -> None:
        s = self._state
        stale = math.inf if self._fix_t_s is None else t_s - self._fix_t_s
        self._state = TargetState(t_s, s.position_ned_m, s.velocity_ned_mps, s.covariance,
                                  s.yaw_pad_rad, stale,
                                  self._fix_t_s is not None and stale <= self.stale_after_s,
                                  s.height_source, s.marker_ids)

    def update(self, m: Measurement) -> bool:
        if m.pose is None or m.R_ned_body is None:
            return False
        position, yaw = pad_from_vehicle_ned(m)
        if not np.all(np.isfinite(position)):
            return False
        cov = np.zeros((6, 6))
        R_ned_pad = m.R_ned_body @ m.R_body_cam @ np.asarray(m.pose.R_pad_cam).T
        cov[:3, :3] = R_ned_pad @ np.asarray(m.pose.covariance)[:3, :3] @ R_ned_pad.T
        cov[3:, 3:] = np.eye(3)  # no velocity estimate
        self._fix_t_s = m.t_s
        self._state = TargetState(m.t_s, position, np.zeros(3), cov, yaw, 0.0, True, "vision",
                                  tuple(m.pose.marker_ids))
        return True

    @property
    def state(self) -> TargetState:
        return self._state
