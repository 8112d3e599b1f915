"""Small cameras and targets, and the brute-force renderer, to check the synthetic camera."""

import pytest

from vlcli.camera import FISHEYE, CameraModel
from support.reference import trace_every_sample

PINHOLE = CameraModel(240, 180, 200.0, 200.0, 119.5, 89.5, name="small-pinhole")
# Strong barrel distortion (about 9 px at the corners of this 240x180 image) and a fisheye.
STRONG = CameraModel(240, 180, 200.0, 200.0, 121.3, 88.2, (-0.35, 0.12, 0.001, -0.001, 0.0),
                     name="small-strong")
FISH = CameraModel(240, 180, 130.0, 130.0, 120.4, 89.6, (0.05, -0.01, 0.002, -0.001), FISHEYE,
                   name="small-fisheye")
CAMERAS = {"pinhole": PINHOLE, "strong": STRONG, "fisheye": FISH}


@pytest.fixture
def reference():
    return trace_every_sample


@pytest.fixture
def cameras():
    return CAMERAS