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
from vlcli.pad.sheets import print_layout, region_index, visible_m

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
        """Index into :attr:`sheets` of the sheet showing each pad point (N, 2); a point beyond
        the pad's edge counts for the nearest sheet."""
        return region_index([s.area_m for s in self.sheets], xy_m)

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
    regions are :func:`vlcli.pad.sheets.visible_m`', the one model of the assembly."""
    layout = print_layout(pad, page, margin_mm, overlap_mm)
    return Tiling(layout, tuple(
        SheetArea((s.row - 1) * layout.columns + s.col, s.row, s.col,  # = its page when tiled
                  visible_m(layout, s)) for s in layout.sheets))
