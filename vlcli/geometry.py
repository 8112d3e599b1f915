"""Rotations and poses, in vl's frames (docs/frames.md).

A camera pose in the pad frame is ``R_pad_cam`` (columns: the camera's x, y, z axes in pad
coordinates) and ``t_pad_cam_m`` (the camera centre in pad coordinates), so a pad point ``p``
is ``R_pad_cam.T @ (p - t_pad_cam_m)`` in the camera frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

# A camera looking straight down at the pad with the image top toward the pad's +y: it sees
# the pad as printed (camera x = pad x, camera y = pad -y, camera z = pad -z).
R_PAD_CAM_DOWN = np.diag([1.0, -1.0, -1.0])


def rot_x(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]], dtype=float)


def rot_y(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]], dtype=float)


def rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]], dtype=float)


def rpy_from_matrix(R: np.ndarray) -> tuple[float, float, float]:
    """Roll, pitch, yaw (radians) of ``R = rot_z(yaw) @ rot_y(pitch) @ rot_x(roll)``."""
    pitch = -math.asin(max(-1.0, min(1.0, R[2, 0])))
    roll = math.atan2(R[2, 1], R[2, 2])
    yaw = math.atan2(R[1, 0], R[0, 0])
    return roll, pitch, yaw


def matrix_from_rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    return rot_z(yaw) @ rot_y(pitch) @ rot_x(roll)


def camera_rpy_deg(R_pad_cam: np.ndarray) -> tuple[float, float, float]:
    """The camera's (roll, pitch, yaw) in degrees, as ``vl locate`` reports them.

    The camera's level frame has x = image right, y = image top, z = out of the camera's back
    (``R_pad_cam @ R_PAD_CAM_DOWN``); it is ``rot_z(yaw) @ rot_x(pitch) @ rot_y(roll)`` in the
    pad frame. A camera looking straight down with the image top toward the pad's +y reads
    (0, 0, 0); yaw is counter-clockwise seen from above; pitch > 0 turns the view toward the
    image top, roll > 0 lowers the image's right side. ``look_down_pose(yaw_deg=a,
    tilt_x_deg=b, tilt_y_deg=c)`` reads exactly (-c, b, a).
    """
    M = np.asarray(R_pad_cam, dtype=float) @ R_PAD_CAM_DOWN
    pitch = math.asin(max(-1.0, min(1.0, M[2, 1])))
    roll = math.atan2(-M[2, 0], M[2, 2])
    yaw = math.atan2(-M[0, 1], M[1, 1])
    return math.degrees(roll), math.degrees(pitch), math.degrees(yaw)


def R_pad_cam_from_rpy_deg(roll_deg: float, pitch_deg: float, yaw_deg: float) -> np.ndarray:
    """The inverse of :func:`camera_rpy_deg`."""
    level = rot_z(math.radians(yaw_deg)) @ rot_x(math.radians(pitch_deg)) \
        @ rot_y(math.radians(roll_deg))
    return level @ R_PAD_CAM_DOWN


def diagonal_crossing(p: np.ndarray) -> np.ndarray:
    """Where a quadrilateral's (4, 2) diagonals cross: the image of a square's centre."""
    a, b = np.cross(np.append(p[0], 1), np.append(p[2], 1)), \
        np.cross(np.append(p[1], 1), np.append(p[3], 1))
    x = np.cross(a, b)
    return x[:2] / x[2] if abs(x[2]) > 1e-12 else p.mean(axis=0)


@dataclass(frozen=True)
class CameraPose:
    """Where the camera is in the pad frame."""

    R_pad_cam: np.ndarray
    t_pad_cam_m: np.ndarray

    def pad_to_cam(self, points_pad: np.ndarray) -> np.ndarray:
        """Pad-frame points (N, 3) in the camera frame."""
        return (np.asarray(points_pad, dtype=float) - self.t_pad_cam_m) @ self.R_pad_cam

    @property
    def rvec_tvec(self) -> tuple[np.ndarray, np.ndarray]:
        """OpenCV's (rvec, tvec): the pad-to-camera transform, as solvePnP returns it."""
        import cv2

        R_cam_pad = self.R_pad_cam.T
        rvec, _ = cv2.Rodrigues(R_cam_pad)
        return rvec.ravel(), -R_cam_pad @ self.t_pad_cam_m

    @classmethod
    def from_rvec_tvec(cls, rvec: np.ndarray, tvec: np.ndarray) -> "CameraPose":
        import cv2

        R_cam_pad, _ = cv2.Rodrigues(np.asarray(rvec, dtype=float).reshape(3, 1))
        R_pad_cam = R_cam_pad.T
        return cls(R_pad_cam, -R_pad_cam @ np.asarray(tvec, dtype=float).ravel())


def look_down_pose(x_m: float = 0.0, y_m: float = 0.0, height_m: float = 1.0,
                   yaw_deg: float = 0.0, tilt_x_deg: float = 0.0, tilt_y_deg: float = 0.0) -> CameraPose:
    """A camera ``height_m`` above pad point (x, y), looking down, image top toward pad +y
    rotated by ``yaw_deg`` (counter-clockwise seen from above), then tilted about its own x and
    y axes by ``tilt_x_deg`` and ``tilt_y_deg``."""
    R = rot_z(math.radians(yaw_deg)) @ R_PAD_CAM_DOWN @ rot_x(math.radians(tilt_x_deg)) \
        @ rot_y(math.radians(tilt_y_deg))
    return CameraPose(R, np.array([x_m, y_m, height_m], dtype=float))
