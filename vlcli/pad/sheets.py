"""The assembled pad, sheet by sheet: which part of the pad each printed sheet shows.

``vl make-pad`` tiles a pad larger than a page across sheets whose windows overlap
(:func:`vlcli.pad.pdf.plan_layout`); each sheet but those of the first row and column is cut
along the middle of its overlap with the sheet above and to its left and laid over them
(docs/make-pad.md). So every point of the assembled pad shows the sheet whose *visible region*
holds it: its window less half the overlap on every side that has a neighbour. The make-pad
tolerance (:mod:`vlcli.pad.tolerance`), the synthetic pad as built (:mod:`vlcli.synth.as_built`)
and the survey (:mod:`vlcli.survey.sheets`) all use this one model.
"""

from __future__ import annotations

import numpy as np

from vlcli.pad import Pad, pdf


def print_layout(pad: Pad, page: str = "a4", margin_mm: float | None = None,
                 overlap_mm: float | None = None) -> pdf.Layout:
    """The sheets ``vl make-pad PAD --page PAGE`` (with these margins) prints ``pad`` on."""
    return pdf.plan_layout(
        pdf.pad_artwork(pad), pdf.parse_page(page),
        pdf.DEFAULT_MARGIN_MM if margin_mm is None else margin_mm,
        pdf.DEFAULT_OVERLAP_MM if overlap_mm is None else overlap_mm)


def visible_m(layout: pdf.Layout, sheet: pdf.Sheet) -> tuple[float, float, float, float]:
    """The pad region (xmin, ymin, xmax, ymax) ``sheet`` shows once the pad is assembled."""
    half = layout.overlap_mm / 2000
    x0, y0, x1, y1 = sheet.window_m
    return (x0 + (half if sheet.col > 1 else 0.0), y0 + (half if sheet.row < layout.rows else 0.0),
            x1 - (half if sheet.col < layout.columns else 0.0), y1 - (half if sheet.row > 1 else 0.0))


def region_index(regions_m, xy_m) -> np.ndarray:
    """Index (N,) into ``regions_m`` (K visible regions, xmin, ymin, xmax, ymax) of the first
    region holding each pad point (N, 2); the nearest region centre for points off every one."""
    boxes = np.asarray(regions_m, dtype=float).reshape(-1, 4)
    xy = np.asarray(xy_m, dtype=float).reshape(-1, 2)
    index = np.full(len(xy), -1, np.int64)
    for k, (x0, y0, x1, y1) in enumerate(boxes):
        inside = (xy[:, 0] >= x0) & (xy[:, 0] <= x1) & (xy[:, 1] >= y0) & (xy[:, 1] <= y1)
        index[(index < 0) & inside] = k
    if (index < 0).any():
        centres = np.column_stack([(boxes[:, 0] + boxes[:, 2]) / 2, (boxes[:, 1] + boxes[:, 3]) / 2])
        off = np.nonzero(index < 0)[0]
        index[off] = np.argmin(((xy[off, None, :] - centres[None]) ** 2).sum(axis=2), axis=1)
    return index
