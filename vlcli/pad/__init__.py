"""Landing pads: what is printed, where, in the pad frame.

Pad frame P: origin at the pad centre on its surface, x toward the printed pad's right edge,
y toward its top edge, z up out of the pad. Inside vl everything is in metres and radians; the
YAML file people write uses millimetres and degrees (see docs/pads.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vlcli.pad import dictionaries


@dataclass(frozen=True)
class Marker:
    """One ArUco/AprilTag marker printed on the pad."""

    id: int
    size_m: float  # outer edge of the black border
    center_m: tuple[float, float]
    dictionary: str  # canonical OpenCV name, e.g. DICT_6X6_250
    rotation_rad: float = 0.0  # counter-clockwise about +z, seen from above
    quiet_zone_m: float = 0.0  # white margin kept clear around the marker
    nested_in: int | None = None  # id of the marker this one is printed inside
    tolerance_m: float | None = None  # as built: how far its corners may lie from center_m's
    #                                   (None: the pad's tolerance_m)

    @property
    def cells(self) -> int:
        """Cells per side, border included (8 for a 6x6 dictionary)."""
        return dictionaries.bits_per_side(self.dictionary) + 2

    @property
    def cell_m(self) -> float:
        return self.size_m / self.cells

    def to_pad(self, local_m: np.ndarray) -> np.ndarray:
        """Marker-local (x right, y up, metres) points (N, 2) to pad-frame points (N, 2)."""
        c, s = math.cos(self.rotation_rad), math.sin(self.rotation_rad)
        rot = np.array([[c, -s], [s, c]])
        return np.asarray(local_m, dtype=float) @ rot.T + np.asarray(self.center_m)

    def corners_pad_m(self) -> np.ndarray:
        """The four corners (4, 3) in OpenCV's order: top-left, top-right, bottom-right,
        bottom-left of the marker as printed, z = 0."""
        h = self.size_m / 2
        xy = self.to_pad(np.array([[-h, h], [h, h], [h, -h], [-h, -h]]))
        return np.column_stack([xy, np.zeros(4)])

    def outline_pad_m(self, margin_m: float = 0.0) -> np.ndarray:
        """The marker's square grown by ``margin_m`` on every side, as (4, 2) pad points."""
        h = self.size_m / 2 + margin_m
        return self.to_pad(np.array([[-h, h], [h, h], [h, -h], [-h, -h]]))


@dataclass(frozen=True)
class Ring:
    """A printed black ring (annulus) or, with ``width_m`` equal to ``radius_m``, a disc."""

    center_m: tuple[float, float]
    radius_m: float  # outer radius
    width_m: float

    @property
    def inner_radius_m(self) -> float:
        return self.radius_m - self.width_m


@dataclass(frozen=True)
class Square:
    """A filled square, e.g. the orientation cue of a nested-squares pattern."""

    center_m: tuple[float, float]
    size_m: float
    color: str  # "black" or "white"
    rotation_rad: float = 0.0

    def outline_pad_m(self) -> np.ndarray:
        h = self.size_m / 2
        c, s = math.cos(self.rotation_rad), math.sin(self.rotation_rad)
        local = np.array([[-h, h], [h, h], [h, -h], [-h, -h]])
        return local @ np.array([[c, -s], [s, c]]).T + np.asarray(self.center_m)


@dataclass(frozen=True)
class NestedSquares:
    """Seed 001's marker: concentric squares of alternating colour, outermost black.

    ``sizes_m`` run from the outermost square inward. ``cue`` breaks the pattern's 90-degree
    symmetry so yaw is not ambiguous.
    """

    center_m: tuple[float, float]
    sizes_m: tuple[float, ...]
    rotation_rad: float = 0.0
    cue: Square | None = None

    def squares(self) -> list[Square]:
        """The squares to paint, outermost first, cue last."""
        out = [
            Square(self.center_m, size, "black" if i % 2 == 0 else "white", self.rotation_rad)
            for i, size in enumerate(self.sizes_m)
        ]
        if self.cue is not None:
            out.append(self.cue)
        return out


@dataclass(frozen=True)
class Pad:
    """Everything printed on one landing pad."""

    name: str
    markers: tuple[Marker, ...] = ()
    rings: tuple[Ring, ...] = ()
    nested_squares: tuple[NestedSquares, ...] = ()
    bounds_m: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)  # xmin, ymin, xmax, ymax
    description: str = ""
    source: str | None = None  # the file it was read from, if any
    # as built: how far (m, per axis, 1 sigma) a marker's corners may lie from where the file
    # puts them (print accuracy, sheets taped by hand); None: not stated (docs/pads.md)
    tolerance_m: float | None = None

    @property
    def size_m(self) -> tuple[float, float]:
        xmin, ymin, xmax, ymax = self.bounds_m
        return xmax - xmin, ymax - ymin

    @property
    def dictionaries(self) -> list[str]:
        return sorted({m.dictionary for m in self.markers})

    def marker(self, marker_id: int, dictionary: str | None = None) -> Marker | None:
        """The marker with this id (in ``dictionary``, or the pad's only dictionary)."""
        for m in self.markers:
            if m.id == marker_id and dictionary in (None, m.dictionary):
                return m
        return None

    def summary(self) -> str:
        """One line a person can check a print against."""
        if self.markers:
            parts = ", ".join(f"#{m.id} {m.size_m * 1000:g}" for m in self.markers)
            dicts = "/".join(dictionaries.label(d) for d in self.dictionaries)
            return f"{self.name}: {dicts}, markers (id edge mm): {parts}"
        sizes = "; ".join(
            " ".join(f"{s * 1000:g}" for s in p.sizes_m) for p in self.nested_squares
        )
        return f"{self.name}: nested squares (edges mm): {sizes}"
