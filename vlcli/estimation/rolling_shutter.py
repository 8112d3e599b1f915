"""A rolling shutter: each detected corner moved back to the frame's time.

A rolling-shutter sensor exposes its rows one after another, top to bottom, over its readout
time (the camera file's ``rolling_shutter_ms``, under ``vl:``); the frame's time is the middle
row's (:func:`row_time_s`). A camera that moves during the readout sees each row from a
different pose, so the pad is no longer one rigid view: at 0.3 m a 0.5 m/s drift moves the
image ~40 px over a 25 ms readout. With the camera's motion known (``vl land``: the
autopilot's velocity and body rates), :func:`undo` moves each corner to where a global shutter
would have seen it at the frame's time, exactly for a constant motion over the frame: the
corner's ray at its row's time, met with its marker's plane (from the marker's own
homography, iterated on the corrected corners), moved back by the camera's rotation and
translation over that time. The corners' remaining error (the motion's own uncertainty), or
the whole skew when the motion is unknown (a single photo), is an allowance of the validity
gate (:mod:`vlcli.estimation.noise`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from vlcli.camera.file import READOUT_FIELD

ITERATIONS = 3  # the plane from the corrected corners: each step cuts its error ~100x


def readout_s(camera) -> float:
    """The sensor's readout time, first row to last (s), as its camera file states it; 0 (a
    global shutter) when it does not."""
    meta = getattr(camera, "metadata", None) or {}
    value = meta.get(READOUT_FIELD)
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not math.isfinite(value) or value <= 0:
        return 0.0
    return float(value) / 1000


def row_time_s(rows_px, height_px: int, readout: float) -> np.ndarray:
    """When each image row is exposed, relative to the middle row (the frame's time)."""
    line_s = readout / max(height_px - 1, 1)
    return (np.asarray(rows_px, float) - (height_px - 1) / 2) * line_s


@dataclass(frozen=True)
class CameraMotion:
    """The camera's motion over a frame, in the camera frame at the frame's time: its
    velocity (m/s) and body rates (rad/s), constant over the readout."""

    v_cam_mps: tuple[float, float, float] = (0.0, 0.0, 0.0)
    omega_cam_radps: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @classmethod
    def of_vehicle(cls, R_ned_body, v_ned_mps, rates_frd_radps, R_body_cam,
                   t_body_cam_m=(0.0, 0.0, 0.0)) -> CameraMotion:
        """From the autopilot's attitude, velocity (LOCAL_POSITION_NED) and body rates
        (ATTITUDE's rollspeed, pitchspeed, yawspeed) and the camera's mount; the camera's
        offset from the vehicle centre adds ``omega x offset`` to its velocity."""
        R_ned_body = np.asarray(R_ned_body, float)
        R_body_cam = np.asarray(R_body_cam, float)
        omega_b = np.asarray(rates_frd_radps, float)
        v_b = R_ned_body.T @ np.asarray(v_ned_mps, float) \
            + np.cross(omega_b, np.asarray(t_body_cam_m, float))
        return cls(tuple(float(x) for x in R_body_cam.T @ v_b),
                   tuple(float(x) for x in R_body_cam.T @ omega_b))

    @property
    def finite(self) -> bool:
        return all(math.isfinite(x) for x in self.v_cam_mps + self.omega_cam_radps)


def _rotate(vectors: np.ndarray, rotvec: np.ndarray) -> np.ndarray:
    """Rodrigues' formula, one rotation vector (N, 3) per vector (N, 3)."""
    theta = np.linalg.norm(rotvec, axis=1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        k = np.where(theta > 1e-15, rotvec / theta, 0.0)
    c, s = np.cos(theta), np.sin(theta)
    return (vectors * c + np.cross(k, vectors) * s
            + k * np.sum(k * vectors, axis=1, keepdims=True) * (1 - c))


def undo(detections, camera, motion: CameraMotion, readout: float) -> list:
    """``detections`` with their corners moved to the frame's time (new :class:`Detection`
    objects; the pad points unchanged). A marker whose plane cannot be found keeps its
    corners."""
    import cv2

    dets = list(detections)
    if not dets or readout <= 0 or motion is None or not motion.finite:
        return dets
    corners = np.concatenate([np.asarray(d.corners_px, float).reshape(-1, 2) for d in dets])
    rays = np.column_stack([camera.undistort_points(corners), np.ones(len(corners))])
    dt = row_time_s(corners[:, 1], camera.height_px, readout)
    turned = _rotate(rays, np.outer(dt, motion.omega_cam_radps))  # Rot(omega dt) ray
    moved = np.outer(dt, motion.v_cam_mps)  # v dt
    out, i = [], 0
    for d in dets:
        n = len(d.points_pad_m)
        xy = np.asarray(d.points_pad_m, float)[:, :2]
        r, m = turned[i:i + n], moved[i:i + n]
        points = rays[i:i + n]
        ok = True
        for _ in range(ITERATIONS):
            H, _ = cv2.findHomography(xy, points[:, :2] / points[:, 2:3], 0)
            plane = _plane(H, xy.mean(axis=0))
            if plane is None:
                ok = False
                break
            normal, distance = plane
            # the ray seen at dt, its point on the plane at the frame's time:
            # n . (s Rot(omega dt) ray + v dt) = distance
            s = (distance - m @ normal) / (r @ normal)
            points = s[:, None] * r + m
        if ok and np.all(points[:, 2] > 0) and np.all(np.isfinite(points)):
            px = camera.project(points)
            out.append(replace(d, corners_px=px))
        else:
            out.append(d)
        i += n
    return out


def _plane(H, centre_xy) -> tuple[np.ndarray, float] | None:
    """The pad plane in the camera frame (unit normal, distance) from a pad-to-normalised-image
    homography, ``H = lambda [r1 r2 t]``, its sign such that the pad point ``centre_xy`` is in
    front of the camera."""
    if H is None or not np.all(np.isfinite(H)):
        return None
    h1, h2, h3 = H[:, 0], H[:, 1], H[:, 2]
    scale = (np.linalg.norm(h1) + np.linalg.norm(h2)) / 2
    if scale <= 0:
        return None
    if (H @ np.append(centre_xy, 1.0))[2] < 0:
        h1, h2, h3 = -h1, -h2, -h3
    normal = np.cross(h1, h2)
    norm = np.linalg.norm(normal)
    if norm <= 0:
        return None
    normal /= norm
    return normal, float(normal @ (h3 / scale))
