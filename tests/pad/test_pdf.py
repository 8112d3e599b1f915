"""Pad and board PDFs: exact scale, checked by rasterising them with pdfium and finding the
markers and board corners with OpenCV, against the pad file's own numbers."""

import math

import cv2
import numpy as np
import pypdfium2 as pdfium
import pypdfium2.raw as pdfium_c
import pytest

from vlcli.pad import pdf as pad_pdf
from vlcli.pad.board import make_board
from vlcli.errors import InputError
from vlcli.detection.aruco import detect_pad_markers
from vlcli.pad.drawing import BLACK, WHITE, Polygon, sample
from vlcli.pad.file import pad_from_dict
from vlcli.pad.resolve import resolve_pad

PT_PER_MM = 72 / 25.4
TOLERANCE_MM = 0.2


# ---- rendering pages at a known scale --------------------------------------------------------


def render_mm(page, x0_mm, y0_mm, x1_mm, y1_mm, dpi):
    """Part of a page (mm from its top-left corner) as a grey image, and a function taking
    image pixel coordinates (OpenCV's: pixel centres at integers) to page mm.

    pdfium draws the whole page onto ceil(size * scale) pixels and crops whole pixels, so the
    mapping is computed from those counts rather than from ``dpi`` alone.
    """
    w_pt, h_pt = page.get_size()
    scale = dpi / 72
    full_w, full_h = math.ceil(w_pt * scale), math.ceil(h_pt * scale)
    mm_x, mm_y = w_pt / PT_PER_MM / full_w, h_pt / PT_PER_MM / full_h
    left = max(0, math.floor(x0_mm / mm_x))
    top = max(0, math.floor(y0_mm / mm_y))
    right = max(0, full_w - math.ceil(x1_mm / mm_x))
    bottom = max(0, full_h - math.ceil(y1_mm / mm_y))
    # crop is given in points and rounded up to whole pixels by pypdfium2
    crop = tuple((px - 0.25) / scale if px else 0 for px in (left, bottom, right, top))
    image = page.render(scale=scale, crop=crop, grayscale=True).to_numpy()
    image = image.reshape(image.shape[0], image.shape[1])
    assert image.shape == (full_h - top - bottom, full_w - left - right)

    def to_page_mm(px):
        px = np.asarray(px, dtype=float)
        return np.column_stack([(px[:, 0] + left + 0.5) * mm_x, (px[:, 1] + top + 0.5) * mm_y])

    return image, to_page_mm


def marker_regions_m(pad, pad_mm=4.0):
    """One pad region per outermost marker (nested ones come with it): (xmin, ymin, xmax, ymax)."""
    out = []
    for m in pad.markers:
        if m.nested_in is None:
            p = m.outline_pad_m(m.quiet_zone_m + pad_mm / 1000)
            out.append((p[:, 0].min(), p[:, 1].min(), p[:, 0].max(), p[:, 1].max()))
    return out


def check_hits(pad, found):
    """``found``: {marker id: corners (4, 2) in pad metres}. Every marker, every corner."""
    assert sorted(found) == sorted(m.id for m in pad.markers)
    for m in pad.markers:
        corners = found[m.id]
        truth = m.corners_pad_m()[:, :2]
        err_mm = np.linalg.norm(corners - truth, axis=1) * 1000
        assert err_mm.max() < TOLERANCE_MM, (m.id, err_mm)
        edges_mm = np.linalg.norm(corners - np.roll(corners, -1, axis=0), axis=1) * 1000
        assert abs(edges_mm.mean() - m.size_m * 1000) < TOLERANCE_MM, (m.id, edges_mm)
        centre_err_mm = np.linalg.norm(corners.mean(axis=0) - np.asarray(m.center_m)) * 1000
        assert centre_err_mm < TOLERANCE_MM, (m.id, centre_err_mm)


@pytest.fixture(scope="module")
def aruco8():
    return resolve_pad("aruco-8")


def _pdf(artwork, layout):
    return pdfium.PdfDocument(pad_pdf.render_pdf(artwork, layout, "pad.yaml"))


# ---- page sizes and layout --------------------------------------------------------------------


