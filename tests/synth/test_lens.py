"""The lens model inverted exactly: the renderer's rays land where CameraModel.project says."""

import numpy as np
import pytest

from vlcli.camera import FISHEYE, CameraModel
from vlcli.camera.file import load_camera
from vlcli.synth.lens import distort, lens, normalized, subpixel_normalized

MODELS = {
    "seed-002": load_camera("seed-002").scaled(640, 360),
    "plumb_bob": CameraModel(320, 240, 200, 210, 161.2, 118.7, (-0.35, 0.12, 0.001, -0.001, 0.02)),
    "rational": CameraModel(320, 240, 200, 200, 160, 120,
                            (-0.3, 0.1, 0.001, -0.001, 0.01, 0.05, 0.01, 0.002)),
    "thin_prism": CameraModel(320, 240, 200, 200, 160, 120,
                              (-0.3, 0.1, 0.001, -0.001, 0.01, 0.05, 0.01, 0.002,
                               0.001, -0.001, 0.002, 5e-4)),
    "fisheye": CameraModel(320, 240, 150, 150, 160, 120, (0.05, -0.01, 0.002, -0.001), FISHEYE),
}


@pytest.mark.parametrize("name", MODELS)
def test_distort_is_opencvs_projection(name):
    camera = MODELS[name]
    xy = np.random.default_rng(0).uniform(-1.2, 1.2, (5000, 2))
    expected = camera.project(np.column_stack([xy, np.ones(len(xy))]))
    assert np.abs(distort(camera, xy) - expected).max() < 1e-9


@pytest.mark.parametrize("name", MODELS)
def test_subpixel_rays_invert_the_projection(name):
    camera = MODELS[name]
    rng = np.random.default_rng(1)
    px = rng.uniform([0, 0], [camera.width_px - 1, camera.height_px - 1], (20000, 2))
    xy = subpixel_normalized(camera, px[:, 0], px[:, 1])
    back = camera.project(np.column_stack([xy, np.ones(len(xy))]))
    assert np.abs(back - px).max() < 1e-5


def test_view_box_holds_every_pixel_ray():
    camera = MODELS["plumb_bob"]
    xmin, xmax, ymin, ymax = lens(camera).box
    corners = lens(camera).corners_xy.reshape(-1, 2)
    assert xmin < corners[:, 0].min() and corners[:, 0].max() < xmax
    assert ymin < corners[:, 1].min() and corners[:, 1].max() < ymax
    # and a point on the box's edge projects outside the image
    edge = np.array([[xmin, 0.0], [xmax, 0.0], [0.0, ymin], [0.0, ymax]])
    px = distort(camera, edge)
    outside = (px[:, 0] < 0) | (px[:, 0] > camera.width_px - 1) | (px[:, 1] < 0) \
        | (px[:, 1] > camera.height_px - 1)
    assert outside.all()


def test_normalized_round_trip_is_converged():
    camera = MODELS["fisheye"]
    px = np.array([[0.0, 0.0], [319.0, 239.0], [10.5, 200.25]])
    n = normalized(camera, px)
    assert np.abs(camera.project(np.column_stack([n, np.ones(3)])) - px).max() < 1e-9


@pytest.mark.parametrize("name", MODELS)
def test_every_pixel_corner_ray_projects_back_onto_its_corner(name):
    # the table is built from a coarse OpenCV inversion polished by Newton steps: every one of
    # its rays must still be the exact inverse, to far below the renderer's needs
    camera = MODELS[name]
    grid = lens(camera).corners_xy
    h, w = camera.height_px, camera.width_px
    uu, vv = np.meshgrid(np.arange(w + 1) - 0.5, np.arange(h + 1) - 0.5)
    back = camera.project(np.column_stack([grid.reshape(-1, 2), np.ones((h + 1) * (w + 1))]))
    assert np.abs(back - np.column_stack([uu.ravel(), vv.ravel()])).max() < 1e-8
