"""Pad files that do not describe the print, for the validity gate's tests and bench/locate.py:
the gate must refuse (or drop the markers concerned) whatever noise it allows for.

Each kind is built from the pad that is really printed (``aruco-8`` in the tests and the bench)
and names the markers whose file entry is wrong:

- ``layout``: the file has the markers off the centre on a circle 500/380 times as large as
  the print's (a 500 mm circle for aruco-8's 380 mm), and the nested marker turned a quarter
  turn from how it is printed;
- ``size``: the file gives two markers the wrong size (the largest one off the centre, 40 %
  too small, as 135 mm printed 81 mm; the nested one, half its size);
- ``swapped``: the file swaps two pairs of ids (the centre pair; the second and the fifth
  marker off the centre);
- ``charuco``: a ChArUco board (5x7 squares of 40 mm, 20 mm DICT_6X6_250 markers, ids 0-16)
  is what is printed; the file is the pad, whose ids it shares.

A frame can show a wrong file only where it shows a wrong marker together with another one
(one marker alone always fits some pose); for ``layout``, with one that is right: markers all
on the wrong circle can agree on a wrong pose, as a rigid error of everything in view is no
error the image can show (:meth:`WrongPad.testable`).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from vlcli.pad import Pad

KINDS = ("layout", "size", "swapped", "charuco")
LAYOUT_SCALE = 500 / 380


@dataclass(frozen=True)
class WrongPad:
    kind: str
    pad_file: Pad  # what the estimator is told
    printed: Pad  # what lies on the ground
    wrong_ids: frozenset[int]  # ids whose file entry differs from the print

    def testable(self, detected_ids) -> bool:
        """Can these detections show that the file is wrong?"""
        ids = list(detected_ids)
        wrong = [i for i in ids if i in self.wrong_ids]
        if self.kind == "layout":
            return bool(wrong) and len(wrong) < len(ids)
        return bool(wrong) and len(ids) >= 2

    def caught(self, result) -> bool:
        """The gate refused the frame or rests its pose on right markers only."""
        return not result.found or not set(result.used_ids) & self.wrong_ids


def wrong_pad(pad: Pad, kind: str) -> WrongPad:
    """The wrong file ``kind`` (one of :data:`KINDS`) for the printed ``pad``."""
    nested = [m for m in pad.markers if m.nested_in is not None]
    outers = [m for m in pad.markers if m.nested_in is None and m.center_m != (0.0, 0.0)]
    centre = [m for m in pad.markers if m.nested_in is None and m.center_m == (0.0, 0.0)]
    if kind == "charuco":
        from vlcli.pad.board import CHARUCO, Board
        from vlcli.synth.target import PlanarTarget

        board = PlanarTarget.from_board(Board(CHARUCO, 5, 7, 0.04, 0.02, "DICT_6X6_250"))
        printed = Pad("charuco-5x7", markers=board.markers, bounds_m=board.bounds_m)
        shared = {m.id for m in board.markers} & {m.id for m in pad.markers}
        return WrongPad(kind, pad, printed, frozenset(shared))
    changes: dict[int, dict] = {}
    if kind == "layout":
        for m in outers:
            changes[m.id] = {"center_m": tuple(LAYOUT_SCALE * v for v in m.center_m)}
        for m in nested[:1]:
            changes[m.id] = {"rotation_rad": m.rotation_rad + math.pi / 2}
    elif kind == "size":
        big = max(outers, key=lambda m: m.size_m)
        changes[big.id] = {"size_m": round(0.6 * big.size_m, 6)}
        for m in nested[:1]:
            changes[m.id] = {"size_m": round(0.5 * m.size_m, 6)}
    elif kind == "swapped":
        pairs = [(centre[0], nested[0])] if centre and nested else []
        if len(outers) >= 5:
            pairs.append((outers[1], outers[4]))
        for a, b in pairs:
            geometry = ("size_m", "center_m", "rotation_rad", "quiet_zone_m")
            changes[a.id] = {k: getattr(b, k) for k in geometry} | {"nested_in": None}
            changes[b.id] = {k: getattr(a, k) for k in geometry} | {"nested_in": None}
    else:
        raise ValueError(f"unknown wrong pad kind {kind!r} (one of {', '.join(KINDS)})")
    markers = tuple(dataclasses.replace(m, **changes.get(m.id, {})) for m in pad.markers)
    return WrongPad(kind, dataclasses.replace(pad, markers=markers, name=f"{pad.name}-{kind}"),
                    pad, frozenset(changes))
