"""What the synthetic camera looks at: a printed sheet lying in the plane z = 0."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vlcli.board import Board, board_shapes
from vlcli.pad import Pad
from vlcli.pad_drawing import Shape, pad_shapes


@dataclass(frozen=True)
class PlanarTarget:
    """Shapes on a white sheet covering ``bounds_m`` (xmin, ymin, xmax, ymax) of the plane."""

    shapes: tuple[Shape, ...]
    bounds_m: tuple[float, float, float, float]

    @classmethod
    def from_pad(cls, pad: Pad) -> "PlanarTarget":
        return cls(tuple(pad_shapes(pad)), pad.bounds_m)

    @classmethod
    def from_board(cls, board: Board, margin_m: float | None = None) -> "PlanarTarget":
        """A board centred on the origin, y up; see :func:`board_points_to_target`."""
        w, h = board.size_m
        m = board.square_m / 2 if margin_m is None else margin_m
        return cls(tuple(board_shapes(board)), (-w / 2 - m, -h / 2 - m, w / 2 + m, h / 2 + m))


def board_points_to_target(board: Board, points_board_m: np.ndarray) -> np.ndarray:
    """Board-frame points (OpenCV: origin top-left, y down) in the target frame (centre, y up)."""
    w, h = board.size_m
    p = np.asarray(points_board_m, dtype=float).reshape(-1, 3)
    return np.column_stack([p[:, 0] - w / 2, h / 2 - p[:, 1], -p[:, 2]])
