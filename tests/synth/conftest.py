"""Small cameras, targets and a brute-force renderer to check the synthetic camera against."""

import numpy as np
import pytest

from vlcli.camera import FISHEYE, CameraModel
from vlcli.pad_drawing import sample
from vlcli.synth.lens import normalized

PINHOLE = CameraModel(240, 180, 200.0, 200.0, 119.5, 89.5, name="small-pinhole")
# Strong barrel distortion (about 9 px at the corners of this 240x180 image) and a fisheye.
STRONG = CameraModel(240, 180, 200.0, 200.0, 121.3, 88.2, (-0.35, 0.12, 0.001, -0.001, 0.0),
                     name="small-strong")
FISH = CameraModel(240, 180, 130.0, 130.0, 120.4, 89.6, (0.05, -0.01, 0.002, -0.001), FISHEYE,
                   name="small-fisheye")
CAMERAS = {"pinhole": PINHOLE, "strong": STRONG, "fisheye": FISH}


def brute_force(target, camera, pose, offsets, background=96.0):
    """Every sub-pixel ray undistorted by OpenCV (to convergence) and traced to the plane:
    slow and obviously right. ``offsets`` (ox, oy) are the sample positions in a pixel."""
    ox, oy = (np.asarray(a).ravel() for a in offsets)
    h, w = camera.height_px, camera.width_px
    vv, uu = np.mgrid[0:h, 0:w]
    u = (uu.reshape(-1, 1) + ox).ravel()
    v = (vv.reshape(-1, 1) + oy).ravel()
    xy = normalized(camera, np.column_stack([u, v]))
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
    grey = grey.reshape(h, w, n).mean(axis=2)
    cover = on.reshape(h, w, n).mean(axis=2)
    return grey + (1 - cover) * np.broadcast_to(background, (h, w))


@pytest.fixture
def reference():
    return brute_force


@pytest.fixture
def cameras():
    return CAMERAS