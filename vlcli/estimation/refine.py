"""Planar PnP building blocks: IPPE's two candidate poses and Levenberg-Marquardt refinement.

Corners come in as distorted pixels. For pinhole lenses OpenCV handles the distortion itself;
for fisheye lenses the corners are first mapped to the pixels of a distortion-free camera with
the same K (OpenCV's PnP solvers know only the pinhole distortion model). These run once per
frame on the landing loop's hot path, so they keep to few, whole-array calls.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from vlcli.camera import FISHEYE, CameraModel
from vlcli.estimation.jacobian import pixel_jacobian
from vlcli.estimation.planar import ideal_pixels
from vlcli.geometry import CameraPose
from vlcli.types import Detection

NO_DISTORTION = np.zeros(5)


@dataclass(frozen=True)
class Candidate:
    """One PnP solution (OpenCV's pad-to-camera ``rvec``, ``tvec``, each (3, 1)) and its RMS
    reprojection error; refined candidates also carry the projections and the Jacobian
    (:mod:`vlcli.estimation.jacobian`) at the solution."""

    rvec: np.ndarray
    tvec: np.ndarray
    rms_px: float
    projected_px: np.ndarray | None = None  # (N, 2)
    J: np.ndarray | None = None  # (2N, 6)

    @functools.cached_property
    def pose(self) -> CameraPose:
        return CameraPose.from_rvec_tvec(self.rvec, self.tvec)


def stack(detections: list[Detection]) -> tuple[np.ndarray, np.ndarray]:
    """All pad points (N, 3) and their distorted pixels (N, 2) of several detections."""
    points = np.concatenate([d.points_pad_m for d in detections]).astype(float, copy=False)
    corners = np.concatenate([d.corners_px for d in detections]).astype(float, copy=False)
    return points.reshape(-1, 3), corners.reshape(-1, 2)


@functools.lru_cache(maxsize=16)
def _K_D(camera: CameraModel):
    K = camera.K
    return K, (NO_DISTORTION if camera.model == FISHEYE else camera.D)


def cv_inputs(camera: CameraModel, corners_px: np.ndarray):
    """(image points, K, D) to hand OpenCV's pinhole PnP solvers."""
    K, D = _K_D(camera)
    if camera.model == FISHEYE:
        return ideal_pixels(camera, corners_px), K, D
    return corners_px, K, D


def ippe_candidates(camera: CameraModel, points_pad: np.ndarray,
                    corners_px: np.ndarray) -> list[Candidate]:
    """IPPE's (up to) two solutions for coplanar pad points (z = 0), OpenCV's better first: the
    homography from the plane to the normalised image, decomposed (seed 002 eq. 5-12; Collins
    & Bartoli 2014), both branches of the planar two-fold ambiguity kept."""
    import cv2

    image, K, D = cv_inputs(camera, corners_px)
    n, rvecs, tvecs, errors = cv2.solvePnPGeneric(
        points_pad.reshape(-1, 1, 3), image.reshape(-1, 1, 2), K, D, flags=cv2.SOLVEPNP_IPPE)
    errors = errors.ravel()
    out = [Candidate(rvecs[i], tvecs[i], float(errors[i])) for i in range(n)]
    return sorted(out, key=lambda c: c.rms_px)


def refine_lm(camera: CameraModel, points_pad: np.ndarray, corners_px: np.ndarray,
              start: Candidate, evaluate: bool = True) -> Candidate:
    """Levenberg-Marquardt on the reprojection error (OpenCV's solvePnPRefineLM), from
    ``start``; the projections and the Jacobian come back evaluated at the result
    (``evaluate`` False: its pose only, RMS NaN, for :func:`evaluated` to finish if it is
    kept)."""
    import cv2

    image, K, D = cv_inputs(camera, corners_px)
    # (3, 1) float64 arrays: OpenCV refines them in place (1-D ones come back unchanged).
    rvec, tvec = start.rvec.reshape(3, 1).astype(float), start.tvec.reshape(3, 1).astype(float)
    cv2.solvePnPRefineLM(points_pad.reshape(-1, 1, 3), image.reshape(-1, 1, 2), K, D, rvec, tvec)
    refined = Candidate(rvec, tvec, math.nan)
    refined.__dict__["pose"] = CameraPose.from_rvec_tvec(rvec, tvec)
    return evaluated(camera, points_pad, corners_px, refined) if evaluate else refined


def evaluated(camera: CameraModel, points_pad: np.ndarray, corners_px: np.ndarray,
              refined: Candidate) -> Candidate:
    """A refined candidate (:func:`refine_lm`) with its projections, Jacobian and RMS."""
    pose = refined.pose
    projected, J = pixel_jacobian(camera, pose, points_pad, refined.rvec, refined.tvec)
    d = projected - corners_px
    out = Candidate(refined.rvec, refined.tvec, float(np.sqrt(np.vdot(d, d) / len(d))),
                    projected, J)
    out.__dict__["pose"] = pose  # already computed
    return out


def reprojection_rms_px(camera: CameraModel, pose: CameraPose, points_pad: np.ndarray,
                        corners_px: np.ndarray) -> float:
    """RMS distance (distorted pixels) between detected corners and the pose's projections."""
    projected = camera.project(pose.pad_to_cam(points_pad))
    return float(np.sqrt(np.mean(np.sum((projected - corners_px) ** 2, axis=1))))
