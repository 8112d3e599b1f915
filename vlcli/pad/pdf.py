"""Pads and calibration boards as vector PDFs at exact scale, tiled across sheets if need be.

One millimetre of the pad frame is one millimetre on paper at 100 % print: fpdf2 works in
millimetres and writes points (72/25.4 per mm). Page coordinates here are millimetres from the
page's top-left corner, y down; pad coordinates are metres in the pad frame, y up.

A pad larger than the page is cut into a grid of sheets whose printed windows overlap by
``overlap_mm``. Each sheet but those in the first row/column carries a dashed cut line through
the middle of its overlap with the neighbour above/left, and crosshairs centred on that line at
the same pad points on both sheets: cut along it, lay the sheet over its neighbour so the
crosshairs meet. Marks are drawn over white paper only, never on or next to what is detected.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

from vlcli.errors import InputError
from vlcli.pad.drawing import BLACK, WHITE, Disc, Grid, Polygon, Shape, sample, shape_bounds

PAPER_MM = {  # portrait width, height
    "a0": (841.0, 1189.0), "a1": (594.0, 841.0), "a2": (420.0, 594.0), "a3": (297.0, 420.0),
    "a4": (210.0, 297.0), "letter": (215.9, 279.4),
}
DEFAULT_MARGIN_MM = 10.0  # printers cannot print to the paper's edge
DEFAULT_OVERLAP_MM = 15.0
MIN_OVERLAP_MM = 6.0  # room for the crosshairs
FOOTER_MM = 13.0  # below the pad window: sheet label, info line, scale bar
SCALE_BAR_MM = 100.0
MIN_WINDOW_WIDTH_MM = 110.0  # the scale bar and its label
MIN_STEP_MM = 10.0  # each further sheet must add at least this much new pad
MAX_PAGE_MM = 5080.0  # 200 in: the largest page PDF viewers accept
FIT_BORDER_BOARD_MM = 10.0  # white paper around a board on a `fit` page, for the detector
MARK_CLEARANCE_MM = 2.0  # marks keep this far from anything printed
_STEP_MM = 0.5  # sampling step when looking for white paper


@dataclass(frozen=True)
class Paper:
    """What ``--page`` asked for."""

    name: str  # "A4", "300 x 200 mm", "fit"
    size_mm: tuple[float, float] | None  # (width, height); None for fit
    rotatable: bool = False  # may be turned to landscape if that takes fewer sheets


def parse_page(text: str) -> Paper:
    """``a4``, ``letter``, ``a3``, ``a0`` (and ``a1``, ``a2``), ``WxHmm`` or ``fit``."""
    key = str(text).strip().lower()
    if key == "fit":
        return Paper("fit", None)
    if key in PAPER_MM:
        return Paper("Letter" if key == "letter" else key.upper(), PAPER_MM[key], True)
    match = re.fullmatch(r"(\d+(?:\.\d+)?)\s*[x×]\s*(\d+(?:\.\d+)?)\s*mm", key)
    if not match:
        raise InputError(f"{text!r} is not a page size (a4, letter, a3, a0, WxHmm such as "
                         "300x200mm, or fit)", field="--page")
    w, h = float(match.group(1)), float(match.group(2))
    if w <= 0 or h <= 0:
        raise InputError(f"{text!r}: both sides must be greater than 0", field="--page")
    if w > MAX_PAGE_MM or h > MAX_PAGE_MM:
        raise InputError(f"{text!r}: a page side may be at most {MAX_PAGE_MM:g} mm (200 in, the "
                         "largest page PDF viewers accept)", field="--page")
    return Paper(f"{w:g} x {h:g} mm", (w, h))


@dataclass(frozen=True)
class Artwork:
    """What is printed: shapes in a pad-like frame (metres, y up) and what describes them."""

    title: str  # the pad's name, or the board's kind
    info_line: str  # names, dictionary, ids and sizes, for checking the print
    shapes: list[Shape]
    bounds_m: tuple[float, float, float, float]  # the area printed (xmin, ymin, xmax, ymax)
    keep_out_m: tuple[np.ndarray, ...] = ()  # polygons marks must avoid even where white
    fit_border_mm: float = 0.0  # white paper added around it on a `fit` page
    outline: bool = True  # draw the trim outline (bounds) on sheets


def pad_artwork(pad) -> Artwork:
    from vlcli.pad.drawing import pad_shapes

    keep_out = [m.outline_pad_m(m.quiet_zone_m) for m in pad.markers]
    keep_out += [p.squares()[0].outline_pad_m() for p in pad.nested_squares]
    return Artwork(pad.name, pad.summary(), pad_shapes(pad), tuple(pad.bounds_m), tuple(keep_out))


def board_artwork(board) -> Artwork:
    from vlcli.pad.board import board_shapes

    w, h = board.size_m
    bounds = (-w / 2, -h / 2, w / 2, h / 2)
    rect = np.array([[-w / 2, h / 2], [w / 2, h / 2], [w / 2, -h / 2], [-w / 2, -h / 2]])
    title = "ChArUco board" if board.kind == "charuco" else "chessboard"
    return Artwork(title, board.describe(), board_shapes(board), bounds, (rect,),
                   fit_border_mm=FIT_BORDER_BOARD_MM, outline=False)


# ---- layout --------------------------------------------------------------------------------


@dataclass(frozen=True)
class Sheet:
    row: int  # 1 = along the pad's top edge
    col: int  # 1 = along the pad's left edge
    window_m: tuple[float, float, float, float]  # the pad region printed on this sheet
    origin_mm: tuple[float, float]  # page position of the window's top-left corner
    footer_mm: tuple[float, float, float]  # x, y (top) and width of the footer strip

    def to_page_mm(self, x_m, y_m):
        """Pad points (metres) to page points (mm from the top-left corner, y down)."""
        return (self.origin_mm[0] + (np.asarray(x_m) - self.window_m[0]) * 1000,
                self.origin_mm[1] + (self.window_m[3] - np.asarray(y_m)) * 1000)

    @property
    def window_size_mm(self) -> tuple[float, float]:
        x0, y0, x1, y1 = self.window_m
        return (x1 - x0) * 1000, (y1 - y0) * 1000


@dataclass(frozen=True)
class Layout:
    paper: str  # "A4 portrait", "300 x 200 mm", "fit"
    page_mm: tuple[float, float]
    columns: int
    rows: int
    margin_mm: float
    overlap_mm: float  # 0 when there is one sheet
    sheets: tuple[Sheet, ...]  # row by row, top row first

    @property
    def tiled(self) -> bool:
        return len(self.sheets) > 1

    @property
    def pages(self) -> int:
        """Sheets plus the assembly page that comes first when tiled."""
        return len(self.sheets) + (1 if self.tiled else 0)

    def sheet(self, row: int, col: int) -> Sheet:
        return self.sheets[(row - 1) * self.columns + (col - 1)]

    def page_index(self, sheet: Sheet) -> int:
        """0-based page of ``sheet`` in the PDF."""
        return (1 if self.tiled else 0) + (sheet.row - 1) * self.columns + (sheet.col - 1)

    def describe(self) -> str:
        if self.paper == "fit":
            w, h = self.page_mm
            return f"1 page of {w:.0f} x {h:.0f} mm (fit)"
        if not self.tiled:
            return f"1 sheet of {self.paper}"
        return (f"{self.columns} x {self.rows} sheets of {self.paper} (columns x rows, "
                f"{self.overlap_mm:g} mm overlap)")


def plan_layout(artwork: Artwork, paper: Paper, margin_mm: float = DEFAULT_MARGIN_MM,
                overlap_mm: float = DEFAULT_OVERLAP_MM) -> Layout:
    """Where the artwork goes on which sheet; turns named paper sizes if that saves sheets."""
    if not margin_mm >= 0:
        raise InputError(f"{margin_mm!r} must be 0 or more", field="--margin-mm")
    if not overlap_mm >= MIN_OVERLAP_MM:
        raise InputError(f"{overlap_mm!r} must be at least {MIN_OVERLAP_MM:g} (room for the "
                         "alignment marks)", field="--overlap-mm")
    if paper.size_mm is None:
        return _fit_layout(artwork)
    w, h = paper.size_mm
    options = [(w, h, "portrait" if w < h else "landscape" if w > h else "")]
    if paper.rotatable and w != h:
        options.append((h, w, "landscape" if w < h else "portrait"))
    layouts = [_tiled_layout(artwork.bounds_m, size_w, size_h, f"{paper.name} {turn}".strip(),
                             margin_mm, overlap_mm) for size_w, size_h, turn in options]
    return min(layouts, key=lambda lay: len(lay.sheets))


def _tiled_layout(bounds_m, page_w, page_h, name, margin, overlap) -> Layout:
    win_w, win_h = page_w - 2 * margin, page_h - 2 * margin - FOOTER_MM
    if win_w < MIN_WINDOW_WIDTH_MM or win_h <= 0:
        raise InputError(f"{page_w:g} x {page_h:g} mm pages leave {max(win_w, 0):g} x "
                         f"{max(win_h, 0):g} mm inside {margin:g} mm margins and the "
                         f"{FOOTER_MM:g} mm footer; a sheet needs at least "
                         f"{MIN_WINDOW_WIDTH_MM:g} mm across (the 100 mm scale bar)",
                         field="--page")
    xmin, ymin, xmax, ymax = (v * 1000 for v in bounds_m)
    pad_w, pad_h = xmax - xmin, ymax - ymin
    footer = (margin, page_h - margin - FOOTER_MM, win_w)
    if pad_w <= win_w + 1e-6 and pad_h <= win_h + 1e-6:
        origin = (margin + (win_w - pad_w) / 2, margin + (win_h - pad_h) / 2)
        sheet = Sheet(1, 1, tuple(bounds_m), origin, footer)
        return Layout(name, (page_w, page_h), 1, 1, margin, 0.0, (sheet,))
    if min(win_w, win_h) < overlap + MIN_STEP_MM:
        raise InputError(f"{page_w:g} x {page_h:g} mm pages leave {win_w:g} x {win_h:g} mm for "
                         f"the pad: too little for a {overlap:g} mm overlap between sheets "
                         f"(at least {overlap + MIN_STEP_MM:g} mm each way)", field="--page")

    def count(extent: float, window: float) -> int:
        if extent <= window + 1e-6:
            return 1
        return math.ceil((extent - overlap) / (window - overlap) - 1e-9)

    cols, rows = count(pad_w, win_w), count(pad_h, win_h)
    covered_w = cols * win_w - (cols - 1) * overlap
    covered_h = rows * win_h - (rows - 1) * overlap
    left, top = xmin - (covered_w - pad_w) / 2, ymax + (covered_h - pad_h) / 2
    sheets = []
    for r in range(rows):
        for c in range(cols):
            x0, y1 = left + c * (win_w - overlap), top - r * (win_h - overlap)
            window = (x0 / 1000, (y1 - win_h) / 1000, (x0 + win_w) / 1000, y1 / 1000)
            sheets.append(Sheet(r + 1, c + 1, window, (margin, margin), footer))
    return Layout(name, (page_w, page_h), cols, rows, margin, overlap, tuple(sheets))


def _fit_layout(artwork: Artwork) -> Layout:
    border = artwork.fit_border_mm
    xmin, ymin, xmax, ymax = (v * 1000 for v in artwork.bounds_m)
    pad_w, pad_h = xmax - xmin, ymax - ymin
    page_w = max(pad_w + 2 * border, MIN_WINDOW_WIDTH_MM + 10)
    page_h = pad_h + 2 * border + FOOTER_MM + 3
    if max(page_w, page_h) > MAX_PAGE_MM:
        raise InputError(f"fit: the page would be {page_w:.0f} x {page_h:.0f} mm, more than the "
                         f"{MAX_PAGE_MM:g} mm PDF viewers accept; tile it (e.g. --page a0)",
                         field="--page")
    sheet = Sheet(1, 1, tuple(artwork.bounds_m), ((page_w - pad_w) / 2, border),
                  (5.0, pad_h + 2 * border, page_w - 10.0))
    return Layout("fit", (page_w, page_h), 1, 1, 0.0, 0.0, (sheet,))


# ---- alignment marks, on white paper only --------------------------------------------------


@dataclass(frozen=True)
class CutLine:
    index: int  # the column (axis "x") or row (axis "y") of the sheets that are cut along it
    axis: str  # "x": a vertical line x = at_m; "y": a horizontal line y = at_m
    at_m: float
    runs_m: tuple[tuple[float, float], ...]  # the stretches drawn (y ranges, or x ranges)


@dataclass(frozen=True)
class Marks:
    """Marks in pad coordinates (metres); neighbouring sheets draw the same ones."""

    cut_lines: tuple[CutLine, ...] = ()
    crosshairs_m: tuple[tuple[float, float], ...] = ()
    arm_m: float = 0.0  # crosshair half-length
    outline_runs_m: tuple[tuple[tuple[float, float], tuple[float, float]], ...] = ()


def free_runs(blockers: list[Shape], p0, p1, clearance_m: float) -> list[tuple[float, float]]:
    """Stretches (distances from ``p0``, metres) of the segment p0-p1 whose points lie at least
    ``clearance_m`` (to within the sampling step) from anything printed or kept out."""
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    length = float(np.linalg.norm(p1 - p0))
    step = _STEP_MM / 1000
    if length <= 0:
        return []
    along = (p1 - p0) / length
    normal = np.array([-along[1], along[0]])
    t = np.linspace(0.0, length, max(2, math.ceil(length / step) + 1))
    offsets = np.linspace(-clearance_m, clearance_m, max(3, math.ceil(2 * clearance_m / step) + 1))
    pts = p0 + t[:, None, None] * along + offsets[None, :, None] * normal
    ok = (sample(blockers, pts[..., 0], pts[..., 1]) == WHITE).all(axis=1)
    runs, start = [], None
    for i, good in enumerate(np.append(ok, False)):
        if good and start is None:
            start = i
        elif not good and start is not None:
            a = t[start] + (clearance_m if start > 0 else 0.0)
            b = t[i - 1] - (clearance_m if i < len(t) else 0.0)
            if b - a > 4 * step:
                runs.append((float(a), float(b)))
            start = None
    return runs


def alignment_marks(artwork: Artwork, layout: Layout) -> Marks:
    """The trim outline, cut lines and crosshairs of a layout, where the paper is white."""
    blockers = list(artwork.shapes) + [Polygon(p, BLACK) for p in artwork.keep_out_m]
    clearance = MARK_CLEARANCE_MM / 1000
    outline = []
    if artwork.outline and layout.paper != "fit":
        x0, y0, x1, y1 = artwork.bounds_m
        corners = [np.array(c) for c in ((x0, y1), (x1, y1), (x1, y0), (x0, y0))]
        for a, b in zip(corners, corners[1:] + corners[:1]):
            d = (b - a) / np.linalg.norm(b - a)
            outline += [(tuple(a + s * d), tuple(a + e * d))
                        for s, e in free_runs(blockers, a, b, clearance)]
    if not layout.tiled:
        return Marks(outline_runs_m=tuple(outline))
    overlap = layout.overlap_mm / 1000
    arm = overlap / 2 - 0.001
    ylo, yhi = layout.sheets[-1].window_m[1], layout.sheets[0].window_m[3]
    xlo, xhi = layout.sheets[0].window_m[0], layout.sheets[-1].window_m[2]
    cuts, crosses = [], []
    for c in range(2, layout.columns + 1):
        x = layout.sheet(1, c).window_m[0] + overlap / 2
        runs = free_runs(blockers, (x, ylo), (x, yhi), clearance)
        cuts.append(CutLine(c, "x", x, tuple((ylo + a, ylo + b) for a, b in runs)))
        for r in range(1, layout.rows + 1):
            _, wy0, _, wy1 = layout.sheet(r, c).window_m
            lo = wy0 + (overlap if r < layout.rows else 0.0)
            hi = wy1 - (overlap if r > 1 else 0.0)
            crosses += [(x, y) for y in _crosshair_spots(blockers, "x", x, lo, hi, arm + clearance)]
    for r in range(2, layout.rows + 1):
        y = layout.sheet(r, 1).window_m[3] - overlap / 2
        runs = free_runs(blockers, (xlo, y), (xhi, y), clearance)
        cuts.append(CutLine(r, "y", y, tuple((xlo + a, xlo + b) for a, b in runs)))
        for c in range(1, layout.columns + 1):
            wx0, _, wx1, _ = layout.sheet(r, c).window_m
            lo = wx0 + (overlap if c > 1 else 0.0)
            hi = wx1 - (overlap if c < layout.columns else 0.0)
            crosses += [(x, y) for x in _crosshair_spots(blockers, "y", y, lo, hi, arm + clearance)]
    return Marks(tuple(cuts), tuple(crosses), arm, tuple(outline))


def _crosshair_spots(blockers, axis: str, at: float, lo: float, hi: float,
                     reach: float) -> list[float]:
    """Up to two crosshair centres on the line ``axis = at`` between ``lo`` and ``hi`` with
    white paper ``reach`` around, as near a quarter and three quarters of the way as they can."""
    if hi - lo < 2 * reach:
        return []
    p0, p1 = ((at, lo), (at, hi)) if axis == "x" else ((lo, at), (hi, at))
    runs = free_runs(blockers, p0, p1, reach)
    chosen: list[float] = []
    for frac in (0.25, 0.75):
        want = (hi - lo) * frac
        spots = [min(max(want, a), b) for a, b in runs]
        spots = [t for t in spots if all(abs(t - o) > 4 * reach for o in chosen)]
        if spots:
            chosen.append(min(spots, key=lambda t: abs(t - want)))
    return [lo + t for t in chosen]


# ---- drawing -------------------------------------------------------------------------------


def _latin1(text: str) -> str:
    """The PDF core fonts know Latin-1 only."""
    text = str(text).replace("\u2014", "-").replace("\u2013", "-").replace("\u00d7", "x")
    return text.encode("latin-1", "replace").decode("latin-1")


def _draw_shapes(pdf, shapes, to_page, scale: float, window_m=None, dark: int = 0) -> None:
    """Fill ``shapes`` in order; ``to_page`` maps pad metres to page mm, ``scale`` is mm per m."""
    for shape in shapes:
        if window_m is not None:
            bx0, by0, bx1, by1 = shape_bounds(shape)
            if bx0 > window_m[2] or bx1 < window_m[0] or by0 > window_m[3] or by1 < window_m[1]:
                continue
        for part in shape.polygons() if isinstance(shape, Grid) else [shape]:
            pdf.set_fill_color(dark if part.color == BLACK else 255)
            if isinstance(part, Disc):
                x, y = to_page(*part.center_m)
                pdf.circle(float(x), float(y), part.radius_m * scale, style="F")
            else:
                xs, ys = to_page(part.points_m[:, 0], part.points_m[:, 1])
                pdf.polygon([(float(a), float(b)) for a, b in zip(xs, ys)], style="F")


def _text_fit(pdf, x, y, text, width, size, style="", align="L") -> None:  # align L, C or R
    """Text with its baseline at ``y``, shrunk (then cut short) to fit ``width`` mm."""
    text = _latin1(text)
    pdf.set_font("helvetica", style, size)
    while pdf.get_string_width(text) > width and size > 4:
        size -= 0.5
        pdf.set_font("helvetica", style, size)
    while pdf.get_string_width(text) > width and len(text) > 4:
        text = text[:-4] + "..."
    spare = width - pdf.get_string_width(text)
    pdf.text(x + {"L": 0.0, "C": spare / 2, "R": spare}[align], y, text)


def _scale_bar(pdf, x, y, width) -> None:
    """The 100 mm bar, ten 10 mm segments 2 mm tall, top-left corner at (x, y)."""
    pdf.set_fill_color(0)
    for i in range(0, 10, 2):
        pdf.rect(x + i * SCALE_BAR_MM / 10, y, SCALE_BAR_MM / 10, 2.0, style="F")
    pdf.set_draw_color(0)
    pdf.set_line_width(0.1)
    pdf.rect(x, y, SCALE_BAR_MM, 2.0, style="D")
    pdf.set_text_color(0)
    _text_fit(pdf, x + SCALE_BAR_MM + 2, y + 1.9,
              "100 mm: measure it; if it is not 100 mm, print again at 100 % (actual size)",
              width - SCALE_BAR_MM - 2, 6.5)


def _footer(pdf, footer_mm, label: str, hint: str, info_line: str) -> None:
    x, y, width = footer_mm
    pdf.set_text_color(0)
    _text_fit(pdf, x, y + 4.6, label, width * 0.42, 8, "B")
    pdf.set_text_color(80)
    _text_fit(pdf, x + width * 0.42, y + 4.6, hint, width * 0.58, 6.5, align="R")
    pdf.set_text_color(0)
    _text_fit(pdf, x, y + 8.0, info_line, width, 6.5)
    _scale_bar(pdf, x, y + FOOTER_MM - 3.0, width)


def _crosshair(pdf, X: float, Y: float, arm_mm: float) -> None:
    pdf.set_draw_color(0)
    pdf.set_line_width(0.15)
    pdf.line(X - arm_mm, Y, X + arm_mm, Y)
    pdf.line(X, Y - arm_mm, X, Y + arm_mm)
    pdf.circle(X, Y, min(1.5, arm_mm / 2), style="D")


def _draw_marks(pdf, sheet: Sheet, marks: Marks) -> None:
    """Outline, cut lines (dashed on the sheet that is cut, dotted under it) and crosshairs."""
    x0, y0, x1, y1 = sheet.window_m
    to_page = sheet.to_page_mm
    pdf.set_line_width(0.25)
    pdf.set_draw_color(150)
    for a, b in marks.outline_runs_m:
        (Xa, Xb), (Ya, Yb) = to_page(np.array([a[0], b[0]]), np.array([a[1], b[1]]))
        pdf.line(float(Xa), float(Ya), float(Xb), float(Yb))
    for cut in marks.cut_lines:
        mine = sheet.col if cut.axis == "x" else sheet.row
        if mine not in (cut.index, cut.index - 1):
            continue
        own = mine == cut.index
        pdf.set_draw_color(0 if own else 110)
        pdf.set_line_width(0.2 if own else 0.15)
        pdf.set_dash_pattern(dash=3, gap=2) if own else pdf.set_dash_pattern(dash=0.4, gap=1.6)
        lo, hi = (y0, y1) if cut.axis == "x" else (x0, x1)
        for a, b in cut.runs_m:
            a, b = max(a, lo), min(b, hi)
            if b <= a:
                continue
            if cut.axis == "x":
                (X, _), (Ya, Yb) = to_page(np.array([cut.at_m, cut.at_m]), np.array([a, b]))
                pdf.line(float(X), float(Ya), float(X), float(Yb))
            else:
                (Xa, Xb), (Y, _) = to_page(np.array([a, b]), np.array([cut.at_m, cut.at_m]))
                pdf.line(float(Xa), float(Y), float(Xb), float(Y))
        pdf.set_dash_pattern()
    arm = marks.arm_m
    for cx, cy in marks.crosshairs_m:
        if x0 + arm <= cx <= x1 - arm and y0 + arm <= cy <= y1 - arm:
            X, Y = to_page(cx, cy)
            _crosshair(pdf, float(X), float(Y), marks.arm_m * 1000)


def _cut_ticks(pdf, sheet: Sheet, layout: Layout) -> None:
    """Ticks in the margin where this sheet's own cut lines leave its window."""
    if layout.margin_mm < 5:
        return
    (ox, oy), ww = sheet.origin_mm, sheet.window_size_mm[0]
    half, reach = layout.overlap_mm / 2, min(4.0, layout.margin_mm - 4.0)
    pdf.set_draw_color(0)
    pdf.set_line_width(0.2)
    pdf.set_font("helvetica", "", 5)
    pdf.set_text_color(0)
    if sheet.col > 1:
        pdf.line(ox + half, oy - 0.5, ox + half, oy - 0.5 - reach)
        pdf.text(ox + half + 0.8, oy - 1.2, "cut")
    if sheet.row > 1:
        pdf.line(ox - 0.5, oy + half, ox - 0.5 - reach, oy + half)
        pdf.line(ox + ww + 0.5, oy + half, ox + ww + 0.5 + reach, oy + half)
        pdf.text(ox + ww + 0.8, oy + half - 0.8, "cut")


