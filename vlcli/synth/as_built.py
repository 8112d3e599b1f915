"""The pad as built: where a pad's markers really are once its sheets are printed and taped.

Every point of the assembled pad shows the sheet whose visible region holds it
(:mod:`vlcli.pad.sheets`, the one model of the assembly). A hand-assembled pad differs from its file by

- a print scale error common to every sheet (printers print 0.1-0.5 % off 100 %),
- a rigid displacement of each sheet (shift and rotation about its visible centre): each sheet
  is laid over its neighbour with the crosshairs met by hand, so each taped joint adds its own
  small error and a sheet ``k`` joints from the one at the pad centre is off by the sum of
  ``k`` of them (the random walk ``vlcli.pad.tolerance`` allows for in the pad's
  ``tolerance_mm``),
- paper curl: each sheet's surface lifted off the ground, most at its edges.

:func:`pad_as_built` gives the true marker positions as a :class:`~vlcli.pad.Pad` (render it
with :class:`vlcli.synth.SyntheticCamera` to photograph the displaced pad); :func:`build`
gives the same with the seeded errors themselves (:class:`AsBuilt`), sheet by sheet, and the
curl as a height field. The errors are drawn from ``numpy.random.default_rng(seed)`` in a fixed
order (scale, then per sheet in the layout's order: its joint's shift x, shift y, rotation,
then its curl), so a seed always builds the same pad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from vlcli.pad import Marker, NestedSquares, Pad, Ring, Square
from vlcli.pad.sheets import print_layout, region_index, visible_m

DEFAULT_SHEET_SIGMA_MM = 0.5  # per axis and taped joint: crosshairs met by hand (docs/synth.md)
DEFAULT_SHEET_SIGMA_DEG = 0.05  # per taped joint
DEFAULT_SCALE_SIGMA = 0.002  # 0.2 % print scale error (1 sigma)
DEFAULT_CURL_MM = 2.0  # mean edge lift of a curled sheet


@dataclass(frozen=True)
class SheetError:
    """One printed sheet as laid: ``visible_m`` (xmin, ymin, xmax, ymax) is the nominal pad
    region it shows after assembly; a nominal point p in it lies at
    ``c + R(rotation_rad) (scale p - c) + shift_m`` with ``c = scale * centre(visible_m)``,
    lifted ``curl_m * (u / half)²`` off the ground, u its offset from the visible centre along
    ``curl_axis`` ("x" or "y") and half the visible half-width that way."""

    row: int
    col: int
    visible_m: tuple[float, float, float, float]
    shift_m: tuple[float, float] = (0.0, 0.0)
    rotation_rad: float = 0.0
    curl_m: float = 0.0
    curl_axis: str = "x"

    @property
    def centre_m(self) -> tuple[float, float]:
        x0, y0, x1, y1 = self.visible_m
        return (x0 + x1) / 2, (y0 + y1) / 2

    def place(self, xy_m: np.ndarray, scale: float) -> np.ndarray:
        """Nominal pad points (N, 2) on this sheet to where they are (N, 2)."""
        c = scale * np.asarray(self.centre_m)
        co, si = math.cos(self.rotation_rad), math.sin(self.rotation_rad)
        rot = np.array([[co, -si], [si, co]])
        return (scale * np.atleast_2d(xy_m) - c) @ rot.T + c + np.asarray(self.shift_m)

    def lift(self, xy_m: np.ndarray) -> np.ndarray:
        """Height (N,) of nominal pad points on this sheet above the ground (curl)."""
        p = np.atleast_2d(xy_m)
        x0, y0, x1, y1 = self.visible_m
        axis = 0 if self.curl_axis == "x" else 1
        half = ((x1 - x0) if axis == 0 else (y1 - y0)) / 2
        u = (p[:, axis] - self.centre_m[axis]) / max(half, 1e-12)
        return self.curl_m * np.minimum(u * u, 1.0)


@dataclass(frozen=True)
class AsBuilt:
    """A pad file's pad (``nominal``) and the pad as built (``pad``, the true positions)."""

    nominal: Pad
    pad: Pad
    scale: float  # print scale (1.002: printed 0.2 % large)
    sheets: tuple[SheetError, ...]  # in the layout's order, row by row from the top
    marker_sheets: tuple[int, ...]  # per nominal marker, the index in ``sheets`` it lies on

    def sheet_of(self, xy_m: np.ndarray) -> np.ndarray:
        """Index (N,) of the sheet each nominal pad point (N, 2) lies on."""
        return _sheet_index(self.sheets, np.atleast_2d(xy_m))

    def place(self, xy_m: np.ndarray) -> np.ndarray:
        """Nominal pad points (N, 2) to where they are on the assembled pad (N, 2)."""
        p = np.atleast_2d(np.asarray(xy_m, float))
        out = np.empty_like(p)
        index = self.sheet_of(p)
        for k in np.unique(index):
            out[index == k] = self.sheets[k].place(p[index == k], self.scale)
        return out

    def height_m(self, xy_m: np.ndarray) -> np.ndarray:
        """Curl: height (N,) above the ground of nominal pad points (N, 2)."""
        p = np.atleast_2d(np.asarray(xy_m, float))
        out = np.zeros(len(p))
        index = self.sheet_of(p)
        for k in np.unique(index):
            out[index == k] = self.sheets[k].lift(p[index == k])
        return out

    def marker_corners_m(self, marker_index: int) -> np.ndarray:
        """The true corners (4, 3) of nominal marker ``marker_index``, curl included, in
        OpenCV's order (the pad frame: z up)."""
        marker = self.nominal.markers[marker_index]
        sheet = self.sheets[self.marker_sheets[marker_index]]
        xy = marker.corners_pad_m()[:, :2]
        return np.column_stack([sheet.place(xy, self.scale), sheet.lift(xy)])


