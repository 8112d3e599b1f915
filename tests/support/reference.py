"""The slow, obviously right renderer the fast ones are checked against: every sub-pixel ray
undistorted and traced to the plane, no shortcuts."""

from __future__ import annotations

import numpy as np

from vlcli.camera import CameraModel
from vlcli.geometry import CameraPose
from vlcli.pad.drawing import sample
from vlcli.synth.lens import normalized
from vlcli.synth.target import PlanarTarget


def trace_every_sample(target: PlanarTarget, camera: CameraModel, pose: CameraPose, offsets,
                       background: float = 96.0, converged: bool = True) -> np.ndarray:
    """The image (float, 0-255) with each pixel the mean of its rays at ``offsets`` (ox, oy)
    within the pixel. ``converged=False`` undistorts with OpenCV's default five iterations,
    as vl's first renderer did."""
    import cv2

    ox, oy = (np.asarray(a).ravel() for a in offsets)
    h, w = camera.height_px, camera.width_px
    vv, uu = np.mgrid[0:h, 0:w]
    px = np.column_stack([(uu.reshape(-1, 1) + ox).ravel(), (vv.reshape(-1, 1) + oy).ravel()])
    if converged:
        xy = normalized(camera, px)
    else:
        xy = cv2.undistortPoints(px.reshape(-1, 1, 2), camera.K, camera.D).reshape(-1, 2)
    d = np.column_stack([xy, np.ones(len(xy))]) @ pose.R_pad_cam.T
    t = pose.t_pad_cam_m
    with np.errstate(divide="ignore", invalid="ignore"):
        s = -t[2] / d[:, 2]
    x, y = t[0] + s * d[:, 0], t[1] + s * d[:, 1]
    xmin, ymin, xmax, ymax = target.bounds_m
    on = (s > 0) & (x >= xmin) & (x <= xmax) & (y >= ymin) & (y <= ymax)
    grey = np.zeros(len(x))
    grey[on] = sample(list(target.shapes), x[on], y[on])
    n = len(ox)
    cover = on.reshape(h, w, n).mean(axis=2)
    return grey.reshape(h, w, n).mean(axis=2) + (1 - cover) * np.broadcast_to(background, (h, w))
