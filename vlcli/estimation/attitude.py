"""The autopilot's attitude as the estimators use it: where "down" is in the camera frame.

MAVLink's ATTITUDE gives the body (FRD) roll and pitch in the local NED frame. The pad lies
flat, so the pad's -z is NED down whatever the yaw; roll and pitch fix the direction of down in
the body frame, and the camera mount ``R_body_cam`` carries it into the camera frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from vlcli.geometry import rot_x, rot_y, rpy_from_matrix

# vl's default mount: camera looking down, image top toward the nose
# (camera x = body right, camera y = body backward, camera z = body down).
R_BODY_CAM_DOWN = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class Attitude:
    """Body roll and pitch (radians, MAVLink's sign conventions) and the camera mount."""

    roll_rad: float
    pitch_rad: float
    R_body_cam: np.ndarray = field(default_factory=lambda: R_BODY_CAM_DOWN.copy())
    sigma_rad: float = math.radians(1.0)  # how far the autopilot's level may be off

    def down_cam(self) -> np.ndarray:
        """The unit vector of NED down (pad -z) in camera coordinates."""
        R_ned_body = rot_y(self.pitch_rad) @ rot_x(self.roll_rad)  # yaw does not move down
        return self.R_body_cam.T @ (R_ned_body.T @ np.array([0.0, 0.0, 1.0]))


def as_attitude(value) -> Attitude | None:
    """``None``, an :class:`Attitude`, ``(roll_rad, pitch_rad)`` or a mapping with
    ``roll_rad``/``pitch_rad``."""
    if value is None or isinstance(value, Attitude):
        return value
    if isinstance(value, dict):
        return Attitude(float(value["roll_rad"]), float(value["pitch_rad"]))
    roll, pitch = value
    return Attitude(float(roll), float(pitch))


def attitude_of(R_pad_cam: np.ndarray, R_body_cam: np.ndarray = R_BODY_CAM_DOWN) -> Attitude:
    """The roll and pitch a vehicle carrying this camera has (pad z up = NED up): what an
    autopilot would report, for simulations and tests."""
    R_ned_pad = np.diag([1.0, -1.0, -1.0])  # any yaw will do: pad x north, pad y west
    roll, pitch, _ = rpy_from_matrix(R_ned_pad @ R_pad_cam @ R_body_cam.T)
    return Attitude(roll, pitch, np.array(R_body_cam, dtype=float))


def down_cam_of(R_pad_cam: np.ndarray) -> np.ndarray:
    """Pad -z in camera coordinates for a pose: what :meth:`Attitude.down_cam` measures."""
    return -np.asarray(R_pad_cam)[2, :]
