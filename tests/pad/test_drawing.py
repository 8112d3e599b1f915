"""Pad shapes and rasters: exact by construction."""

import numpy as np
import pytest

from vlcli.pad import dictionaries
from vlcli.detection.aruco import detect_pad_markers
from vlcli.pad import Marker, Pad
from vlcli.pad.drawing import BLACK, WHITE, Grid, Polygon, pad_shapes, rasterize, sample
from vlcli.pad.resolve import resolve_pad


def test_marker_cells_land_where_the_dictionary_says():
    marker = Marker(3, 0.08, (0.02, -0.01), "DICT_6X6_250", rotation_rad=np.radians(30))
    pad = Pad("one", markers=(marker,), bounds_m=(-0.1, -0.1, 0.1, 0.1))
    cells = dictionaries.marker_cells("DICT_6X6_250", 3)
    n = cells.shape[0]
    cell = marker.size_m / n
    rows, cols = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    local = np.column_stack([(-marker.size_m / 2 + (cols.ravel() + 0.5) * cell),
                             (marker.size_m / 2 - (rows.ravel() + 0.5) * cell)])
    centres = marker.to_pad(local)
    values = sample(pad_shapes(pad), centres[:, 0], centres[:, 1])
    assert (values == cells.ravel()).all()


def test_grid_polygons_paint_the_same_as_the_grid():
    marker = Marker(17, 0.05, (0.0, 0.0), "DICT_4X4_50", rotation_rad=0.4)
    (grid,) = [s for s in pad_shapes(Pad("p", markers=(marker,))) if isinstance(s, Grid)]
    rng = np.random.default_rng(0)
    x, y = rng.uniform(-0.04, 0.04, (2, 20000))
    assert (sample([grid], x, y) == sample(grid.polygons(), x, y)).all()


def test_raster_pixel_convention_is_exact():
    square = Polygon(np.array([[0.0, 0.0], [10, 0], [10, 10], [0, 10]]), BLACK)
    image = rasterize(None, 1.0, bounds_m=(-5, -5, 25, 25), shapes=[square])
    cols = np.where(image.min(axis=0) == BLACK)[0]
    rows = np.where(image.min(axis=1) == BLACK)[0]
    assert (cols[0], cols[-1], rows[0], rows[-1]) == (5, 14, 15, 24)
    half = rasterize(None, 1.0, bounds_m=(-5, -5, 25, 25), shapes=[square], oversample=4)
    assert half[20, 4] == WHITE and half[20, 5] == BLACK


def test_ring_is_an_annulus():
    pad = resolve_pad("aruco-8")
    (ring,) = pad.rings
    r = np.array([ring.inner_radius_m - 1e-4, ring.inner_radius_m + 1e-4, ring.radius_m - 1e-4,
                  ring.radius_m + 1e-4])
    assert list(sample(pad_shapes(pad), r, np.zeros(4))) == [WHITE, BLACK, BLACK, WHITE]


@pytest.mark.parametrize("name, px_per_m", [("aruco-8", 2500), ("aruco-nested", 4000)])
def test_every_marker_is_found_in_a_raster_nested_ones_included(name, px_per_m):
    pad = resolve_pad(name)
    image = rasterize(pad, px_per_m)
    hits = detect_pad_markers(image, pad)
    # every marker, nested ones included (aruco-nested's 14 mm marker is 56 px here)
    assert {h.marker.id for h in hits} == {m.id for m in pad.markers}
    xmin, _, _, ymax = pad.bounds_m
    for hit in hits:
        truth = hit.marker.corners_pad_m()
        px = np.column_stack([(truth[:, 0] - xmin) * px_per_m - 0.5, (ymax - truth[:, 1]) * px_per_m - 0.5])
        assert np.abs(hit.corners_px - px).max() < 0.6
