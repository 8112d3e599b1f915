"""The pad as built: how far each marker's corners may lie from where the pad file puts them,
from how the pad was tiled (``vl make-pad`` writes it into the pad file as ``tolerance_mm``;
docs/pads.md says how the figures were chosen).

- one sheet: the printer's accuracy only, :data:`PRINT_TOLERANCE_MM`;
- taped sheets: each joint aligned by hand adds an independent :data:`JOINT_TOLERANCE_MM`,
  so a marker ``k`` joints away from the central sheet (counted along rows and columns) is
  ``hypot(PRINT, JOINT * sqrt(k))`` off; a marker cut by a joint counts its farthest corner.

The figures are 1 sigma, per axis, in millimetres.
"""

from __future__ import annotations

import dataclasses
import math

PRINT_TOLERANCE_MM = 0.3
JOINT_TOLERANCE_MM = 0.5


def joint_tolerance_mm(joints: int) -> float:
    """The tolerance of a marker ``joints`` taped joints from the central sheet."""
    return math.hypot(PRINT_TOLERANCE_MM, JOINT_TOLERANCE_MM * math.sqrt(max(joints, 0)))


def tiled(pad, layout):
    """``pad`` with the tolerance of ``layout`` (a :class:`vlcli.pad.pdf.Layout`): per marker,
    and pad-wide the largest. A pad that states a tolerance already is returned unchanged."""
    from vlcli.pad.sheets import region_index, visible_m

    if pad.tolerance_m is not None or any(m.tolerance_m is not None for m in pad.markers):
        return pad
    sheets = layout.sheets
    regions = [visible_m(layout, s) for s in sheets]

    def joints_at(xy_m) -> list[int]:  # joints from the centre sheet to each point's sheet
        return [abs(sheets[k].row - centre.row) + abs(sheets[k].col - centre.col)
                for k in region_index(regions, xy_m)]

    centre = sheets[int(region_index(regions, [(0.0, 0.0)])[0])]
    markers, worst = [], PRINT_TOLERANCE_MM
    for m in pad.markers:
        joints = max(joints_at(m.corners_pad_m()[:, :2]))
        tolerance = joint_tolerance_mm(joints) if len(sheets) > 1 else PRINT_TOLERANCE_MM
        worst = max(worst, tolerance)
        markers.append(dataclasses.replace(m, tolerance_m=round(tolerance, 3) / 1000))
    if len(sheets) > 1 and pad.nested_squares:
        far = max(abs(s.row - centre.row) + abs(s.col - centre.col) for s in sheets)
        worst = max(worst, joint_tolerance_mm(far))
    return dataclasses.replace(pad, markers=tuple(markers), tolerance_m=round(worst, 3) / 1000)