def printed_pad_file(pad: Pad, page: str = "a4", margin_mm: float | None = None,
                     overlap_mm: float | None = None) -> Pad:
    """The pad file ``vl make-pad`` writes beside the PDF of ``pad`` on ``page``: the same pad
    with the ``tolerance_mm`` its tiling warrants (unchanged if it states one)."""
    from vlcli.pad import tolerance

    return tolerance.tiled(pad, print_layout(pad, page, margin_mm, overlap_mm))


def sheet_regions(pad: Pad, page: str = "a4", margin_mm: float | None = None,
                  overlap_mm: float | None = None) -> tuple[SheetError, ...]:
    """The sheets ``vl make-pad`` prints ``pad`` on (same page, margin and overlap), each with
    its visible region after assembly (:func:`vlcli.pad.sheets.visible_m`) and no error."""
    layout = print_layout(pad, page, margin_mm, overlap_mm)
    return tuple(SheetError(s.row, s.col, visible_m(layout, s)) for s in layout.sheets)


def build(pad: Pad, *, seed: int, page: str = "a4", margin_mm: float | None = None,
          overlap_mm: float | None = None, sheet_sigma_mm: float = DEFAULT_SHEET_SIGMA_MM,
          sheet_sigma_deg: float = DEFAULT_SHEET_SIGMA_DEG,
          scale_sigma: float = DEFAULT_SCALE_SIGMA, curl_mm: float = DEFAULT_CURL_MM) -> AsBuilt:
    """``pad`` printed on ``page`` sheets as ``vl make-pad`` tiles it and assembled by hand.

    Seeded errors: a print scale ``1 + N(0, scale_sigma)`` about the pad origin; per taped
    joint a shift ``N(0, sheet_sigma_mm)`` on each axis and a rotation ``N(0,
    sheet_sigma_deg)``, summed over the joints from the sheet at the pad centre (which does not
    move: it is the pad frame) along the centre's row, then the sheet's column; the rotation
    turns a sheet about its own visible centre. Per sheet a curl lifting its edges ``curl_mm``
    on average (exponentially distributed) along a random axis. A pad on one sheet has no
    shift or rotation. Each marker (and nested-squares pattern) lies on the sheet holding its
    centre, rings stay where the scale puts them. A marker a cut line crosses is really in two
    pieces: :meth:`AsBuilt.place` moves every point with its own sheet, ``pad`` keeps each
    marker whole on the sheet of its centre.
    """
    for name, value in (("sheet_sigma_mm", sheet_sigma_mm), ("sheet_sigma_deg", sheet_sigma_deg),
                        ("scale_sigma", scale_sigma), ("curl_mm", curl_mm)):
        if not (math.isfinite(value) and value >= 0):
            raise ValueError(f"{name} must be a finite number >= 0, not {value!r}")
    rng = np.random.default_rng(seed)
    scale = 1.0 + scale_sigma * float(rng.standard_normal())
    regions = sheet_regions(pad, page, margin_mm, overlap_mm)
    tiled = len(regions) > 1
    steps, curls = [], []
    for _ in regions:
        dx, dy, rot = rng.standard_normal(3)
        steps.append((float(dx) * sheet_sigma_mm / 1000 * tiled,
                      float(dy) * sheet_sigma_mm / 1000 * tiled,
                      math.radians(float(rot) * sheet_sigma_deg) * tiled))
        curl = float(rng.standard_exponential()) * curl_mm / 1000  # drawn even when 0
        curls.append((curl, "x" if rng.uniform() < 0.5 else "y"))
    centre = regions[int(_sheet_index(regions, np.zeros((1, 2)))[0])]
    sheets = []
    for region, (curl, axis) in zip(regions, curls):
        path = _joint_path(regions, centre, region)
        sheets.append(replace(
            region, shift_m=(sum(steps[k][0] for k in path), sum(steps[k][1] for k in path)),
            rotation_rad=sum(steps[k][2] for k in path), curl_m=curl, curl_axis=axis))
    sheets = tuple(sheets)
    marker_sheets = tuple(int(k) for k in _sheet_index(
        sheets, np.array([m.center_m for m in pad.markers], float).reshape(-1, 2)))
    markers = tuple(_place_marker(m, sheets[k], scale) for m, k in zip(pad.markers, marker_sheets))
    nested = tuple(_place_squares(p, sheets[int(_sheet_index(sheets, np.array([p.center_m]))[0])],
                                  scale) for p in pad.nested_squares)
    rings = tuple(Ring((r.center_m[0] * scale, r.center_m[1] * scale), r.radius_m * scale,
                       r.width_m * scale) for r in pad.rings)
    bounds = tuple(v * scale for v in pad.bounds_m)
    true_pad = replace(pad, markers=markers, rings=rings, nested_squares=nested, bounds_m=bounds,
                       description=f"{pad.name} as built (seed {seed})", source=None)
    return AsBuilt(pad, true_pad, scale, sheets, marker_sheets)


