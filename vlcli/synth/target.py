"""What the synthetic camera looks at: a printed sheet lying in the plane z = 0."""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from vlcli.pad.board import CHARUCO, Board, board_shapes
from vlcli.pad import Marker, Pad
from vlcli.pad.drawing import WHITE, Disc, Grid, Polygon, Shape, pad_shapes, shape_bounds


@dataclass(frozen=True, eq=False)
class PlanarTarget:
    """Shapes on a white sheet covering ``bounds_m`` (xmin, ymin, xmax, ymax) of the plane.

    ``markers`` and ``points_m`` say what the truth of a capture reports: the pad's (or a
    ChArUco board's) markers and, for a board, its inner corners (N, 3) in this frame.
    """

    shapes: tuple[Shape, ...]
    bounds_m: tuple[float, float, float, float]
    markers: tuple[Marker, ...] = ()
    points_m: np.ndarray | None = None
    name: str = ""

    @classmethod
    def from_pad(cls, pad: Pad) -> PlanarTarget:
        return cls(tuple(pad_shapes(pad)), pad.bounds_m, tuple(pad.markers), name=pad.name)

    @classmethod
    def from_board(cls, board: Board, margin_m: float | None = None) -> PlanarTarget:
        """A board centred on the origin, y up; see :func:`board_points_to_target`."""
        w, h = board.size_m
        m = board.square_m / 2 if margin_m is None else margin_m
        markers = ()
        if board.kind == CHARUCO:
            markers = tuple(Marker(i, board.marker_m, (bx - w / 2, h / 2 - by), board.dictionary)
                            for i, (bx, by) in board.marker_ids_and_centres_m())
        return cls(tuple(board_shapes(board)), (-w / 2 - m, -h / 2 - m, w / 2 + m, h / 2 + m),
                   markers, board_points_to_target(board, board.corners_board_m()),
                   name=board.describe())

    @functools.cached_property
    def layers(self) -> tuple[tuple[Polygon | Disc, int], ...]:
        """Convex polygons and discs with their grey level, in paint order, sheet first."""
        xmin, ymin, xmax, ymax = self.bounds_m
        sheet = np.array([[xmin, ymax], [xmax, ymax], [xmax, ymin], [xmin, ymin]], dtype=float)
        out: list[tuple[Polygon | Disc, int]] = [(Polygon(sheet, WHITE), WHITE)]
        for shape in self.shapes:
            parts = shape.polygons() if isinstance(shape, Grid) else [shape]
            out.extend((p, int(p.color)) for p in parts)
        return tuple(out)

    @functools.cached_property
    def shape_bounds_m(self) -> np.ndarray:
        """(len(shapes), 4) boxes xmin, ymin, xmax, ymax, to skip shapes far from samples."""
        return np.array([shape_bounds(s) for s in self.shapes], dtype=float).reshape(-1, 4)


def board_points_to_target(board: Board, points_board_m: np.ndarray) -> np.ndarray:
    """Board-frame points (OpenCV: origin top-left, y down) in the target frame (centre, y up)."""
    w, h = board.size_m
    p = np.asarray(points_board_m, dtype=float).reshape(-1, 3)
    return np.column_stack([p[:, 0] - w / 2, h / 2 - p[:, 1], -p[:, 2]])
