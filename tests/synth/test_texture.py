"""Procedural floors: seamless, seeded, and lying in the pad plane."""

import numpy as np
import pytest

from vlcli.geometry import look_down_pose
from vlcli.synth.texture import KINDS, Floor, floor_image, texture


@pytest.mark.parametrize("kind", KINDS)
def test_texture_tiles_seamlessly(kind):
    fine = texture(kind, 0, 256)[0][0]
    inner = np.abs(np.diff(fine, axis=1)).mean()
    seam = np.abs(fine[:, 0] - fine[:, -1]).mean()
    assert seam < 1.3 * inner
    assert fine.std() > 3


def test_floors_are_seeded():
    a, b, c = (texture("asphalt", s, 128)[0][0] for s in (1, 1, 2))
    assert np.array_equal(a, b) and not np.allclose(a, c)
    assert texture("concrete", 1, 128)[0][0].mean() > texture("asphalt", 1, 128)[0][0].mean() + 30


def test_floor_moves_with_the_camera(cameras):
    camera = cameras["pinhole"]  # f = 200 px: at 1 m height, 5 cm is 10 px
    floor = Floor("asphalt", seed=3, size_px=256)
    a = floor_image(floor, camera, look_down_pose(0.30, 0.10, 1.0))
    b = floor_image(floor, camera, look_down_pose(0.35, 0.10, 1.0))
    assert np.abs(b[:, :-10] - a[:, 10:]).max() < 0.5
    assert np.abs(b - a).mean() > 3  # it did move
    c = floor_image(floor, camera, look_down_pose(0.30, 0.10 - 0.05, 1.0))  # 5 cm toward -y
    assert np.abs(c[:-10, :] - a[10:, :]).max() < 0.5


def test_distant_floor_averages_instead_of_aliasing(cameras):
    camera = cameras["pinhole"]
    floor = Floor("asphalt", seed=0, size_px=256)  # 16 mm texels
    near = floor_image(floor, camera, look_down_pose(0, 0, 2.0))  # ~1 texel per pixel
    far = floor_image(floor, camera, look_down_pose(0, 0, 60.0))  # ~20 texels per pixel
    # Point-sampling 20 texels apart would make neighbouring pixels unrelated: as rough as
    # near or rougher. Averaged, the fine grain is gone and neighbours are alike.
    roughness = [np.abs(np.diff(im, axis=1)).mean() for im in (near, far)]
    assert roughness[1] < 0.3 * roughness[0]
    assert far.mean() == pytest.approx(near.mean(), abs=10)


def test_sky_above_the_horizon(cameras):
    image = floor_image(Floor(size_px=128), cameras["pinhole"], look_down_pose(0, 0, 1.5, 0, 85, 0),
                        sky=222.0)
    assert np.all(image[0] == 222.0)  # the top rows look above the horizon
    assert np.all(image[-1] != 222.0)
