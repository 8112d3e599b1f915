import numpy as np
import pytest

from vlcli.pad.resolve import resolve_pad
from vlcli.pad.sheets import print_layout, region_index, visible_m


def test_the_visible_regions_tile_the_pad_between_the_cut_lines():
    pad = resolve_pad("aruco-8")
    layout = print_layout(pad, "a4")
    assert layout.tiled
    regions = [visible_m(layout, s) for s in layout.sheets]
    # neighbours meet in the middle of their overlap: no gap, no double cover
    for s, r in zip(layout.sheets, regions):
        if s.col < layout.columns:
            right = regions[layout.sheets.index(layout.sheet(s.row, s.col + 1))]
            assert r[2] == pytest.approx(right[0])
            assert r[2] == pytest.approx(s.window_m[2] - layout.overlap_mm / 2000)
    area = sum((x1 - x0) * (y1 - y0) for x0, y0, x1, y1 in regions)
    x0, y0, x1, y1 = (min(r[0] for r in regions), min(r[1] for r in regions),
                      max(r[2] for r in regions), max(r[3] for r in regions))
    assert area == pytest.approx((x1 - x0) * (y1 - y0))


def test_a_point_takes_the_region_holding_it_or_the_nearest():
    regions = [(0, 0, 1, 1), (1, 0, 2, 1)]
    got = region_index(regions, np.array([[0.5, 0.5], [1.5, 0.2], [5.0, 0.5], [-3, 0.5]]))
    assert got.tolist() == [0, 1, 1, 0]