def _sheet_hint(sheet: Sheet, layout: Layout) -> str:
    if not layout.tiled:
        return "print at 100 % (actual size), not 'fit to page'"
    sides = [s for s, cut in (("left", sheet.col > 1), ("top", sheet.row > 1)) if cut]
    if not sides:
        return "top-left sheet: the others are laid over it"
    over = [name for name, under in ((f"col {sheet.col - 1}", sheet.col > 1),
                                     (f"row {sheet.row - 1}", sheet.row > 1)) if under]
    return (f"cut along the dashed line at the {' and '.join(sides)}; lay this sheet over "
            f"{' and '.join(over)} so the crosshairs meet")


def _draw_sheet(pdf, artwork: Artwork, layout: Layout, sheet: Sheet, marks: Marks) -> None:
    pdf.add_page()
    (ox, oy), (ww, wh) = sheet.origin_mm, sheet.window_size_mm
    with pdf.local_context():
        with pdf.rect_clip(ox, oy, ww, wh):
            _draw_shapes(pdf, artwork.shapes, sheet.to_page_mm, 1000.0, sheet.window_m)
            _draw_marks(pdf, sheet, marks)
    if layout.tiled:
        _cut_ticks(pdf, sheet, layout)
        label = (f"{artwork.title}  row {sheet.row} / col {sheet.col}  "
                 f"(sheet {layout.page_index(sheet)} of {len(layout.sheets)})")
    else:
        label = artwork.title
    _footer(pdf, sheet.footer_mm, label, _sheet_hint(sheet, layout), artwork.info_line)