def pad_as_built(pad: Pad, *, seed: int, page: str = "a4", margin_mm: float | None = None,
                 overlap_mm: float | None = None,
                 sheet_sigma_mm: float = DEFAULT_SHEET_SIGMA_MM,
                 sheet_sigma_deg: float = DEFAULT_SHEET_SIGMA_DEG,
                 scale_sigma: float = DEFAULT_SCALE_SIGMA) -> Pad:
    """The pad as built from nominal ``pad`` and ``seed``: a :class:`~vlcli.pad.Pad` whose
    markers are where they really are (same ids and order; centre, rotation and size changed).

    ``page``, ``margin_mm`` and ``overlap_mm`` are ``vl make-pad``'s (``--page``,
    ``--margin-mm``, ``--overlap-mm``; None: its defaults) and decide which marker is on which
    sheet. Marker ``i`` on sheet ``s`` (see :func:`build`, ``marker_sheets``) has its centre at
    ``s.place(center, scale)``, its rotation turned by ``s.rotation_rad`` and its size and
    quiet zone times ``scale``. Curl is not in a :class:`Pad` (it is flat): :func:`build`
    gives it. Same arguments and seed, same pad.
    """
    return build(pad, seed=seed, page=page, margin_mm=margin_mm, overlap_mm=overlap_mm,
                 sheet_sigma_mm=sheet_sigma_mm, sheet_sigma_deg=sheet_sigma_deg,
                 scale_sigma=scale_sigma, curl_mm=0.0).pad


def joints_from_centre(sheets: tuple[SheetError, ...], sheet: SheetError) -> int:
    """Taped joints between ``sheet`` and the sheet at the pad centre (rows plus columns)."""
    centre = sheets[int(_sheet_index(sheets, np.zeros((1, 2)))[0])]
    return abs(sheet.row - centre.row) + abs(sheet.col - centre.col)


def _joint_path(sheets, centre: SheetError, sheet: SheetError) -> list[int]:
    """Indices of the sheets laid one after another from the centre sheet to ``sheet``: along
    the centre's row to its column, then along its column (the centre itself not counted)."""
    where = {(s.row, s.col): k for k, s in enumerate(sheets)}
    path, row, col = [], centre.row, centre.col
    while col != sheet.col:
        col += 1 if sheet.col > col else -1
        path.append(where[(row, col)])
    while row != sheet.row:
        row += 1 if sheet.row > row else -1
        path.append(where[(row, col)])
    return path


def _sheet_index(sheets: tuple[SheetError, ...], xy: np.ndarray) -> np.ndarray:
    return region_index([s.visible_m for s in sheets], xy)


def _place_marker(marker: Marker, sheet: SheetError, scale: float) -> Marker:
    centre = sheet.place(np.array(marker.center_m), scale)[0]
    return replace(marker, size_m=marker.size_m * scale, center_m=(float(centre[0]),
                                                                    float(centre[1])),
                   rotation_rad=marker.rotation_rad + sheet.rotation_rad,
                   quiet_zone_m=marker.quiet_zone_m * scale)


def _place_squares(pattern: NestedSquares, sheet: SheetError, scale: float) -> NestedSquares:
    def square(s: Square) -> Square:
        c = sheet.place(np.array(s.center_m), scale)[0]
        return replace(s, center_m=(float(c[0]), float(c[1])), size_m=s.size_m * scale,
                       rotation_rad=s.rotation_rad + sheet.rotation_rad)

    c = sheet.place(np.array(pattern.center_m), scale)[0]
    return replace(pattern, center_m=(float(c[0]), float(c[1])),
                   sizes_m=tuple(s * scale for s in pattern.sizes_m),
                   rotation_rad=pattern.rotation_rad + sheet.rotation_rad,
                   cue=square(pattern.cue) if pattern.cue is not None else None)
