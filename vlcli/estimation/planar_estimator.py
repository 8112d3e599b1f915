"""``planar``: seed 000 (:mod:`vlcli.estimation.planar`) on a pad's marker corners.

The ground homography of every detected corner is decomposed with the camera's K, or, without
a camera file, with the principal point at the centre of the image, lens distortion ignored,
and a focal length given (``focal_px``, or ``fov_deg``: the horizontal field of view) or else
estimated from the homography itself, which the estimate's notes then say. An estimated focal
length must be observable (:mod:`.focal`): looking almost straight down, it is not, and the
estimate is refused (:class:`~vlcli.estimation.focal.FocalUnobservable`) rather than reported
wrong. No Levenberg-Marquardt on the pose: that is ``joint``.

The covariance is first-order: the corner noise (:mod:`.noise`) through the least-squares
homography (its Jacobian), then through the decomposition (central differences on H).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vlcli.camera import CameraModel
from vlcli.errors import InputError
from vlcli.estimation import noise
from vlcli.estimation.focal import (estimate_focal, focal_from_fov_px, homography_covariance,
                                    principal_point_sigma_px, propagate, require_focal)
from vlcli.estimation.jacobian import rotation_vector
from vlcli.estimation.planar import (CameraFromGround, GroundFit, camera_from_homography,
                                     fit_ground_homography, ideal_pixels, image_centre_px)
from vlcli.estimation.refine import reprojection_rms_px, stack
from vlcli.pad import Pad
from vlcli.types import Detection, PoseEstimate

REMEDY = ("give the focal length (--focal-px, or the field of view --fov-deg) or a camera file "
          "(--camera)")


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
                 image_size_px: tuple[int, int] | None = None, focal_px: float | None = None,
                 fov_deg: float | None = None) -> None:
        if camera is not None and (focal_px is not None or fov_deg is not None):
            raise InputError("a focal length (--focal-px, --fov-deg) is for the uncalibrated "
                             "path; the camera file already gives it")
        if focal_px is not None and fov_deg is not None:
            raise InputError("give the focal length (--focal-px) or the field of view "
                             "(--fov-deg), not both")
        if focal_px is not None and not (np.isfinite(focal_px) and focal_px > 0):
            raise InputError(f"the focal length must be positive, got {focal_px:g} px",
                             field="--focal-px")
        if fov_deg is not None and not (0 < fov_deg < 180):
            raise InputError(f"the field of view must be between 0 and 180 deg, got {fov_deg:g}",
                             field="--fov-deg")
        self.pad, self.camera, self.image_size_px = pad, camera, image_size_px
        self.focal_px, self.fov_deg = focal_px, fov_deg

    def _given_focal_px(self, size) -> float | None:
        if self.fov_deg is not None:
            return focal_from_fov_px(self.fov_deg, size[0])
        return self.focal_px

    def _fit(self, detections: list[Detection], size):
        if self.camera is None and size is None:
            raise InputError("the planar estimator without a camera file needs the image size "
                             "to estimate the focal length")
        points, corners = stack(detections)
        image = ideal_pixels(self.camera, corners) if self.camera is not None else corners
        try:
            return points, corners, image, fit_ground_homography(points[:, :2], image)
        except InputError:
            return None  # fewer than 4 usable corners

    def solve(self, detections: list[Detection], image_size_px=None) -> PlanarSolution | None:
        """The homography and its decomposition, the focal length (if estimated) not gated."""
        size = image_size_px or self.image_size_px
        fitted = self._fit(detections, size)
        if fitted is None:
            return None
        points, corners, image, fit = fitted
        focal = None if self.camera is not None else self._given_focal_px(size)
        return PlanarSolution(camera_from_homography(fit, self.camera, size, focal), fit, points,
                              corners, image)

    def estimate(self, detections: list[Detection], attitude=None,
                 image_size_px=None) -> PoseEstimate | None:
        if not detections:
            return None
        size = image_size_px or self.image_size_px
        fitted = self._fit(detections, size)
        if fitted is None:
            return None
        points, corners, _, fit = fitted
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
        cov_h = homography_covariance(fit.H_ground_to_image, points[:, :2], sigma)
        given = None if self.camera is not None else self._given_focal_px(size)
        notes = []
        if self.camera is None and given is None:
            focal = estimate_focal(fit.H_ground_to_image, cov_h, image_centre_px(size),
                                   principal_point_sigma_px(size))
            require_focal(focal, REMEDY)
        solution = PlanarSolution(camera_from_homography(fit, self.camera, size, given), fit,
                                  points, corners, fitted[2])
        if self.camera is None and given is None:
            cx, cy = solution.camera.principal_point_px
            notes.append(f"uncalibrated: focal length estimated from the homography, "
                         f"f = {solution.camera.focal_px:.1f} px +- "
                         f"{100 * focal.sigma_rel:.1f} % (square pixels, principal "
                         f"point at the image centre ({cx:g}, {cy:g}), lens distortion ignored)")
        elif self.camera is None:
            cx, cy = solution.camera.principal_point_px
            notes.append(f"uncalibrated: focal length given, f = {given:.1f} px (principal point "
                         f"at the image centre ({cx:g}, {cy:g}), lens distortion ignored)")
        pose = solution.camera.pose
        cov = self._covariance(fit.H_ground_to_image, cov_h, pose, size, given)
        if self.camera is not None:
            rms = reprojection_rms_px(self.camera, pose, points, corners)
        else:
            rms = fit.rms_px
        return PoseEstimate(pose.R_pad_cam, pose.t_pad_cam_m, cov,
                            tuple(d.marker_id for d in detections), rms, self.name, tuple(notes))

    def _covariance(self, H_gi: np.ndarray, cov_h: np.ndarray, pose, size, focal_px):
        """The homography's covariance through the decomposition (the focal length, when it is
        estimated, re-estimated from each perturbed homography)."""
        R0 = pose.R_pad_cam

        def pose_vector(H):
            p = camera_from_homography(np.linalg.inv(H), self.camera, size, focal_px).pose
            return np.concatenate([p.t_pad_cam_m, rotation_vector(p.R_pad_cam @ R0.T)])

        return propagate(pose_vector, H_gi, cov_h)[1]