@pytest.mark.parametrize("text, name, size", [
    ("a4", "A4", (210, 297)), ("A3", "A3", (297, 420)), ("a0", "A0", (841, 1189)),
    ("letter", "Letter", (215.9, 279.4)), ("300x200mm", "300 x 200 mm", (300, 200)),
    (" 420 x 297.5 mm", "420 x 297.5 mm", (420, 297.5)), ("fit", "fit", None),
])
def test_page_sizes_people_type(text, name, size):
    paper = pad_pdf.parse_page(text)
    assert paper.name == name and paper.size_mm == size


@pytest.mark.parametrize("text", ["b5", "300x200", "300x200cm", "0x200mm", "a4 landscape", ""])
def test_unknown_page_sizes_are_refused_naming_the_option(text):
    with pytest.raises(InputError, match="--page"):
        pad_pdf.parse_page(text)


def test_a4_tiles_cover_the_pad_with_the_stated_overlap(aruco8):
    art = pad_pdf.pad_artwork(aruco8)
    lay = pad_pdf.plan_layout(art, pad_pdf.parse_page("a4"))
    win_w, win_h = 210 - 20, 297 - 20 - pad_pdf.FOOTER_MM
    assert lay.page_mm == (210, 297) and lay.paper == "A4 portrait"
    assert (lay.columns, lay.rows) == (9, 6) and len(lay.sheets) == 54 and lay.pages == 55
    for s in lay.sheets:
        assert s.window_size_mm == pytest.approx((win_w, win_h))
        assert s.origin_mm == (10, 10)
        if s.col > 1:  # the neighbour on the left overlaps by exactly 15 mm
            left = lay.sheet(s.row, s.col - 1)
            assert (left.window_m[2] - s.window_m[0]) * 1000 == pytest.approx(15)
            assert left.window_m[1::2] == s.window_m[1::2]
        if s.row > 1:
            above = lay.sheet(s.row - 1, s.col)
            assert (s.window_m[3] - above.window_m[1]) * 1000 == pytest.approx(15)
    x0, y0, x1, y1 = aruco8.bounds_m
    assert lay.sheets[0].window_m[0] <= x0 and lay.sheets[0].window_m[3] >= y1
    assert lay.sheets[-1].window_m[2] >= x1 and lay.sheets[-1].window_m[1] <= y0
    # one column or row fewer would not cover the pad
    assert 8 * win_w - 7 * 15 < (x1 - x0) * 1000 and 5 * win_h - 4 * 15 < (y1 - y0) * 1000


def test_named_paper_turns_when_that_takes_fewer_sheets():
    board = make_board("charuco", "7x5", "30mm", "22mm", "6x6_250")  # 210 x 150 mm
    lay = pad_pdf.plan_layout(pad_pdf.board_artwork(board), pad_pdf.parse_page("a4"))
    assert lay.paper == "A4 landscape" and lay.page_mm == (297, 210) and len(lay.sheets) == 1
    # a typed size is used as typed
    lay = pad_pdf.plan_layout(pad_pdf.board_artwork(board), pad_pdf.parse_page("200x300mm"))
    assert lay.page_mm == (200, 300) and len(lay.sheets) == 2


def test_a_pad_bigger_than_a0_still_tiles():
    pad = pad_from_dict({"name": "huge", "dictionary": "6x6_250", "extent_mm": [3000, 2000],
                         "markers": [{"id": 1, "size_mm": 1200, "center_mm": [-700, 0]},
                                     {"id": 2, "size_mm": 800, "center_mm": [800, 200]}]})
    art = pad_pdf.pad_artwork(pad)
    lay = pad_pdf.plan_layout(art, pad_pdf.parse_page("a0"))
    assert len(lay.sheets) == lay.columns * lay.rows > 1
    assert lay.sheets[0].window_m[0] <= -1.5 and lay.sheets[-1].window_m[2] >= 1.5
    doc = _pdf(art, lay)
    assert len(doc) == lay.pages
    assert doc[1].get_size() == pytest.approx(tuple(v * PT_PER_MM for v in lay.page_mm), abs=0.01)


def test_custom_page_size_is_used_as_typed(aruco8):
    lay = pad_pdf.plan_layout(pad_pdf.pad_artwork(aruco8), pad_pdf.parse_page("300x200mm"))
    assert lay.page_mm == (300, 200) and lay.paper == "300 x 200 mm landscape"
    assert lay.sheets[0].window_size_mm == pytest.approx((280, 200 - 20 - pad_pdf.FOOTER_MM))


