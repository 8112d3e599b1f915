"""One camera frame's ``Measurement`` as a filter fuses it, in the local level frame.

The pose says where the camera is in the pad frame; the autopilot's attitude at capture and
the camera mount turn that into where the pad centre is relative to the vehicle centre along
north, east, down. Only the pad's position *in the camera* (OpenCV's tvec, well determined)
and the attitude enter the position, so the pose's own tilt (poorly determined at a distance)
does not. The covariance is first order: the pose's (docs/estimators.md: camera centre ``dC``
then rotation vector ``dtheta`` in the pad frame, ``R_pad_cam <- exp([dtheta]x) R_pad_cam``)
and the attitude's roll and pitch error, both carried through.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vlcli.types import Measurement


_EYE3 = np.eye(3)
_EYE3.setflags(write=False)


def skew(v) -> np.ndarray:
    x, y, z = (float(a) for a in v)
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


@dataclass(frozen=True)
class PadFix:
    """The pad relative to the vehicle from one pose, local level NED frame."""

    position_ned_m: np.ndarray  # (3,) pad centre minus vehicle centre
    covariance: np.ndarray  # (3, 3)
    yaw_pad_rad: float  # heading of the pad's +y axis, from north, clockwise seen from above
    yaw_variance: float


def pad_fix(m: Measurement, attitude_sigma_rad: float = 0.0) -> PadFix | None:
    """``None`` without a pose or an attitude."""
    if m.pose is None or m.R_ned_body is None:
        return None
    R_ned_body = np.asarray(m.R_ned_body, dtype=float)
    R_pad_cam = np.asarray(m.pose.R_pad_cam, dtype=float)
    C = np.asarray(m.pose.t_pad_cam_m, dtype=float)
    R_cam_pad = R_pad_cam.T
    R_ned_cam = R_ned_body @ np.asarray(m.R_body_cam, dtype=float)
    pad_in_cam = -R_cam_pad @ C  # OpenCV's tvec
    position = R_ned_body @ np.asarray(m.t_body_cam_m, dtype=float) + R_ned_cam @ pad_in_cam
    # d(pad_in_cam) = -R_cam_pad (dC + [C]x dtheta)
    J = -R_ned_cam @ R_cam_pad @ np.hstack([_EYE3, skew(C)])
    cov = J @ np.asarray(m.pose.covariance, dtype=float) @ J.T
    if attitude_sigma_rad > 0:
        # R_ned_body <- exp([dphi]x) R_ned_body moves the position by -[position]x dphi; the
        # yaw error is left out: the local frame is the autopilot's, yaw and all.
        A = skew(position)[:, :2]
        cov = cov + attitude_sigma_rad**2 * (A @ A.T)
    R_ned_pad = R_ned_cam @ R_cam_pad
    yaw = math.atan2(R_ned_pad[1, 1], R_ned_pad[0, 1])
    # R_ned_pad <- exp(-[R_ned_pad dtheta]x) R_ned_pad: a turn about down changes the heading
    g = -R_ned_pad[2, :]
    yaw_var = float(g @ np.asarray(m.pose.covariance, dtype=float)[3:, 3:] @ g)
    if not m.pose.yaw_resolved:
        yaw_var = math.inf  # a quarter-turn ambiguity: the heading says nothing
    return PadFix(position, 0.5 * (cov + cov.T), yaw, yaw_var)


def rangefinder_height_m(m: Measurement, max_tilt_rad: float = math.radians(45.0)) -> float | None:
    """The vehicle's height above flat ground from a downward rangefinder, tilt-corrected
    (range times the cosine of the tilt); ``None`` without a range or an attitude, or when
    tilted beyond ``max_tilt_rad`` (the beam may miss the ground below)."""
    if m.rangefinder_m is None or m.R_ned_body is None or not math.isfinite(m.rangefinder_m):
        return None
    cos_tilt = float(np.asarray(m.R_ned_body, dtype=float)[2, 2])
    if cos_tilt < math.cos(max_tilt_rad):
        return None
    return float(m.rangefinder_m) * cos_tilt


def measurement_at(telemetry, t_s: float, pose, mount, *, max_gap_s: float = 0.1) -> Measurement:
    """The ``Measurement`` of a frame captured at ``t_s`` (vehicle clock): the attitude and the
    rangefinder interpolated at that time from a :class:`vlcli.mavlink.telemetry.TelemetryStore`
    (``None`` when no record lies within ``max_gap_s``, or the range is out of range), the
    mount a :class:`vlcli.frames.CameraMount`."""
    attitude = telemetry.attitude_at(t_s, vehicle_clock=True, max_gap_s=max_gap_s)
    ranged = telemetry.rangefinder_at(t_s, vehicle_clock=True, max_gap_s=max_gap_s)
    return Measurement(t_s, pose, None if attitude is None else attitude.R_ned_body,
                       mount.R_body_cam, mount.t_body_cam_m,
                       ranged.distance_m if ranged is not None and ranged.in_range else None)
