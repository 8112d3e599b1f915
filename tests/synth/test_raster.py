"""Exact polygon filling: a pixel is painted when its centre is strictly inside."""

import numpy as np
import pytest

from vlcli.synth.raster import paint


def centre_rule(polygon, h, w):
    """Even-odd point-in-polygon test at every pixel centre."""
    yy, xx = np.mgrid[0:h, 0:w].astype(float)
    inside = np.zeros((h, w), bool)
    for i in range(len(polygon)):
        (x0, y0), (x1, y1) = polygon[i], polygon[(i + 1) % len(polygon)]
        if y0 == y1:
            continue
        rows = ((y0 <= yy) & (yy < y1)) | ((y1 <= yy) & (yy < y0))
        inside ^= rows & (xx < x0 + (yy - y0) / (y1 - y0) * (x1 - x0))
    return inside


def random_polygon(rng, convex):
    centre = rng.uniform(-20, 100, 2)
    m = int(rng.integers(3, 30))
    angles = np.sort(rng.uniform(0, 2 * np.pi, m))
    radius = rng.uniform(0.2, 50) * (1.0 if convex else rng.uniform(0.3, 1.0, m))
    squash = rng.uniform(0.05, 1.0)  # includes slivers thinner than a pixel
    poly = centre + np.column_stack([radius * np.cos(angles), squash * radius * np.sin(angles)])
    return poly if rng.random() < 0.5 else poly[::-1]


@pytest.mark.parametrize("convex", [True, False])
def test_paint_fills_exactly_the_pixel_centres_inside(convex):
    rng = np.random.default_rng(3)
    h, w = 70, 90
    painted = 0
    for _ in range(150):
        poly = random_polygon(rng, convex)
        image = paint(np.zeros((h, w), np.uint8), [poly], [1])
        expected = centre_rule(poly, h, w)
        assert np.array_equal(image.astype(bool), expected)
        painted += expected.sum()
    assert painted > 10_000  # the polygons did cover the image


def test_later_polygons_paint_over_earlier_ones():
    square = np.array([[10.2, 10.2], [50.7, 10.2], [50.7, 40.3], [10.2, 40.3]])
    inner = np.array([[20.5, 15.5], [30.5, 15.5], [30.5, 25.5], [20.5, 25.5]])
    image = paint(np.zeros((60, 60), np.uint8), [square, inner], [200, 50])
    assert image[30, 40] == 200 and image[20, 25] == 50 and image[5, 5] == 0
    assert (image == 50).sum() == 10 * 10


def test_scale_samples_a_finer_grid_of_the_same_image():
    # At scale k, fine pixel (i, j) is the output point ((i + 0.5) / k - 0.5, ...).
    poly = np.array([[3.3, 2.1], [12.8, 4.4], [9.1, 11.7]])
    k = 4
    fine = paint(np.zeros((16 * k, 16 * k), np.uint8), [poly], [1], scale=k)
    expected = centre_rule((poly + 0.5) * k - 0.5, 16 * k, 16 * k)
    assert np.array_equal(fine.astype(bool), expected)