@pytest.mark.parametrize("page, words", [("100x300mm", "scale bar"), ("300x45mm", "overlap")])
def test_pages_too_small_for_margins_and_overlap_are_refused(aruco8, page, words):
    with pytest.raises(InputError, match=words):
        pad_pdf.plan_layout(pad_pdf.pad_artwork(aruco8), pad_pdf.parse_page(page))


def test_fit_is_one_page_the_size_of_the_pad(aruco8):
    lay = pad_pdf.plan_layout(pad_pdf.pad_artwork(aruco8), pad_pdf.parse_page("fit"))
    assert len(lay.sheets) == 1 and lay.pages == 1
    assert lay.page_mm[0] == pytest.approx(1420)
    assert lay.page_mm[1] == pytest.approx(1420 + pad_pdf.FOOTER_MM + 3)
    assert lay.sheets[0].origin_mm == pytest.approx((0, 0))


# ---- what the PDF holds ------------------------------------------------------------------------


def test_the_pdf_is_vector_and_every_sheet_is_labelled(aruco8):
    art = pad_pdf.pad_artwork(aruco8)
    lay = pad_pdf.plan_layout(art, pad_pdf.parse_page("a4"))
    doc = _pdf(art, lay)
    assert len(doc) == 55
    for i in range(len(doc)):
        page = doc[i]
        assert page.get_size() == pytest.approx((595.28, 841.89), abs=0.01)
        assert all(obj.type != pdfium_c.FPDF_PAGEOBJ_IMAGE for obj in page.get_objects())
        text = " ".join(page.get_textpage().get_text_range().split())
        assert art.info_line in text and "100 mm" in text
        if i == 0:
            assert "9 x 6 sheets" in text and "pad.yaml" in text
        else:
            s = lay.sheets[i - 1]
            assert f"row {s.row} / col {s.col} (sheet {i} of 54)" in text


def test_the_scale_bar_is_100_mm(aruco8):
    art = pad_pdf.pad_artwork(aruco8)
    lay = pad_pdf.plan_layout(art, pad_pdf.parse_page("a4"))
    doc = _pdf(art, lay)
    x, y, width = lay.sheets[0].footer_mm
    for index in (0, 20):
        image, to_mm = render_mm(doc[index], 0, y, 210, y + pad_pdf.FOOTER_MM, 600)
        n, labels, stats, _ = cv2.connectedComponentsWithStats((image < 128).astype(np.uint8))
        widest = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_WIDTH]))
        left, top, w, h = stats[widest, :4]
        ends = to_mm(np.array([[left - 0.5, top], [left + w - 0.5, top]]))[:, 0]
        assert abs(ends[1] - ends[0] - 100) < TOLERANCE_MM, ends
        assert abs(ends[0] - x) < TOLERANCE_MM


def test_sheets_print_the_pad_exactly_with_marks_on_white_paper_only(aruco8):
    """Each sheet's window, rendered at 50 dpi, equals the exact raster of that part of the
    pad, except for marks, which lie on white paper clear of markers and their quiet zones."""
    art = pad_pdf.pad_artwork(aruco8)
    lay = pad_pdf.plan_layout(art, pad_pdf.parse_page("a4"))
    marks = pad_pdf.alignment_marks(art, lay)
    assert len(marks.crosshairs_m) > 50 and len(marks.cut_lines) == 8 + 5
    doc = _pdf(art, lay)
    dpi = 50
    keep_out = [Polygon(p, BLACK) for p in art.keep_out_m]
    marked_sheets = 0
    for s in lay.sheets:
        (ox, oy), (ww, wh) = s.origin_mm, s.window_size_mm
        image, to_mm = render_mm(doc[lay.page_index(s)], ox, oy, ox + ww, oy + wh, dpi)
        rows, cols = np.mgrid[0:image.shape[0], 0:image.shape[1]]
        page_mm = to_mm(np.column_stack([cols.ravel(), rows.ravel()]))
        x_m = s.window_m[0] + (page_mm[:, 0] - ox) / 1000
        y_m = s.window_m[3] - (page_mm[:, 1] - oy) / 1000
        inside = (page_mm[:, 0] > ox) & (page_mm[:, 0] < ox + ww) & (page_mm[:, 1] > oy) & \
            (page_mm[:, 1] < oy + wh)
        truth = sample(art.shapes, x_m, y_m).reshape(image.shape)
        kernel = np.ones((3, 3), np.uint8)
        edges = cv2.dilate(cv2.morphologyEx(truth, cv2.MORPH_GRADIENT, kernel), kernel)
        differs = (np.abs(image.astype(int) - truth) > 40) & (edges == 0)
        differs &= inside.reshape(image.shape)
        if not differs.any():
            continue
        marked_sheets += 1
        on_white = truth[differs] == WHITE
        clear = sample(keep_out, x_m[differs.ravel()], y_m[differs.ravel()]) == WHITE
        assert on_white.all() and clear.all(), (s.row, s.col)
        assert differs.mean() < 0.02
    assert marked_sheets == len(lay.sheets)


