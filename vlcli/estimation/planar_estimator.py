"""``planar``: seed 000 (:mod:`vlcli.estimation.planar`) on a pad's marker corners.

The ground homography of every detected corner is decomposed with the camera's K, or, without
a camera file, with a focal length estimated from the homography itself (square pixels,
principal point at the centre of the image, lens distortion ignored), which the estimate's
notes then say. No Levenberg-Marquardt on the pose: that is ``joint``.

The covariance is first-order: the corner noise (:mod:`.noise`) through the least-squares
homography (its Jacobian), then through the decomposition (central differences on H).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vlcli.camera import CameraModel
from vlcli.errors import InputError
from vlcli.estimation import noise
from vlcli.estimation.jacobian import rotation_vector
from vlcli.estimation.planar import (CameraFromGround, GroundFit, camera_from_homography,
                                     fit_ground_homography, homography_jacobian, ideal_pixels)
from vlcli.estimation.refine import reprojection_rms_px, stack
from vlcli.pad import Pad
from vlcli.types import Detection, PoseEstimate

_STEP = 1e-7  # relative step on the homography's entries


@dataclass(frozen=True)
class PlanarSolution:
    camera: CameraFromGround
    fit: GroundFit
    points_pad_m: np.ndarray
    corners_px: np.ndarray
    image_px: np.ndarray  # the corners as fitted: undistorted pixels with a camera file


class PlanarEstimator:
    name = "planar"

    def __init__(self, pad: Pad, camera: CameraModel | None,
                 image_size_px: tuple[int, int] | None = None) -> None:
        self.pad, self.camera, self.image_size_px = pad, camera, image_size_px

    def solve(self, detections: list[Detection], image_size_px=None) -> PlanarSolution | None:
        size = image_size_px or self.image_size_px
        if self.camera is None and size is None:
            raise InputError("the planar estimator without a camera file needs the image size "
                             "to estimate the focal length")
        points, corners = stack(detections)
        image = ideal_pixels(self.camera, corners) if self.camera is not None else corners
        try:
            fit = fit_ground_homography(points[:, :2], image)
        except InputError:
            return None  # fewer than 4 usable corners
        return PlanarSolution(camera_from_homography(fit, self.camera, size), fit, points,
                              corners, image)

    def estimate(self, detections: list[Detection], attitude=None,
                 image_size_px=None) -> PoseEstimate | None:
        if not detections:
            return None
        solution = self.solve(detections, image_size_px)
        if solution is None:
            return None
        size = image_size_px or self.image_size_px
        fit, points, corners = solution.fit, solution.points_pad_m, solution.corners_px
        sq = np.sum(fit.residuals_px**2, axis=1)
        share = max(2 * len(points) - 8, 0) / len(points)  # residual dof per point
        sigma, i = [], 0
        for d in detections:
            count = len(d.points_pad_m)
            s = noise.corner_sigma_px(noise.side_px(corners[i:i + count]),
                                      float(sq[i:i + count].sum()), count * share)
            sigma += [s] * count
            i += count
        sigma = np.array(sigma)
        cov = self._covariance(fit.H_ground_to_image, points[:, :2], sigma, size)
        pose = solution.camera.pose
        notes = []
        if self.camera is not None:
            rms = reprojection_rms_px(self.camera, pose, points, corners)
        else:
            rms = fit.rms_px
            cx, cy = solution.camera.principal_point_px
            notes.append(f"uncalibrated: focal length estimated from the homography, "
                         f"f = {solution.camera.focal_px:.1f} px (square pixels, principal "
                         f"point at the image centre ({cx:g}, {cy:g}), lens distortion ignored)")
        return PoseEstimate(pose.R_pad_cam, pose.t_pad_cam_m, cov,
                            tuple(d.marker_id for d in detections), rms, self.name, tuple(notes))

    def _covariance(self, H_gi: np.ndarray, world: np.ndarray, sigma_px: np.ndarray, size):
        H_gi = H_gi / H_gi[2, 2]
        h = H_gi.ravel()
        _, Jh = homography_jacobian(H_gi, world)
        inv = np.linalg.pinv(Jh.T @ Jh)
        s2 = np.repeat(sigma_px**2, 2)
        cov_h = inv @ ((Jh * s2[:, None]).T @ Jh) @ inv  # unweighted least squares, sandwich
        G = np.zeros((6, 8))
        for k in range(8):
            step = _STEP * max(abs(h[k]), 1e-3)
            poses = []
            for sign in (1.0, -1.0):
                hk = h.copy()
                hk[k] += sign * step
                poses.append(camera_from_homography(np.linalg.inv(hk.reshape(3, 3)),
                                                    self.camera, size).pose)
            plus, minus = poses
            G[:3, k] = (plus.t_pad_cam_m - minus.t_pad_cam_m) / (2 * step)
            G[3:, k] = rotation_vector(plus.R_pad_cam @ minus.R_pad_cam.T) / (2 * step)
        return G @ cov_h @ G.T
