"""The pad as built: seeded sheet errors move exactly the markers on each sheet."""

import math

import numpy as np
import pytest

from vlcli.pad import pdf
from vlcli.pad.resolve import resolve_pad
from vlcli.synth.as_built import (
    build,
    joints_from_centre,
    pad_as_built,
    printed_pad_file,
    sheet_regions,
)


@pytest.fixture(scope="module")
def pad():
    return resolve_pad("aruco-8")


def test_visible_regions_tile_the_pad_like_make_pad(pad):
    layout = pdf.plan_layout(pdf.pad_artwork(pad), pdf.parse_page("a4"))
    regions = sheet_regions(pad)
    assert len(regions) == len(layout.sheets) > 1
    half = layout.overlap_mm / 2000
    for region, sheet in zip(regions, layout.sheets):
        x0, y0, x1, y1 = sheet.window_m
        last_col, last_row = sheet.col == layout.columns, sheet.row == layout.rows
        assert region.visible_m[0] == pytest.approx(x0 + (half if sheet.col > 1 else 0))
        assert region.visible_m[1] == pytest.approx(y0 + (0 if last_row else half))
        assert region.visible_m[2] == pytest.approx(x1 - (0 if last_col else half))
        assert region.visible_m[3] == pytest.approx(y1 - (half if sheet.row > 1 else 0))
    # Neighbours meet on the cut line, the middle of their overlap: no gap, no overlap.
    cols = layout.columns
    for k, region in enumerate(regions[:-1]):
        if (k + 1) % cols:
            assert regions[k + 1].visible_m[0] == pytest.approx(region.visible_m[2])
        if k + cols < len(regions):
            assert regions[k + cols].visible_m[3] == pytest.approx(region.visible_m[1])


def test_each_marker_moves_exactly_with_its_sheet(pad):
    built = build(pad, seed=3, sheet_sigma_mm=2.0, sheet_sigma_deg=0.3, scale_sigma=0.004)
    assert built.scale != 1.0
    moved_sheets = set()
    for i, (nominal, true) in enumerate(zip(pad.markers, built.pad.markers)):
        sheet = built.sheets[built.marker_sheets[i]]
        x0, y0, x1, y1 = sheet.visible_m
        assert x0 <= nominal.center_m[0] <= x1 and y0 <= nominal.center_m[1] <= y1
        c = built.scale * np.array(sheet.centre_m)
        th = sheet.rotation_rad
        rot = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
        want = rot @ (built.scale * np.array(nominal.center_m) - c) + c + sheet.shift_m
        np.testing.assert_allclose(true.center_m, want, atol=1e-12)
        assert true.rotation_rad == pytest.approx(nominal.rotation_rad + th, abs=1e-15)
        assert true.size_m == pytest.approx(nominal.size_m * built.scale, rel=1e-15)
        assert true.id == nominal.id
        # Every corner (not only the centre) follows the sheet's rigid motion.
        np.testing.assert_allclose(true.corners_pad_m()[:, :2],
                                   sheet.place(nominal.corners_pad_m()[:, :2], built.scale),
                                   atol=1e-12)
        moved_sheets.add(built.marker_sheets[i])
    assert len(moved_sheets) > 1
    # Markers on different sheets no longer keep their distances times the scale.
    a, b = 0, next(i for i, k in enumerate(built.marker_sheets) if k != built.marker_sheets[0])
    nominal = np.hypot(*np.subtract(pad.markers[a].center_m, pad.markers[b].center_m))
    true = np.hypot(*np.subtract(built.pad.markers[a].center_m, built.pad.markers[b].center_m))
    assert abs(true - built.scale * nominal) > 1e-5


def test_shifts_rotations_and_scale_have_the_seeded_spread(pad):
    """Each joint adds N(0, sigma): a sheet k joints from the centre is off by sigma sqrt(k)."""
    shifts, rotations, scales = [], [], []
    for seed in range(60):
        built = build(pad, seed=seed, sheet_sigma_mm=1.5, sheet_sigma_deg=0.2, scale_sigma=0.003)
        for sheet in built.sheets:
            k = joints_from_centre(built.sheets, sheet)
            if k:
                shifts.append(np.array(sheet.shift_m) / math.sqrt(k))
                rotations.append(sheet.rotation_rad / math.sqrt(k))
            else:
                assert sheet.shift_m == (0.0, 0.0) and sheet.rotation_rad == 0.0
        scales.append(built.scale)
    n = len(rotations)
    assert np.std(np.array(shifts) * 1000) == pytest.approx(1.5, rel=0.1)
    assert np.degrees(np.std(rotations)) == pytest.approx(0.2, rel=0.1)
    assert np.std(scales) == pytest.approx(0.003, rel=0.35)
    assert n > 500


