"""Seed 000's reverse self-positioning: where the camera is, from ground reference points.

Three modes, one result (:class:`CameraPosition`: the camera's ground projection ``x, y`` in
the references' frame and its height ``h`` above their plane, with a standard deviation):

- :func:`constant_altitude`: the height is given (rangefinder, autopilot). Without a camera
  file the homography leaves one unknown, the focal length (square pixels, principal point at
  the image centre); each focal length puts the camera at one height, so the given height picks
  it (seed 000's similar triangles: image scale over focal length is ground scale over height),
  and the ground projection follows. It works straight down, where the homography alone cannot
  tell the focal length.
- :func:`variable_altitude`: nothing given; the focal length from the homography
  (:mod:`.focal`), refused where the view does not determine it; or a focal length given.
- :func:`calibrated`: a camera file; planar PnP (IPPE, Levenberg-Marquardt), the baseline.

The reference points' pixel noise is their residuals pooled with a prior (``PRIOR_SIGMA_PX``
over ``PRIOR_DOF`` degrees of freedom), so that four references (no residual) still get one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vlcli.camera import CameraModel
from vlcli.errors import InputError
from vlcli.estimation.focal import (estimate_focal, homography_covariance,
                                    principal_point_sigma_px, propagate, require_focal)
from vlcli.estimation.planar import (GroundFit, camera_from_homography, image_centre_px,
                                     pose_from_homography)

PRIOR_SIGMA_PX = 0.5  # hand-measured or detected reference points, per axis
PRIOR_DOF = 2.0
CONTRADICTION_Z = 3.29  # two-sided 99.9 %
# What the principal point at the centre costs a real lens's focal length (bench/locate.py,
# seed 002's principal point: 7-8 %): a given height is checked against the geometry within it.
MODEL_FOCAL_SIGMA = 0.10
VARIABLE_REMEDY = "give the height (--height-m) or a camera file (--camera)"

CONSTANT_ALTITUDE, VARIABLE_ALTITUDE, CALIBRATED = \
    "constant-altitude", "variable-altitude", "calibrated"


@dataclass(frozen=True)
class CameraPosition:
    position_m: np.ndarray  # (x, y, h): ground projection in the references' frame, height
    sigma_m: np.ndarray  # (3,) one standard deviation each (0 for a given height)
    method: str
    sigma_px: float  # the reference points' pixel noise used
    focal_px: float | None = None
    focal_sigma_rel: float | None = None  # None: given (or a camera file)
    note: str = ""

    def to_json(self) -> dict:
        out = {"camera_position_m": [round(float(v), 6) for v in self.position_m],
               "camera_position_sigma_m": [round(float(v), 6) for v in self.sigma_m],
               "camera_position_method": self.method,
               "focal_px": None if self.focal_px is None else round(self.focal_px, 3)}
        if self.focal_sigma_rel is not None:
            out["focal_sigma_percent"] = round(100 * self.focal_sigma_rel, 3)
        if self.note:
            out["camera_position_note"] = self.note
        return out


def reference_sigma_px(rss_px2: float, dof: int) -> float:
    return math.sqrt((PRIOR_DOF * PRIOR_SIGMA_PX**2 + rss_px2) / (PRIOR_DOF + max(dof, 0)))


def _rss(fit: GroundFit) -> float:
    return float(np.sum(fit.residuals_px**2))


def _centre(pose) -> np.ndarray:
    c = np.array(pose.t_pad_cam_m, dtype=float)
    c[2] = abs(c[2])  # a mirrored (left-handed) references' frame puts the camera at z < 0
    return c


def _position(H_gi, size, focal_px) -> np.ndarray:
    return _centre(camera_from_homography(np.linalg.inv(H_gi), None, size, focal_px).pose)


def variable_altitude(fit: GroundFit, world_xy_m, image_size_px,
                      focal_px: float | None = None) -> CameraPosition:
    """Height and ground projection from the homography alone (``focal_px`` given, or
    estimated and required to be observable: :class:`.focal.FocalUnobservable` otherwise)."""
    H_gi = fit.H_ground_to_image
    sigma = reference_sigma_px(_rss(fit), 2 * len(world_xy_m) - 8)
    cov_h = homography_covariance(H_gi, world_xy_m, sigma)
    rel = None
    if focal_px is None:
        focal = estimate_focal(H_gi, cov_h, image_centre_px(image_size_px),
                               principal_point_sigma_px(image_size_px))
        require_focal(focal, VARIABLE_REMEDY)
        rel = focal.sigma_rel
    centre, cov = propagate(lambda H: _position(H, image_size_px, focal_px), H_gi, cov_h)
    f = focal_px if focal_px is not None else camera_from_homography(
        fit, None, image_size_px).focal_px
    return CameraPosition(centre, np.sqrt(np.clip(np.diag(cov), 0, None)), VARIABLE_ALTITUDE,
                          sigma, float(f), rel)


def _height(H_gi, pp, f: float) -> float:
    K = np.array([[f, 0.0, pp[0]], [0.0, f, pp[1]], [0.0, 0.0, 1.0]])
    return abs(float(pose_from_homography(H_gi, K).t_pad_cam_m[2]))


def _focal_for_height(H_gi, pp, height_m: float, near: float | None = None) -> float | None:
    """The focal length that puts the camera ``height_m`` above the plane: the root of
    ``h(f) = height`` nearest ``near`` (else the smallest: the branch where h grows with f, as
    it does for every view near straight down). None when no focal length gives that height."""
    from scipy.optimize import brentq

    def gap(log_f):
        return math.log(_height(H_gi, pp, math.exp(log_f)) / height_m)

    if near is not None:
        lo, hi = math.log(near) - 0.2, math.log(near) + 0.2
        if gap(lo) * gap(hi) < 0:
            return math.exp(brentq(gap, lo, hi, xtol=1e-12))
    scale = math.log(1000.0 * height_m / _height(H_gi, pp, 1000.0))  # h ~ f straight down
    grid = scale + np.linspace(-3.0, 3.0, 121)
    values = [gap(g) for g in grid]
    roots = [math.exp(brentq(gap, a, b, xtol=1e-12))
             for a, b, va, vb in zip(grid[:-1], grid[1:], values[:-1], values[1:]) if va * vb < 0]
    if not roots:
        return None
    if near is None:
        return roots[0]
    return min(roots, key=lambda f: abs(math.log(f / near)))


def constant_altitude(fit: GroundFit, world_xy_m, image_size_px, height_m: float,
                      source: str | None = None) -> CameraPosition:
    """The ground projection of a camera ``height_m`` above the references' plane; an
    :class:`InputError` when the geometry contradicts that height."""
    if not (math.isfinite(height_m) and height_m > 0):
        raise InputError(f"the height must be positive, got {height_m:g} m", source=source,
                         field="--height-m")
    H_gi = fit.H_ground_to_image
    pp = image_centre_px(image_size_px)
    sigma = reference_sigma_px(_rss(fit), 2 * len(world_xy_m) - 8)
    cov_h = homography_covariance(H_gi, world_xy_m, sigma)
    focal = estimate_focal(H_gi, cov_h, pp, principal_point_sigma_px(image_size_px))
    near = focal.f_px if focal.observable else None
    f = _focal_for_height(H_gi, pp, height_m, near)
    if f is None:
        raise InputError(f"the height {height_m:g} m contradicts the references: no focal length "
                         "puts the camera that high above them", source=source, field="--height-m")
    note = ""
    if focal.observable:
        z = abs(math.log(f / focal.f_px)) / math.hypot(focal.sigma_rel, MODEL_FOCAL_SIGMA)
        h_geometry = _height(H_gi, pp, focal.f_px)
        if z > CONTRADICTION_Z:
            raise InputError(
                f"the height {height_m:g} m contradicts the references, which put the camera at "
                f"{h_geometry:.3f} m (focal length {focal.f_px:.0f} px +- "
                f"{100 * focal.sigma_rel:.1f} % from their perspective; {height_m:g} m needs "
                f"{f:.0f} px)", source=source, field="--height-m")
        note = f"the references alone put the camera at {h_geometry:.3f} m"

    def ground(H):
        f_h = _focal_for_height(H, pp, height_m, f)
        return _position(H, image_size_px, f_h if f_h is not None else f)[:2]

    xy, cov = propagate(ground, H_gi, cov_h)
    return CameraPosition(np.array([xy[0], xy[1], height_m]),
                          np.append(np.sqrt(np.clip(np.diag(cov), 0, None)), 0.0),
                          CONSTANT_ALTITUDE, sigma, f, None, note)


def calibrated(world_xy_m, image_uv_px, camera: CameraModel) -> CameraPosition:
    """Planar PnP on the references with the camera file (distorted pixels in): the better of
    IPPE's two poses after Levenberg-Marquardt; covariance ``sigma^2 (J'J)^-1``."""
    from vlcli.estimation.jacobian import opencv_to_pad
    from vlcli.estimation.refine import ippe_candidates, refine_lm

    world = np.column_stack([world_xy_m, np.zeros(len(world_xy_m))])
    image = np.ascontiguousarray(image_uv_px, dtype=float)
    refined = [refine_lm(camera, world, image, c) for c in ippe_candidates(camera, world, image)]
    best = min(refined, key=lambda c: c.rms_px)
    sigma = reference_sigma_px(len(image) * best.rms_px**2, 2 * len(image) - 6)
    J = best.J @ opencv_to_pad(best.pose, best.rvec)
    cov = sigma**2 * np.linalg.pinv(J.T @ J)
    return CameraPosition(_centre(best.pose), np.sqrt(np.clip(np.diag(cov)[:3], 0, None)),
                          CALIBRATED, sigma, float(camera.fx))

