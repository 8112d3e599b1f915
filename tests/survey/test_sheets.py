"""Which sheet holds which marker: the cut lines of `vl make-pad`'s tiling."""

import numpy as np

from vlcli.pad import pdf as pad_pdf
from vlcli.pad.resolve import resolve_pad
from vlcli.survey.sheets import tiling


def test_aruco_8_on_a4_puts_each_marker_on_its_sheet():
    pad = resolve_pad("aruco-8")
    t = tiling(pad, "a4")
    assert (t.layout.columns, t.layout.rows) == (9, 6) and len(t.sheets) == 54
    homes = {m.id: [(s.number, round(share, 3)) for s, share in t.shares(m)] for m in pad.markers}
    # marker 1 (0, 380): column 5 (x from -87.5 to 87.5 mm), row 2 (y from 249 to 498 mm)
    assert homes[1] == [(14, 1.0)]
    assert homes[4] == [(41, 1.0)]
    assert homes[2] == [(25, 1.0)] and homes[7] == [(21, 1.0)]
    # the cut between rows 3 and 4 runs through the pad's centre, so through markers 246, 164
    assert [n for n, _ in homes[246]] == [23, 32] and [n for n, _ in homes[164]] == [23, 32]
    assert abs(homes[246][0][1] - 0.5) < 0.05
    assert t.sheets[13].label == "sheet 14 (row 2 / col 5)"


def test_sheet_areas_are_the_pad_between_the_cut_lines():
    pad = resolve_pad("aruco-8")
    t = tiling(pad, "a4")
    overlap = pad_pdf.DEFAULT_OVERLAP_MM / 1000
    s22 = t.sheets[1 * 9 + 1]  # row 2, col 2: cut on every side
    window = t.layout.sheet(2, 2).window_m
    assert np.allclose(s22.area_m, (window[0] + overlap / 2, window[1] + overlap / 2,
                                    window[2] - overlap / 2, window[3] - overlap / 2))
    # neighbours meet exactly at the cut line, and the pad points each side land on each
    right = t.sheets[1 * 9 + 2]
    assert right.area_m[0] == s22.area_m[2]
    x = s22.area_m[2]
    y = (s22.area_m[1] + s22.area_m[3]) / 2
    assert list(t.sheet_at(np.array([[x - 1e-4, y], [x + 1e-4, y]]))) == [10, 11]
    # the outer sheets reach to their window's edge
    assert t.sheets[0].area_m[0] == t.layout.sheets[0].window_m[0]
    assert t.sheets[0].area_m[3] == t.layout.sheets[0].window_m[3]


def test_a_pad_on_one_sheet_is_not_tiled():
    pad = resolve_pad("aruco-single")  # 220 mm with its margin: one A3 sheet
    t = tiling(pad, "a3")
    assert not t.tiled and len(t.sheets) == 1
    assert [(s.number, share) for s, share in t.shares(pad.markers[0])] == [(1, 1.0)]
