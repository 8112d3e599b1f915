"""Surveyed ground points as a camera sees them: seed 000's reference points with exact truth.

:func:`ground_references` draws image points uniformly over the frame (a margin kept), puts
each on the ground plane z = 0 where its ray meets it, and returns the ground points with
their exact projections and a seeded noisy copy, so that a test or bench knows the camera's
true position exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vlcli.camera import CameraModel
from vlcli.geometry import CameraPose


@dataclass(frozen=True)
class GroundReferences:
    world_xy_m: np.ndarray  # (N, 2) on the ground plane
    exact_px: np.ndarray  # (N, 2) their projections (distorted pixels)
    observed_px: np.ndarray  # (N, 2) with the pixel noise


def ground_references(camera: CameraModel, pose: CameraPose, count: int, sigma_px: float,
                      rng: np.random.Generator, margin_px: float = 20.0) -> GroundReferences:
    """``count`` ground points spread over the view of ``camera`` from ``pose`` (which must see
    the ground everywhere in the frame)."""
    lo = [margin_px, margin_px]
    hi = [camera.width_px - 1 - margin_px, camera.height_px - 1 - margin_px]
    uv = rng.uniform(lo, hi, (count, 2))
    rays_cam = np.column_stack([camera.undistort_points(uv), np.ones(count)])
    rays = rays_cam @ pose.R_pad_cam.T
    if np.any(rays[:, 2] >= 0):
        raise ValueError("part of the frame does not look at the ground")
    s = -pose.t_pad_cam_m[2] / rays[:, 2]
    world = pose.t_pad_cam_m[:2] + s[:, None] * rays[:, :2]
    exact = camera.project(pose.pad_to_cam(np.column_stack([world, np.zeros(count)])))
    return GroundReferences(world, exact, exact + rng.normal(0.0, sigma_px, exact.shape))