def test_neighbours_differ_by_one_joint(pad):
    """Along the path from the centre each sheet adds its own joint to its predecessor's."""
    built = build(pad, seed=11, sheet_sigma_mm=1.0, scale_sigma=0)
    sheets = {(s.row, s.col): s for s in built.sheets}
    centre = next(s for s in built.sheets if joints_from_centre(built.sheets, s) == 0)
    steps = [np.subtract(sheets[(centre.row, c + 1)].shift_m, sheets[(centre.row, c)].shift_m)
             for c in range(centre.col, max(col for _, col in sheets))]
    assert steps and all(np.hypot(*d) > 0 for d in steps)
    # A sheet off the centre row carries its column's centre-row sheet's error plus its own.
    below = sheets.get((centre.row + 1, centre.col))
    two_below = sheets.get((centre.row + 2, centre.col))
    assert below is not None and two_below is not None
    assert np.hypot(*np.subtract(two_below.shift_m, below.shift_m)) > 0


def test_same_seed_same_pad_other_seed_other_pad(pad):
    a, b, c = (pad_as_built(pad, seed=s) for s in (7, 7, 8))
    assert [m.center_m for m in a.markers] == [m.center_m for m in b.markers]
    assert [m.center_m for m in a.markers] != [m.center_m for m in c.markers]


def test_zero_sigmas_give_the_nominal_pad(pad):
    true = pad_as_built(pad, seed=1, sheet_sigma_mm=0, sheet_sigma_deg=0, scale_sigma=0)
    for nominal, built in zip(pad.markers, true.markers):
        assert built.center_m == pytest.approx(nominal.center_m, abs=1e-15)
        assert built.size_m == nominal.size_m


def test_a_pad_on_one_sheet_only_scales(pad):
    single = resolve_pad("aruco-single")
    built = build(single, seed=2, page="a3", scale_sigma=0.004)
    assert len(built.sheets) == 1
    assert built.sheets[0].shift_m == (0.0, 0.0) and built.sheets[0].rotation_rad == 0.0
    m0, m1 = single.markers[0], built.pad.markers[0]
    assert m1.size_m == pytest.approx(m0.size_m * built.scale)


def test_curl_lifts_sheet_edges_not_centres(pad):
    built = build(pad, seed=4, curl_mm=3.0)
    sheet = max(built.sheets, key=lambda s: s.curl_m)
    assert sheet.curl_m > 0
    cx, cy = sheet.centre_m
    _, _, x1, y1 = sheet.visible_m
    edge = (x1, cy) if sheet.curl_axis == "x" else (cx, y1)
    k = built.sheets.index(sheet)
    inside = built.sheet_of(np.array([[cx, cy]]))[0] == k
    assert inside
    assert sheet.lift(np.array([cx, cy]))[0] == 0.0
    assert sheet.lift(np.array(edge))[0] == pytest.approx(sheet.curl_m)
    # A marker's true corners carry its sheet's lift.
    i = next(i for i, s in enumerate(built.marker_sheets) if built.sheets[s].curl_m > 0)
    corners = built.marker_corners_m(i)
    s = built.sheets[built.marker_sheets[i]]
    np.testing.assert_allclose(corners[:, 2], s.lift(pad.markers[i].corners_pad_m()[:, :2]))


def test_bad_sigmas_are_refused(pad):
    with pytest.raises(ValueError, match="sheet_sigma_mm"):
        build(pad, seed=0, sheet_sigma_mm=float("nan"))


def test_the_curl_does_not_change_where_the_markers_are(pad):
    flat = pad_as_built(pad, seed=5)
    curled = build(pad, seed=5, curl_mm=4.0).pad
    assert [m.center_m for m in flat.markers] == [m.center_m for m in curled.markers]


def test_the_printed_pad_file_is_make_pads(pad, tmp_path):
    from vlcli.pad.file import load_pad_file
    from vlcli.pad.make import make_pad

    told = printed_pad_file(pad)
    make_pad(tmp_path / "pad.pdf", pad="aruco-8")
    written = load_pad_file(tmp_path / "pad.yaml")
    assert told.tolerance_m == pytest.approx(written.tolerance_m)
    assert [m.tolerance_m for m in told.markers] == pytest.approx(
        [m.tolerance_m for m in written.markers])
    assert [m.center_m for m in told.markers] == [m.center_m for m in pad.markers]
