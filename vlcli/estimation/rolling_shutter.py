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

ITERATIONS = 4  # at most: the plane from the corrected corners, each step cuts the error ~25x
CONVERGED_PX = 1e-3  # no further step once the corners move less than this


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


def rotate(vectors: np.ndarray, rotvec: np.ndarray) -> np.ndarray:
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
    corners. All markers are worked on together (a frame's few dozen corners: numpy's call
    overhead, not arithmetic, is the cost)."""
    dets = list(detections)
    if not dets or readout <= 0 or motion is None or not motion.finite:
        return dets
    corners = np.concatenate([np.asarray(d.corners_px, float).reshape(-1, 2) for d in dets])
    xy = np.concatenate([np.asarray(d.points_pad_m, float)[:, :2] for d in dets])
    counts = [len(d.points_pad_m) for d in dets]
    which = np.repeat(np.arange(len(dets)), counts)
    rays = np.column_stack([camera.undistort_points(corners), np.ones(len(corners))])
    dt = row_time_s(corners[:, 1], camera.height_px, readout)
    turned = rotate(rays, np.outer(dt, motion.omega_cam_radps))  # Rot(omega dt) ray
    moved = np.outer(dt, motion.v_cam_mps)  # v dt
    fit = _Homographies(xy, counts)
    # the rotation's part needs no depth: the planes start from the rays turned back
    image, ok = turned[:, :2] / turned[:, 2:3], np.ones(len(dets), bool)
    points = turned
    for _ in range(ITERATIONS):
        normal, distance, good = fit.planes(image)
        ok &= good
        n, d = normal[which], distance[which]
        # the ray seen at dt, its point on the plane at the frame's time:
        # n . (s Rot(omega dt) ray + v dt) = d
        with np.errstate(invalid="ignore", divide="ignore"):
            depth = (d - (moved * n).sum(axis=1)) / (turned * n).sum(axis=1)
            points = depth[:, None] * turned + moved
            moved_to = points[:, :2] / points[:, 2:3]
        change = np.abs(np.nan_to_num(moved_to - image, nan=np.inf)).max()
        image = moved_to
        if change * camera.fx < CONVERGED_PX:
            break
    fine = ok & np.logical_and.reduceat(np.isfinite(points).all(axis=1) & (points[:, 2] > 0),
                                        fit.starts)
    use = fine[which]
    px = camera.project(np.where(use[:, None], points, rays))
    return [replace(d, corners_px=px[i:i + n]) if good else d
            for d, i, n, good in zip(dets, fit.starts, counts, fine)]


class _Homographies:
    """Each marker's pad-to-normalised-image homography, ``h33 = 1``, and the pad plane it
    gives: the four-corner markers solved exactly, all at once; others by least squares
    (OpenCV)."""

    def __init__(self, xy: np.ndarray, counts) -> None:
        self.xy, self.counts = xy, list(counts)
        self.starts = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(int)
        self.four = np.array([j for j, c in enumerate(counts) if c == 4], int)
        self.others = [j for j, c in enumerate(counts) if c > 4]
        self.idx = (self.starts[self.four][:, None] + np.arange(4)).ravel()
        x, y = xy[self.idx, 0].reshape(-1, 4), xy[self.idx, 1].reshape(-1, 4)
        self.x, self.y = x, y
        one, zero = np.ones_like(x), np.zeros_like(x)
        self.A = np.concatenate([
            np.stack([x, y, one, zero, zero, zero, zero, zero], axis=-1),
            np.stack([zero, zero, zero, x, y, one, zero, zero], axis=-1)], axis=1)
        self.centres = np.column_stack([np.add.reduceat(xy, self.starts) /
                                        np.asarray(counts, float)[:, None],
                                        np.ones(len(counts))])

    def homographies(self, image: np.ndarray) -> np.ndarray:
        import cv2

        H = np.full((len(self.counts), 3, 3), np.nan)
        if len(self.four):
            u = image[self.idx, 0].reshape(-1, 4)
            v = image[self.idx, 1].reshape(-1, 4)
            A = self.A.copy()
            A[:, :4, 6], A[:, :4, 7] = -u * self.x, -u * self.y
            A[:, 4:, 6], A[:, 4:, 7] = -v * self.x, -v * self.y
            b = np.concatenate([u, v], axis=1)[..., None]
            try:
                h = np.linalg.solve(A, b)[..., 0]
            except np.linalg.LinAlgError:  # a degenerate marker: the others one by one
                h = np.full((len(self.four), 8), np.nan)
                for k in range(len(self.four)):
                    try:
                        h[k] = np.linalg.solve(A[k], b[k])[:, 0]
                    except np.linalg.LinAlgError:
                        pass
            H[self.four] = np.concatenate([h, np.ones((len(h), 1))], axis=1).reshape(-1, 3, 3)
        for j in self.others:
            s = slice(self.starts[j], self.starts[j] + self.counts[j])
            found, _ = cv2.findHomography(self.xy[s], image[s], 0)
            if found is not None:
                H[j] = found
        return H

    def planes(self, image: np.ndarray):
        """The pad plane in the camera frame per marker: unit normals (M, 3), distances (M,)
        and which are valid (M,), from ``H = lambda [r1 r2 t]``, signed so that the marker's
        centre is in front of the camera."""
        H = self.homographies(image)
        h1, h2, h3 = H[:, :, 0], H[:, :, 1], H[:, :, 2]
        front = (H[:, 2, :] * self.centres).sum(axis=1)
        h3 = np.where((front < 0)[:, None], -h3, h3)
        scale = (np.sqrt((h1 * h1).sum(axis=1)) + np.sqrt((h2 * h2).sum(axis=1))) / 2
        normal = np.column_stack([h1[:, 1] * h2[:, 2] - h1[:, 2] * h2[:, 1],
                                  h1[:, 2] * h2[:, 0] - h1[:, 0] * h2[:, 2],
                                  h1[:, 0] * h2[:, 1] - h1[:, 1] * h2[:, 0]])
        norm = np.sqrt((normal * normal).sum(axis=1))
        with np.errstate(invalid="ignore", divide="ignore"):
            normal = normal / norm[:, None]
            distance = (normal * h3).sum(axis=1) / scale
        good = np.isfinite(distance) & (scale > 0) & (norm > 0)
        return np.where(good[:, None], normal, 0.0), np.where(good, distance, 0.0), good