def _draw_overview(pdf, artwork: Artwork, layout: Layout, yaml_name: str | None) -> None:
    """The first page of a tiled print: how the sheets assemble, and what to do."""
    pdf.add_page()
    page_w, _ = layout.page_mm
    m = max(layout.margin_mm, 5.0)
    width = page_w - 2 * m
    x0, y0, x1, y1 = artwork.bounds_m
    pad_w, pad_h = (x1 - x0) * 1000, (y1 - y0) * 1000
    pdf.set_text_color(0)
    _text_fit(pdf, m, m + 5, f"{artwork.title}: {len(layout.sheets)} sheets, how they assemble",
              width, 13, "B")
    steps = [
        f"{layout.columns} x {layout.rows} sheets (columns x rows) of {layout.paper}, "
        f"{layout.overlap_mm:g} mm overlap; the pad is {pad_w:.0f} x {pad_h:.0f} mm.",
        "1. Print every page at 100 % ('actual size', not 'fit to page'). Measure the 100 mm "
        "scale bar on each sheet.",
        "2. Lay the sheets out as below: row 1 along the pad's top edge, col 1 along its left "
        "edge.",
        "3. Cut each sheet along the dashed line near its left and top edges (the 'cut' ticks), "
        "lay it over its neighbours so the crosshairs meet, tape it from the back.",
        "4. Trim the assembled pad along its thin grey outline." if artwork.outline else
        "4. Glue the assembled board to something flat and rigid.",
        f"5. {yaml_name or 'The YAML file beside this PDF'} describes exactly this print: give it "
        "to vl locate / vl land.",
    ]
    y = m + 11
    for line in steps:
        _text_fit(pdf, m, y, line, width, 8)
        y += 4.2
    cx0, cy1 = layout.sheets[0].window_m[0], layout.sheets[0].window_m[3]
    cx1, cy0 = layout.sheets[-1].window_m[2], layout.sheets[-1].window_m[1]
    area_top, area_bottom = y + 2, layout.sheets[0].footer_mm[1] - 3
    scale = min(width / (cx1 - cx0), (area_bottom - area_top) / (cy1 - cy0))  # mm per m
    ox = m + (width - (cx1 - cx0) * scale) / 2

    def to_page(x, y):
        return ox + (np.asarray(x) - cx0) * scale, area_top + (cy1 - np.asarray(y)) * scale

    _draw_shapes(pdf, artwork.shapes, to_page, scale, dark=170)
    pdf.set_draw_color(150)
    pdf.set_line_width(0.2)
    X0, Y0 = to_page(x0, y1)
    pdf.rect(float(X0), float(Y0), (x1 - x0) * scale, (y1 - y0) * scale, style="D")
    pdf.set_draw_color(0, 90, 200)
    pdf.set_text_color(0, 70, 170)
    for sheet in layout.sheets:
        wx0, wy0, wx1, wy1 = sheet.window_m
        X, Y = to_page(wx0, wy1)
        w, h = (wx1 - wx0) * scale, (wy1 - wy0) * scale
        pdf.rect(float(X), float(Y), w, h, style="D")
        label = f"row {sheet.row} / col {sheet.col}"
        pdf.set_font("helvetica", "B", 9)
        if pdf.get_string_width(label) > w * 0.8:
            label = f"{sheet.row},{sheet.col}"
        _text_fit(pdf, float(X) + w * 0.1, float(Y) + h / 2 + 1, label, w * 0.8, 9, "B", "C")
    _footer(pdf, layout.sheets[0].footer_mm,
            f"{artwork.title}  assembly (page 1 of {layout.pages})",
            "this page is not to scale (the sheets are)", artwork.info_line)


def render_pdf(artwork: Artwork, layout: Layout, yaml_name: str | None = None) -> bytes:
    """The whole PDF: the assembly page when tiled, then every sheet row by row."""
    from fpdf import FPDF

    pdf = FPDF(unit="mm", format=layout.page_mm)
    pdf.set_auto_page_break(False)
    pdf.set_margins(0, 0, 0)
    pdf.set_title(_latin1(f"{artwork.title} ({layout.describe()})"))
    pdf.set_subject(_latin1(artwork.info_line))
    pdf.set_creator("vl make-pad")
    marks = alignment_marks(artwork, layout)
    if layout.tiled:
        _draw_overview(pdf, artwork, layout, yaml_name)
    for sheet in layout.sheets:
        _draw_sheet(pdf, artwork, layout, sheet, marks)
    return bytes(pdf.output())
