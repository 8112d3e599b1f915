"""Frames shared by the simulator, the sim camera and `vl land`: local NED <-> latitude/longitude,
and local NED -> pad -> camera (the pad's placement, the camera mount).

Geodesy is ArduPilot's own flat-earth model (``Location::offset`` and ``get_distance_NE``:
1e-7 degree = 0.011131884502145034 m, longitude scaled by the cosine of the mean latitude),
so a position from SIM_STATE maps back onto ArduPilot SITL's local frame (relative to
GPS_GLOBAL_ORIGIN) exactly as the autopilot maps it.

The pad lies flat with its top edge (pad +y) toward compass heading ``yaw_deg`` (0: north,
90: east), its right edge (pad +x) 90 degrees clockwise from that, pad +z up. The default
camera looks straight down with the image top toward the nose (DESIGN.md), so a vehicle with
heading ``yaw_deg`` level over the pad sees it as printed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from vlcli.geometry import CameraPose, rot_x, rot_y, rot_z

LOCATION_SCALING_FACTOR_M = 0.011131884502145034  # metres per 1e-7 degree of latitude

MAX_MOUNT_ANGLE_DEG = 180.0  # a mount's roll, pitch, yaw: half a turn either way covers every angle
MAX_MOUNT_OFFSET_M = 5.0  # a camera further than this from the vehicle's centre is a typo

# Columns: the camera's x (image right), y (image down), z (optical axis) in body FRD.
R_BODY_CAM_DOWN = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class Origin:
    """The local frame's origin (ArduPilot's EKF origin); default: SITL's CMAC field."""

    lat_deg: float = -35.363261
    lon_deg: float = 149.165230
    alt_m: float = 584.0


def _lon_scale(lat_deg: float) -> float:
    return max(0.01, math.cos(math.radians(lat_deg)))


def ned_to_global(origin: Origin, ned_m) -> tuple[int, int, float]:
    """(lat 1e-7 deg, lon 1e-7 deg, alt m AMSL) of a local NED point, as MAVLink carries them."""
    n, e, d = (float(x) for x in ned_m)
    lat0, lon0 = origin.lat_deg * 1e7, origin.lon_deg * 1e7
    dlat = n / LOCATION_SCALING_FACTOR_M
    dlon = e / (LOCATION_SCALING_FACTOR_M * _lon_scale((lat0 + dlat / 2) * 1e-7))
    return int(round(lat0 + dlat)), int(round(lon0 + dlon)), origin.alt_m - d


def global_to_ned(origin: Origin, lat_e7: int, lon_e7: int, alt_m: float) -> np.ndarray:
    """The local NED point of a MAVLink position (lat/lon in 1e-7 degrees)."""
    lat0, lon0 = origin.lat_deg * 1e7, origin.lon_deg * 1e7
    n = (lat_e7 - lat0) * LOCATION_SCALING_FACTOR_M
    e = (lon_e7 - lon0) * LOCATION_SCALING_FACTOR_M * _lon_scale((lat_e7 + lat0) / 2 * 1e-7)
    return np.array([n, e, origin.alt_m - alt_m])


@dataclass(frozen=True)
class PadPlacement:
    """Where the pad lies in the local NED frame."""

    north_m: float = 0.0
    east_m: float = 0.0
    down_m: float = 0.0
    yaw_deg: float = 0.0

    @property
    def origin_ned_m(self) -> np.ndarray:
        return np.array([self.north_m, self.east_m, self.down_m])

    @property
    def R_ned_pad(self) -> np.ndarray:
        """Columns: the pad's x, y, z axes in NED."""
        a = math.radians(self.yaw_deg)
        return np.array([[-math.sin(a), math.cos(a), 0.0],
                         [math.cos(a), math.sin(a), 0.0],
                         [0.0, 0.0, -1.0]])

    def ned_to_pad(self, points_ned_m) -> np.ndarray:
        return (np.asarray(points_ned_m, dtype=float) - self.origin_ned_m) @ self.R_ned_pad


@dataclass(frozen=True)
class CameraMount:
    """The camera on the body: rotated from the default downward camera by roll, pitch, yaw
    about its own axes (degrees), and offset from the centre of mass in body FRD (metres)."""

    roll_deg: float = 0.0
    pitch_deg: float = 0.0
    yaw_deg: float = 0.0
    forward_m: float = 0.0
    right_m: float = 0.0
    down_m: float = 0.0

    @property
    def R_body_cam(self) -> np.ndarray:
        tilt = rot_z(math.radians(self.yaw_deg)) @ rot_x(math.radians(self.pitch_deg)) \
            @ rot_y(math.radians(self.roll_deg))
        return R_BODY_CAM_DOWN @ tilt

    @property
    def t_body_cam_m(self) -> np.ndarray:
        return np.array([self.forward_m, self.right_m, self.down_m])

    def problem(self) -> str | None:
        """Why no camera can be mounted so (a value not finite, an angle beyond one turn, an
        offset beyond ``MAX_MOUNT_OFFSET_M``), or None."""
        for name in ("roll_deg", "pitch_deg", "yaw_deg", "forward_m", "right_m", "down_m"):
            value = getattr(self, name)
            most = MAX_MOUNT_ANGLE_DEG if name.endswith("_deg") else MAX_MOUNT_OFFSET_M
            unit = "deg" if name.endswith("_deg") else "m"
            if not (isinstance(value, (int, float)) and math.isfinite(value)):
                return f"{name} {value!r} is not a finite number"
            if abs(value) > most:
                return f"{name} {value:g} is beyond +-{most:g} {unit}"
        return None


def camera_pose_in_pad(p_ned_m, R_ned_body: np.ndarray, mount: CameraMount,
                       pad: PadPlacement) -> CameraPose:
    """Where the body-fixed camera is in the pad frame (the renderer's input)."""
    R_ned_body = np.asarray(R_ned_body, dtype=float)
    p_cam_ned = np.asarray(p_ned_m, dtype=float) + R_ned_body @ mount.t_body_cam_m
    R_pad_ned = pad.R_ned_pad.T
    return CameraPose(R_pad_ned @ R_ned_body @ mount.R_body_cam,
                      R_pad_ned @ (p_cam_ned - pad.origin_ned_m))


def R_ned_body_from_quaternion(q) -> np.ndarray:
    """MAVLink's (w, x, y, z) body-to-NED quaternion as a rotation matrix."""
    w, x, y, z = (float(v) for v in q)
    return Rotation.from_quat([x, y, z, w]).as_matrix()


def quaternion_from_R(R: np.ndarray) -> tuple[float, float, float, float]:
    """(w, x, y, z) of a rotation matrix, w >= 0."""
    x, y, z, w = Rotation.from_matrix(np.asarray(R, dtype=float)).as_quat(canonical=True)
    return float(w), float(x), float(y), float(z)
