"""The camera the estimator is given: a calibration of the true camera, not the truth.

A calibration (``vl calibrate``, OpenCV's calibrateCamera on 20-40 views of a board) leaves
its parameters uncertain: the principal point by a few tenths of a pixel, the focal length by
about 0.1 %, the radial coefficients by a little (docs/synth.md, "An imperfect world", has the
sources). :func:`calibration_of` draws one such calibration from a seed; the projection of any
ray then differs from the true camera's by ~0.3 px per axis at the image centre and ~0.8 px at
the corners (:func:`projection_error_px` measures it).
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

from vlcli.camera import FISHEYE, CameraModel

DEFAULT_CENTRE_SIGMA_PX = 0.3  # principal point, per axis
DEFAULT_FOCAL_SIGMA = 0.001  # relative, fx and fy together (their ratio is well determined)
DEFAULT_ASPECT_SIGMA = 0.0002  # relative, fy / fx
DEFAULT_RADIAL_SIGMA_PX = 0.3  # k1's and k2's share of the error at the image corner
DEFAULT_RMS_PX = 0.35  # the reprojection RMS such a calibration reports


def calibration_of(camera: CameraModel, seed: int, *,
                   centre_sigma_px: float = DEFAULT_CENTRE_SIGMA_PX,
                   focal_sigma: float = DEFAULT_FOCAL_SIGMA,
                   aspect_sigma: float = DEFAULT_ASPECT_SIGMA,
                   radial_sigma_px: float = DEFAULT_RADIAL_SIGMA_PX,
                   rms_px: float = DEFAULT_RMS_PX) -> CameraModel:
    """``camera`` as a calibration measured it (seeded): intrinsics and the first two radial
    coefficients perturbed by independent Gaussians of the sigmas given; its metadata records
    the calibration's reprojection ``rms_px`` as ``vl calibrate`` does, and the projection
    uncertainty these sigmas give (``projection_sigma_px``, px per axis, RMS over the image),
    which the validity gate allows for. All sigmas 0: the true camera."""
    sigmas = (centre_sigma_px, focal_sigma, aspect_sigma, radial_sigma_px)
    out = _draw(camera, np.random.default_rng([seed, 0xCA1]), sigmas)
    metadata = dict(camera.metadata)
    metadata["rms_px"] = rms_px
    if camera.size_known:
        metadata["projection_sigma_px"] = round(_projection_sigma_px(camera, sigmas), 4)
    return dataclasses.replace(out, name=f"{camera.name} (calibrated, seed {seed})",
                               metadata=metadata)


def _draw(camera: CameraModel, rng: np.random.Generator, sigmas) -> CameraModel:
    centre_sigma_px, focal_sigma, aspect_sigma, radial_sigma_px = sigmas
    d_cx, d_cy, d_f, d_aspect, d_k1, d_k2 = rng.standard_normal(6)
    f = camera.fx * (1 + focal_sigma * d_f)
    fy = camera.fy * (1 + focal_sigma * d_f) * (1 + aspect_sigma * d_aspect)
    distortion = list(camera.distortion) + [0.0] * max(0, 2 - len(camera.distortion))
    if camera.size_known and radial_sigma_px > 0:
        # Normalised radius of the farthest image corner, and the pixels one unit of k1 (k2)
        # moves a point there: f r^3 (f r^5).
        r = max(np.hypot((u - camera.cx) / camera.fx, (v - camera.cy) / camera.fy)
                for u in (0, camera.width_px - 1) for v in (0, camera.height_px - 1))
        if camera.model == FISHEYE:
            r = float(np.arctan(r))
        per_k1, per_k2 = camera.fx * r ** 3, camera.fx * r ** 5
        distortion[0] += radial_sigma_px / np.sqrt(2) * d_k1 / per_k1
        distortion[1] += radial_sigma_px / np.sqrt(2) * d_k2 / per_k2
    return dataclasses.replace(
        camera, fx=f, fy=fy, cx=camera.cx + centre_sigma_px * d_cx,
        cy=camera.cy + centre_sigma_px * d_cy, distortion=tuple(float(v) for v in distortion))


@functools.lru_cache(maxsize=16)
def _projection_sigma_px(camera: CameraModel, sigmas, draws: int = 64) -> float:
    """The projection uncertainty such a calibration states (``projection_sigma_px``, as the
    gate reads it): px per image axis, RMS over the image, of where calibrations drawn with
    these sigmas put the true camera's rays."""
    u = np.linspace(0, camera.width_px - 1, 9)
    v = np.linspace(0, camera.height_px - 1, 5)
    grid = np.array(np.meshgrid(u, v)).reshape(2, -1).T
    rng = np.random.default_rng([0xCA1, 1])
    squares = [np.mean(projection_error_px(camera, _draw(camera, rng, sigmas), grid) ** 2) / 2
               for _ in range(draws)]
    return float(np.sqrt(np.mean(squares)))


def projection_error_px(true: CameraModel, calibrated: CameraModel,
                        pixels: np.ndarray) -> np.ndarray:
    """How far (N,) the calibrated camera projects the rays the true camera sees at
    ``pixels`` (N, 2)."""
    rays = true.undistort_points(np.asarray(pixels, float))
    again = calibrated.project(np.column_stack([rays, np.ones(len(rays))]))
    return np.hypot(*(again - pixels).T)
