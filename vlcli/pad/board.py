"""Calibration boards (chessboard, ChArUco), counted in squares as a person counts a print.

A board's own frame follows OpenCV: origin at the top-left corner of the printed squares,
x right, y down, z into the board. :func:`board_shapes` gives the printed shapes in a
pad-like frame (origin at the board centre, y up) so boards print like pads.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from vlcli.pad import dictionaries
from vlcli.errors import InputError, InputErrors
from vlcli.pad.file import MIN_CELL_MM

CHESSBOARD = "chessboard"
CHARUCO = "charuco"
KINDS = (CHARUCO, CHESSBOARD)
FORMAT_VERSION = 1
MIN_SQUARE_MM = 3.0
# Squares along a side: more is no board a camera resolves, and takes minutes to lay out.
MAX_SQUARES = 50
MAX_SQUARE_MM = 1000.0  # a board of metre squares is no calibration board any more


@dataclass(frozen=True)
class Board:
    kind: str
    squares_x: int  # squares across (columns)
    squares_y: int  # squares down (rows)
    square_m: float
    marker_m: float = 0.0  # ChArUco only
    dictionary: str = "DICT_6X6_250"  # ChArUco only

    @property
    def inner_corners(self) -> tuple[int, int]:
        """Inner corners across and down: what OpenCV's chessboard functions call the pattern size."""
        return self.squares_x - 1, self.squares_y - 1

    @property
    def size_m(self) -> tuple[float, float]:
        return self.squares_x * self.square_m, self.squares_y * self.square_m

    def describe(self) -> str:
        cx, cy = self.inner_corners
        text = (f"{self.kind} {self.squares_x}x{self.squares_y} squares ({cx}x{cy} inner corners), "
                f"{self.square_m * 1000:g} mm squares")
        if self.kind == CHARUCO:
            text += f", {self.marker_m * 1000:g} mm markers, {dictionaries.label(self.dictionary)}"
        return text

    def corners_board_m(self) -> np.ndarray:
        """Inner corners (N, 3) in the board frame, row by row: OpenCV's order for both kinds."""
        cx, cy = self.inner_corners
        xs, ys = np.meshgrid(np.arange(1, cx + 1), np.arange(1, cy + 1))
        return np.column_stack([xs.ravel() * self.square_m, ys.ravel() * self.square_m,
                                np.zeros(cx * cy)])

    def to_cv2(self):
        """The ``cv2.aruco.CharucoBoard`` (ChArUco boards only)."""
        import cv2

        if self.kind != CHARUCO:
            raise ValueError("only ChArUco boards have an OpenCV board object")
        return cv2.aruco.CharucoBoard((self.squares_x, self.squares_y), self.square_m,
                                      self.marker_m, dictionaries.get(self.dictionary))

    def marker_ids_and_centres_m(self) -> list[tuple[int, tuple[float, float]]]:
        """ChArUco markers: id and centre in the board frame, in OpenCV's layout."""
        board = self.to_cv2()
        out = []
        for marker_id, corners in zip(board.getIds().ravel(), board.getObjPoints()):
            c = np.asarray(corners).reshape(4, 3)[:, :2].mean(axis=0)
            out.append((int(marker_id), (float(c[0]), float(c[1]))))
        return out


def board_shapes(board: Board):
    """The board's printed shapes, origin at the board centre, x right, y up (as a pad)."""
    from vlcli.pad import Marker
    from vlcli.pad.drawing import BLACK, Polygon, marker_shapes

    w, h = board.size_m
    shapes = []
    s = board.square_m
    for row in range(board.squares_y):
        for col in range(board.squares_x):
            if (row + col) % 2 == 0:  # the top-left square is black, as OpenCV prints it
                x0, y1 = col * s - w / 2, h / 2 - row * s
                shapes.append(Polygon(np.array([[x0, y1], [x0 + s, y1], [x0 + s, y1 - s],
                                                [x0, y1 - s]]), BLACK))
    if board.kind == CHARUCO:
        for marker_id, (bx, by) in board.marker_ids_and_centres_m():
            marker = Marker(marker_id, board.marker_m, (bx - w / 2, h / 2 - by), board.dictionary)
            shapes.extend(marker_shapes(marker))
    return shapes


# ---- parsing what people type ---------------------------------------------------------------

_LENGTH = re.compile(r"^\s*([0-9]*\.?[0-9]+)\s*(mm|cm|m|in)?\s*$", re.IGNORECASE)
_UNIT_MM = {"mm": 1.0, "cm": 10.0, "m": 1000.0, "in": 25.4}


def parse_length_mm(text: str | float, field: str = "length") -> float:
    """``30mm``, ``3cm``, ``0.03m``, ``1.5in`` or a bare number of millimetres, as mm."""
    if isinstance(text, (int, float)) and not isinstance(text, bool):
        value, unit = float(text), "mm"
    else:
        match = _LENGTH.match(str(text))
        if not match:
            raise InputError(f"{text!r} is not a length (e.g. 30mm, 3cm, 0.03m)", field=field)
        value, unit = float(match.group(1)), (match.group(2) or "mm").lower()
    mm = value * _UNIT_MM[unit]
    if not mm > 0 or not math.isfinite(mm):
        raise InputError(f"{text!r} must be greater than 0", field=field)
    return mm


def parse_squares(text: str, field: str = "squares") -> tuple[int, int]:
    """``7x5`` (squares across x down) as (7, 5)."""
    match = re.match(r"^\s*(\d+)\s*[xX×]\s*(\d+)\s*$", str(text))
    if not match:
        raise InputError(f"{text!r} is not a square count like 7x5 (across x down)", field=field)
    sx, sy = int(match.group(1)), int(match.group(2))
    if sx < 3 or sy < 3:
        raise InputError(f"{text!r}: a board needs at least 3x3 squares", field=field)
    if sx > MAX_SQUARES or sy > MAX_SQUARES:
        raise InputError(f"{text!r}: at most {MAX_SQUARES} squares a side", field=field)
    return sx, sy


