"""Which sheet of a tiled print holds which marker, from the layout ``vl make-pad`` prints.

Assembled as docs/make-pad.md says (each sheet but row 1 / col 1 cut along its top and left
cut lines and laid over its neighbours), a sheet shows the pad between the cut lines around it:
the middle of each overlap. A marker across a cut line lies on two (or more) sheets.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vlcli.pad import Marker, Pad
from vlcli.pad import pdf as pad_pdf

_SAMPLES = 21  # per side of a marker, to measure how much of it each sheet holds


@dataclass(frozen=True)
class SheetArea:
    """The part of the pad one sheet shows once the pad is assembled."""

    number: int  # as printed in the sheet's footer: "sheet N of M"
    row: int
    col: int
    area_m: tuple[float, float, float, float]  # xmin, ymin, xmax, ymax

    @property
    def label(self) -> str:
        return f"sheet {self.number} (row {self.row} / col {self.col})"

    @property
    def center_m(self) -> tuple[float, float]:
        x0, y0, x1, y1 = self.area_m
        return (x0 + x1) / 2, (y0 + y1) / 2


@dataclass(frozen=True)
class Tiling:
    layout: pad_pdf.Layout
    sheets: tuple[SheetArea, ...]

    @property
    def tiled(self) -> bool:
        return self.layout.tiled

    def sheet_at(self, xy_m: np.ndarray) -> np.ndarray:
        """Index into :attr:`sheets` of the sheet showing each pad point (N, 2): by the cut
        lines, so a point beyond the pad's edge counts for the sheet at that edge."""
        xy = np.asarray(xy_m, dtype=float).reshape(-1, 2)
        lay = self.layout
        col_cuts = [self.sheets[c].area_m[0] for c in range(1, lay.columns)]
        row_cuts = [self.sheets[r * lay.columns].area_m[3] for r in range(1, lay.rows)]
        col = np.searchsorted(np.asarray(col_cuts), xy[:, 0], side="right")
        row = np.searchsorted(-np.asarray(row_cuts), -xy[:, 1], side="left")
        return row * lay.columns + col

    def shares(self, marker: Marker) -> list[tuple[SheetArea, float]]:
        """The sheets holding ``marker`` and the share of its area each holds, largest first
        (ties: the earlier sheet)."""
        h = marker.size_m / 2
        u = (np.arange(_SAMPLES) + 0.5) / _SAMPLES * 2 * h - h
        local = np.stack(np.meshgrid(u, u), axis=-1).reshape(-1, 2)
        which = self.sheet_at(marker.to_pad(local))
        counts = np.bincount(which, minlength=len(self.sheets))
        order = sorted(np.nonzero(counts)[0], key=lambda i: (-counts[i], i))
        return [(self.sheets[i], float(counts[i] / len(which))) for i in order]


def tiling(pad: Pad, page: str = "a4", margin_mm: float | None = None,
           overlap_mm: float | None = None) -> Tiling:
    """How ``vl make-pad PAD --page PAGE`` (with these margins) tiles ``pad``: the visible
    regions are :func:`vlcli.synth.as_built.sheet_regions`', the one model of the assembly."""
    from vlcli.synth.as_built import sheet_regions

    layout = pad_pdf.plan_layout(
        pad_pdf.pad_artwork(pad), pad_pdf.parse_page(page),
        pad_pdf.DEFAULT_MARGIN_MM if margin_mm is None else margin_mm,
        pad_pdf.DEFAULT_OVERLAP_MM if overlap_mm is None else overlap_mm)
    regions = sheet_regions(pad, page, margin_mm, overlap_mm)
    return Tiling(layout, tuple(
        SheetArea((r.row - 1) * layout.columns + r.col, r.row, r.col,  # = its page when tiled
                  tuple(float(v) for v in r.visible_m)) for r in regions))
