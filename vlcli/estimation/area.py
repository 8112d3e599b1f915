"""``area``: seed 001's pose from one square's image area.

The marker seen biggest is used. Its distance along the optical axis is
``z = sqrt(fx fy S_actual / S_image)``; a tilted camera sees the square foreshortened, and with
the autopilot's attitude the area is corrected by ``cos(theta) cos(phi)`` (seed 001; for any
camera mount, the cosine between the optical axis and down). ``x = z (u - cx) / fx`` and
``y = z (v - cy) / fy`` come from the square's centre (where its diagonals cross, the exact
image of the centre), in undistorted pixels. Yaw comes from the four edge directions, seen
from a virtual camera levelled by the attitude. Without an attitude the camera is taken as
level.

The covariance is the first-order propagation of corner noise (:mod:`.noise`'s size prior)
and of the tilt's uncertainty (the attitude's ``sigma_rad``, or :data:`LEVEL_SIGMA_RAD` when
the camera is assumed level) through these formulas, by central differences.
"""

from __future__ import annotations

import math

import numpy as np

from vlcli.camera import CameraModel
from vlcli.estimation import noise, require_camera
from vlcli.estimation.attitude import as_attitude
from vlcli.estimation.jacobian import rotation_vector
from vlcli.estimation.refine import reprojection_rms_px
from vlcli.geometry import R_PAD_CAM_DOWN, CameraPose, diagonal_crossing, rot_z
from vlcli.pad import Pad
from vlcli.types import Detection, PoseEstimate

LEVEL_SIGMA_RAD = math.radians(10.0)  # tilt of a camera assumed level, 1 sigma per axis
_STEP_PX = 0.05
_STEP_RAD = 1e-4


def _rotation_to_down(d: np.ndarray) -> np.ndarray:
    """The smallest rotation Q with Q d = +z (camera frame levelled so down is +z)."""
    d = d / np.linalg.norm(d)
    z = np.array([0.0, 0.0, 1.0])
    axis = np.cross(d, z)
    s, c = np.linalg.norm(axis), float(d @ z)
    if s < 1e-12:
        return np.eye(3)
    k = axis / s
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + s * K + (1 - c) * K @ K


def area_pose(camera: CameraModel, detection: Detection, edge_angles_pad: np.ndarray,
              centre_pad: np.ndarray, down_cam: np.ndarray, corners_px: np.ndarray) -> CameraPose:
    """Seed 001's formulas for one square."""
    n = camera.undistort_points(corners_px)
    ideal = n * [camera.fx, camera.fy] + [camera.cx, camera.cy]
    s_image = noise.side_px(ideal) ** 2
    cos_tilt = float(down_cam[2] / np.linalg.norm(down_cam))
    z = math.sqrt(camera.fx * camera.fy * detection.size_m**2 * cos_tilt / s_image)
    u, v = diagonal_crossing(ideal)
    p_cam = np.array([z * (u - camera.cx) / camera.fx, z * (v - camera.cy) / camera.fy, z])
    Q = _rotation_to_down(down_cam)
    rays = np.column_stack([n, np.ones(4)]) @ Q.T
    level = rays[:, :2] / rays[:, 2:3]
    edges = np.roll(level, -1, axis=0) - level
    # A level camera's image is the pad seen in a mirror (image y = -pad y), turned by -yaw.
    seen = np.arctan2(-edges[:, 1], edges[:, 0])
    yaw = float(np.angle(np.exp(1j * (edge_angles_pad - seen)).mean()))
    R = rot_z(yaw) @ R_PAD_CAM_DOWN @ Q
    return CameraPose(R, centre_pad - R @ p_cam)


class AreaEstimator:
    name = "area"

    def __init__(self, pad: Pad, camera: CameraModel | None) -> None:
        self.pad, self.camera = pad, require_camera(self.name, camera)

    def estimate(self, detections: list[Detection], attitude=None,
                 image_size_px=None) -> PoseEstimate | None:
        # The first four points of a detection are its outer square's corners (vlcli.types).
        squares = [d for d in detections if len(np.asarray(d.corners_px).reshape(-1, 2)) >= 4]
        if not squares:
            return None
        det = max(squares, key=lambda d: noise.side_px(np.asarray(d.corners_px)[:4]))
        corners = np.asarray(det.corners_px, dtype=float).reshape(-1, 2)[:4]
        pts = np.asarray(det.points_pad_m, dtype=float).reshape(-1, 3)[:4]
        e = np.roll(pts, -1, axis=0) - pts
        edge_angles = np.arctan2(e[:, 1], e[:, 0])
        centre = pts.mean(axis=0)
        att = as_attitude(attitude)
        notes = []
        if att is None:
            down, tilt_sigma = np.array([0.0, 0.0, 1.0]), LEVEL_SIGMA_RAD
            notes.append("no attitude given: camera assumed level")
        else:
            down, tilt_sigma = att.down_cam(), att.sigma_rad

        def pose_of(c, d):
            return area_pose(self.camera, det, edge_angles, centre, d, c)

        pose = pose_of(corners, down)
        sigma = noise.prior_sigma_px(noise.side_px(corners))
        columns = []
        for k in range(8):  # corner coordinates
            step = np.zeros(8)
            step[k] = _STEP_PX
            plus = pose_of(corners + step.reshape(4, 2), down)
            minus = pose_of(corners - step.reshape(4, 2), down)
            columns.append(self._diff(plus, minus, _STEP_PX) * sigma)
        Q = _rotation_to_down(down)
        for axis in (0, 1):  # tilt about the levelled frame's x and y axes
            w = np.zeros(3)
            w[axis] = _STEP_RAD
            plus = pose_of(corners, Q.T @ _small_rotation(w) @ Q @ down)
            minus = pose_of(corners, Q.T @ _small_rotation(-w) @ Q @ down)
            columns.append(self._diff(plus, minus, _STEP_RAD) * tilt_sigma)
        G = np.column_stack(columns)
        return PoseEstimate(pose.R_pad_cam, pose.t_pad_cam_m, G @ G.T, (det.marker_id,),
                            reprojection_rms_px(self.camera, pose, pts, corners), self.name,
                            tuple(notes))

    @staticmethod
    def _diff(plus: CameraPose, minus: CameraPose, step: float) -> np.ndarray:
        dt = (plus.t_pad_cam_m - minus.t_pad_cam_m) / (2 * step)
        dr = rotation_vector(plus.R_pad_cam @ minus.R_pad_cam.T) / (2 * step)
        return np.concatenate([dt, dr])


def _small_rotation(w: np.ndarray) -> np.ndarray:
    import cv2

    return cv2.Rodrigues(np.asarray(w, dtype=float).reshape(3, 1))[0]