def make_board(kind: str, squares: str, square_size: str, marker_size: str | None = None,
               dictionary: str | None = None) -> Board:
    """A board from command-line words; says what is missing or wrong."""
    kind = str(kind).lower()
    if kind not in KINDS:
        raise InputError(f"unknown board {kind!r} (known: {', '.join(KINDS)})", field="--board")
    sx, sy = parse_squares(squares, "--squares")
    square_mm = parse_length_mm(square_size, "--square-size")
    if square_mm < MIN_SQUARE_MM:
        raise InputError(f"{square_size!r} is too small to print and detect (at least "
                         f"{MIN_SQUARE_MM:g} mm)", field="--square-size")
    if square_mm > MAX_SQUARE_MM:
        raise InputError(f"{square_size!r} is larger than a board square can be (at most "
                         f"{MAX_SQUARE_MM:g} mm)", field="--square-size")
    if kind == CHESSBOARD:
        return Board(CHESSBOARD, sx, sy, square_mm / 1000)
    if marker_size is None:
        raise InputError("a ChArUco board needs --marker-size (e.g. 22mm)", field="--marker-size")
    marker_mm = parse_length_mm(marker_size, "--marker-size")
    return _checked_charuco(sx, sy, square_mm, marker_mm, dictionary or "6x6_250",
                            lambda field, msg: InputError(msg, field=field))


def _checked_charuco(sx, sy, square_mm, marker_mm, dictionary, error, base_dir=None) -> Board:
    if marker_mm >= square_mm:
        raise error("--marker-size", f"the marker ({marker_mm:g} mm) must be smaller than the "
                                     f"square ({square_mm:g} mm)")
    try:
        name = dictionaries.canonical_name(dictionary, base_dir)
    except InputError as exc:
        raise error("--dict", str(exc)) from None
    cells = dictionaries.bits_per_side(name) + 2
    if marker_mm / cells < MIN_CELL_MM:
        raise error("--marker-size", f"{marker_mm:g} mm is too small to print: its cells would "
                                     f"be {marker_mm / cells:.2f} mm (at least {MIN_CELL_MM:g} mm)")
    needed = (sx * sy) // 2
    if needed > dictionaries.size(name):
        raise error("--dict", f"{name} has {dictionaries.size(name)} ids; a {sx}x{sy} board "
                              f"needs {needed}")
    return Board(CHARUCO, sx, sy, square_mm / 1000, marker_mm / 1000, name)


# ---- board files ------------------------------------------------------------------------------


def board_to_dict(board: Board) -> dict:
    out: dict[str, Any] = {"vl_board": FORMAT_VERSION, "board": board.kind,
                           "squares": [board.squares_x, board.squares_y],
                           "inner_corners": list(board.inner_corners),
                           "square_size_mm": round(board.square_m * 1000, 6)}
    if board.kind == CHARUCO:
        out["marker_size_mm"] = round(board.marker_m * 1000, 6)
        out["dictionary"] = board.dictionary
    return out


def dump_board(board: Board) -> str:
    import yaml

    return (f"# vl calibration board (read by vl calibrate --board FILE)\n# {board.describe()}\n"
            + yaml.safe_dump(board_to_dict(board), sort_keys=False))


def board_from_dict(data: Any, source: str | None = None) -> Board:
    problems: list[str] = []
    if not isinstance(data, dict):
        raise InputError("a board file must be a YAML mapping", source=source)
    kind = str(data.get("board", "")).lower()
    if kind not in KINDS:
        problems.append(f"board: {data.get('board')!r} is not one of {', '.join(KINDS)}")
    squares = data.get("squares")
    if (not isinstance(squares, list) or len(squares) != 2
            or not all(isinstance(v, int) and not isinstance(v, bool) and 3 <= v <= MAX_SQUARES
                       for v in squares)):
        problems.append(f"squares: {squares!r} must be [across, down], each from 3 to "
                        f"{MAX_SQUARES}")
    size = data.get("square_size_mm")
    if not _length_mm(size, MAX_SQUARE_MM):
        problems.append(f"square_size_mm: {size!r} must be a number > 0 and at most "
                        f"{MAX_SQUARE_MM:g}")
    if problems:
        raise InputErrors(problems, source=source)
    if kind == CHESSBOARD:
        return Board(CHESSBOARD, squares[0], squares[1], size / 1000)
    marker = data.get("marker_size_mm")
    if not _length_mm(marker, MAX_SQUARE_MM):
        raise InputError(f"{marker!r} must be a number > 0 and at most {MAX_SQUARE_MM:g}",
                         source=source, field="marker_size_mm")

    def error(field: str, message: str) -> InputError:
        names = {"--marker-size": "marker_size_mm", "--dict": "dictionary"}
        return InputError(message, source=source, field=names.get(field, field))

    return _checked_charuco(squares[0], squares[1], float(size), float(marker),
                            data.get("dictionary", "6x6_250"), error,
                            Path(source).parent if source else None)


def _length_mm(value: Any, most: float) -> bool:
    """A finite number of millimetres above 0 and at most ``most`` (NaN is none)."""
    return (isinstance(value, (int, float)) and not isinstance(value, bool)
            and 0 < value <= most)


def load_board_file(path: str | Path) -> Board:
    from vlcli.yaml_file import load_yaml_file

    return board_from_dict(load_yaml_file(path), source=str(path))