def test_crosshairs_are_on_both_neighbours_and_clear_of_the_pad(aruco8):
    art = pad_pdf.pad_artwork(aruco8)
    lay = pad_pdf.plan_layout(art, pad_pdf.parse_page("a4"))
    marks = pad_pdf.alignment_marks(art, lay)
    blockers = list(art.shapes) + [Polygon(p, BLACK) for p in art.keep_out_m]
    g = np.linspace(-marks.arm_m, marks.arm_m, 41)
    for cx, cy in marks.crosshairs_m:
        a = marks.arm_m
        holders = [s for s in lay.sheets if s.window_m[0] + a <= cx <= s.window_m[2] - a
                   and s.window_m[1] + a <= cy <= s.window_m[3] - a]
        assert len(holders) >= 2
        xx, yy = np.meshgrid(cx + g, cy + g)
        assert (sample(blockers, xx, yy) == WHITE).all()


# ---- exact scale, checked with OpenCV ------------------------------------------------------


def test_fit_pdf_at_600_dpi_puts_every_marker_within_0_2_mm(aruco8):
    art = pad_pdf.pad_artwork(aruco8)
    lay = pad_pdf.plan_layout(art, pad_pdf.parse_page("fit"))
    page = _pdf(art, lay)[0]
    assert page.get_size()[0] == pytest.approx(1420 * PT_PER_MM, abs=0.01)
    xmin, _, _, ymax = aruco8.bounds_m  # the pad's top-left corner is the page's
    found = {}
    for rx0, ry0, rx1, ry1 in marker_regions_m(aruco8):
        image, to_mm = render_mm(page, (rx0 - xmin) * 1000, (ymax - ry1) * 1000,
                                 (rx1 - xmin) * 1000, (ymax - ry0) * 1000, 600)
        for hit in detect_pad_markers(image, aruco8):
            mm = to_mm(hit.corners_px)
            found[hit.marker.id] = np.column_stack([xmin + mm[:, 0] / 1000, ymax - mm[:, 1] / 1000])
    check_hits(aruco8, found)


def test_a4_tiles_reassembled_at_600_dpi_put_every_marker_within_0_2_mm(aruco8):
    """Each marker's neighbourhood is rebuilt from the sheets that print part of it, placed by
    the sheets' pad windows, then searched for markers."""
    art = pad_pdf.pad_artwork(aruco8)
    lay = pad_pdf.plan_layout(art, pad_pdf.parse_page("a4"))
    doc = _pdf(art, lay)
    px_mm = 25.4 / 600
    found, split = {}, 0
    for region in marker_regions_m(aruco8):
        rx0, ry0, rx1, ry1 = (v * 1000 for v in region)
        width, height = math.ceil((rx1 - rx0) / px_mm), math.ceil((ry1 - ry0) / px_mm)
        canvas = np.full((height, width), 255, np.uint8)
        sheets = [s for s in lay.sheets if s.window_m[0] * 1000 < rx1 and s.window_m[2] * 1000 > rx0
                  and s.window_m[1] * 1000 < ry1 and s.window_m[3] * 1000 > ry0]
        split += len(sheets) > 1
        for s in sheets:
            wx0, wy0, wx1, wy1 = (v * 1000 for v in s.window_m)
            ox, oy = s.origin_mm
            x0, x1, y0, y1 = max(rx0, wx0), min(rx1, wx1), max(ry0, wy0), min(ry1, wy1)
            image, to_mm = render_mm(doc[lay.page_index(s)], ox + x0 - wx0 - 1, oy + wy1 - y1 - 1,
                                     ox + x1 - wx0 + 1, oy + wy1 - y0 + 1, 600)
            # canvas pixel (j, i) is pad mm (rx0 + (j + .5) px, ry1 - (i + .5) px); find it in image
            origin = to_mm(np.array([[0.0, 0.0], [1.0, 1.0]]))
            step_x, step_y = origin[1] - origin[0]
            page_x0 = ox + (rx0 - wx0) + 0.5 * px_mm
            page_y0 = oy + (wy1 - ry1) + 0.5 * px_mm
            M = np.array([[px_mm / step_x, 0, (page_x0 - origin[0, 0]) / step_x],
                          [0, px_mm / step_y, (page_y0 - origin[0, 1]) / step_y]])
            warped = cv2.warpAffine(image, M, (width, height), borderValue=255,
                                    flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP)
            jj = rx0 + (np.arange(width) + 0.5) * px_mm
            ii = ry1 - (np.arange(height) + 0.5) * px_mm
            mask = ((ii > y0) & (ii < y1))[:, None] & ((jj > x0) & (jj < x1))[None, :]
            canvas[mask] = warped[mask]
        for hit in detect_pad_markers(canvas, aruco8):
            c = hit.corners_px
            found[hit.marker.id] = np.column_stack([rx0 + (c[:, 0] + 0.5) * px_mm,
                                                    ry1 - (c[:, 1] + 0.5) * px_mm]) / 1000
    assert split >= 3  # several markers really are cut across sheets
    check_hits(aruco8, found)


