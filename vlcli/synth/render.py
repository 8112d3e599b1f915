"""Exact rendering of a planar target by a camera model from a pose.

Every output pixel is the mean of ``oversample``² rays through the lens model (distortion
included); each ray meets the plane z = 0 and takes the printed grey level there, so what a
test measures against (:func:`project`) is exact by construction.
"""

from __future__ import annotations

import functools

import numpy as np

from vlcli.camera import CameraModel
from vlcli.geometry import CameraPose
from vlcli.pad_drawing import sample
from vlcli.synth.target import PlanarTarget


@functools.lru_cache(maxsize=8)
def _rays(camera: CameraModel, oversample: int) -> np.ndarray:
    """Normalised undistorted ray directions (H*k, W*k, 3) for sub-pixel sample points."""
    k = oversample
    offsets = (np.arange(k) + 0.5) / k - 0.5
    u = (np.arange(camera.width_px)[:, None] + offsets[None, :]).ravel()
    v = (np.arange(camera.height_px)[:, None] + offsets[None, :]).ravel()
    uu, vv = np.meshgrid(u, v)
    xy = camera.undistort_points(np.column_stack([uu.ravel(), vv.ravel()]))
    rays = np.column_stack([xy, np.ones(len(xy))]).reshape(len(v), len(u), 3)
    rays.setflags(write=False)
    return rays


def render(target: PlanarTarget, camera: CameraModel, pose: CameraPose, *, oversample: int = 3,
           background: float | np.ndarray = 96.0) -> np.ndarray:
    """The ideal image (float32, 0-255 scale, no noise) of ``target`` seen from ``pose``.

    ``background`` is the grey level off the printed sheet: a number, or an image of the
    output size (a textured floor, see :mod:`vlcli.synth.effects`).
    """
    k = max(1, int(oversample))
    rays = _rays(camera, k)
    d = rays @ pose.R_pad_cam.T  # ray directions in the pad frame
    t = pose.t_pad_cam_m
    with np.errstate(divide="ignore", invalid="ignore"):
        s = -t[2] / d[..., 2]
    x = t[0] + s * d[..., 0]
    y = t[1] + s * d[..., 1]
    xmin, ymin, xmax, ymax = target.bounds_m
    on_sheet = (s > 0) & (x >= xmin) & (x <= xmax) & (y >= ymin) & (y <= ymax)
    values = np.zeros(x.shape, dtype=np.float32)
    values[on_sheet] = sample(list(target.shapes), x[on_sheet], y[on_sheet])
    h, w = camera.height_px, camera.width_px
    sheet = on_sheet.reshape(h, k, w, k).mean(axis=(1, 3), dtype=np.float32)
    image = values.reshape(h, k, w, k).mean(axis=(1, 3), dtype=np.float32)
    bg = np.broadcast_to(np.asarray(background, dtype=np.float32), (h, w))
    # Pixels straddling the sheet's edge mix sheet and floor in proportion.
    return image + (1.0 - sheet) * bg


def project(points_pad: np.ndarray, camera: CameraModel, pose: CameraPose) -> np.ndarray:
    """Exact pixel positions (N, 2) of pad-frame points (N, 3): the render's ground truth."""
    return camera.project(pose.pad_to_cam(points_pad))