def test_chessboard_corners_are_where_the_board_says():
    board = make_board("chessboard", "10x7", "25mm")
    art = pad_pdf.board_artwork(board)
    lay = pad_pdf.plan_layout(art, pad_pdf.parse_page("a4"))
    assert len(lay.sheets) == 1 and lay.paper == "A4 landscape"
    (s,) = lay.sheets
    page = _pdf(art, lay)[0]
    image, to_mm = render_mm(page, 0, 0, *lay.page_mm, 200)
    ok, corners = cv2.findChessboardCornersSB(image, board.inner_corners)
    assert ok and len(corners) == 9 * 6
    got = to_mm(corners.reshape(-1, 2))
    truth = np.asarray(s.origin_mm) + board.corners_board_m()[:, :2] * 1000
    # the pattern's 180-degree symmetry leaves OpenCV's corner order open: match nearest
    err = np.linalg.norm(got[:, None] - truth[None], axis=2).min(axis=1)
    assert err.max() < TOLERANCE_MM, err.max()


def test_charuco_corners_are_where_the_board_says():
    board = make_board("charuco", "7x5", "30mm", "22mm", "6x6_250")
    art = pad_pdf.board_artwork(board)
    lay = pad_pdf.plan_layout(art, pad_pdf.parse_page("a4"))
    (s,) = lay.sheets
    image, to_mm = render_mm(_pdf(art, lay)[0], 0, 0, *lay.page_mm, 200)
    corners, ids, _, _ = cv2.aruco.CharucoDetector(board.to_cv2()).detectBoard(image)
    assert ids is not None and len(ids) == 6 * 4
    got = to_mm(corners.reshape(-1, 2))
    truth = np.asarray(s.origin_mm) + board.corners_board_m()[ids.ravel(), :2] * 1000
    err = np.linalg.norm(got - truth, axis=1)
    assert err.max() < TOLERANCE_MM, err.max()


def test_fit_refuses_a_page_larger_than_pdf_viewers_take():
    pad = pad_from_dict({"name": "field", "dictionary": "6x6_250", "extent_mm": [6000, 1000],
                         "markers": [{"id": 1, "size_mm": 800, "center_mm": [0, 0]}]})
    with pytest.raises(InputError, match="tile it"):
        pad_pdf.plan_layout(pad_pdf.pad_artwork(pad), pad_pdf.parse_page("fit"))


def test_names_outside_latin_1_still_print():
    pad = pad_from_dict({"name": "Pad — ✈ Zürich", "dictionary": "6x6_250",
                         "markers": [{"id": 1, "size_mm": 80, "center_mm": [0, 0]}]})
    art = pad_pdf.pad_artwork(pad)
    doc = _pdf(art, pad_pdf.plan_layout(art, pad_pdf.parse_page("a4")))
    assert "Pad - ? Zürich" in doc[0].get_textpage().get_text_range()
