"""Board corners found in one image: which corners, where in the image, where on the board."""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from vlcli.pad import dictionaries
from vlcli.pad.board import CHARUCO, Board
from vlcli.detection.aruco import to_gray

# Fewest corners a view may have to be used: a pose needs 4, a useful view rather more.
MIN_CORNERS = 6


@dataclass(frozen=True)
class BoardView:
    """What one image shows of the board. ``ids`` index :meth:`Board.corners_board_m`."""

    source: str
    image_size: tuple[int, int]  # width, height in pixels
    ids: np.ndarray  # (N,) int
    corners_px: np.ndarray  # (N, 2) float64, distorted image coordinates
    points_board_m: np.ndarray  # (N, 3) float64, OpenCV's board frame
    markers: int = 0  # ChArUco markers decoded
    foreign_ids: tuple[int, ...] = ()  # marker ids seen that the board does not have

    @property
    def count(self) -> int:
        return len(self.ids)


@functools.lru_cache(maxsize=8)
def _charuco_detector(board: Board):
    import cv2

    charuco_params = cv2.aruco.CharucoParameters()
    charuco_params.tryRefineMarkers = True
    detector_params = cv2.aruco.DetectorParameters()
    detector_params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    return cv2.aruco.CharucoDetector(board.to_cv2(), charuco_params, detector_params)


def _to_gray(image: np.ndarray) -> np.ndarray:
    """A grey uint8 image, whatever the channels (BGR, BGRA) and type (a float render)."""
    if image.dtype != np.uint8:
        image = np.clip(image, 0, 255).astype(np.uint8)
    return to_gray(image)


def detect_view(image: np.ndarray, board: Board, source: str = "image") -> BoardView:
    """The board corners ``image`` shows (possibly none). Never raises on a picture."""
    gray = _to_gray(image)
    size = (gray.shape[1], gray.shape[0])
    if board.kind == CHARUCO:
        ids, corners, markers, foreign = _detect_charuco(gray, board)
    else:
        ids, corners = _detect_chessboard(gray, board)
        markers, foreign = 0, ()
    points = board.corners_board_m()[ids] if len(ids) else np.zeros((0, 3))
    return BoardView(source, size, ids, corners, points, markers, foreign)


def _detect_charuco(gray: np.ndarray, board: Board):
    corners, ids, _marker_corners, marker_ids = _charuco_detector(board).detectBoard(gray)
    known = {int(i) for i in board.to_cv2().getIds().ravel()}
    seen = [] if marker_ids is None else [int(i) for i in marker_ids.ravel()]
    foreign = tuple(sorted(set(seen) - known))
    if ids is None or len(ids) == 0:
        return np.zeros(0, dtype=int), np.zeros((0, 2)), len(seen) - len(foreign), foreign
    return (ids.ravel().astype(int), corners.reshape(-1, 2).astype(np.float64),
            len(seen) - len(foreign), foreign)


def _detect_chessboard(gray: np.ndarray, board: Board):
    """OpenCV's classic detector refined by ``cornerSubPix`` (the most accurate on our
    renders, and fast), the sector-based detector when the classic one finds nothing."""
    import cv2

    pattern = board.inner_corners
    flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE | cv2.CALIB_CB_FAST_CHECK
    found, corners = cv2.findChessboardCorners(gray, pattern, flags=flags)
    if not found:
        found, corners = cv2.findChessboardCornersSB(gray, pattern,
                                                     flags=cv2.CALIB_CB_NORMALIZE_IMAGE)
    if not found:
        return np.zeros(0, dtype=int), np.zeros((0, 2))
    corners = corners.reshape(-1, 1, 2).astype(np.float32)
    grid = corners.reshape(pattern[1], pattern[0], 2)
    spacing = min(np.linalg.norm(np.diff(grid, axis=0), axis=2).min(),
                  np.linalg.norm(np.diff(grid, axis=1), axis=2).min())
    half = int(np.clip(0.3 * spacing, 2, 10))
    criteria = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 100, 1e-4)
    corners = cv2.cornerSubPix(gray, corners, (half, half), (-1, -1), criteria)
    return np.arange(pattern[0] * pattern[1]), corners.reshape(-1, 2).astype(np.float64)


def markers_of_any_dictionary(image: np.ndarray, board: Board) -> list[str]:
    """Names of common dictionaries whose markers ``image`` shows: a hint when the board
    definition does not match (a chessboard that is really ChArUco, the wrong --dict)."""
    import cv2

    gray = _to_gray(image)
    found = []
    for name in ("DICT_4X4_50", "DICT_5X5_50", "DICT_6X6_250", "DICT_7X7_50",
                 "DICT_ARUCO_ORIGINAL", "DICT_APRILTAG_36H11"):
        if board.kind == CHARUCO and name == board.dictionary:
            continue
        detector = cv2.aruco.ArucoDetector(dictionaries.get(name))
        _corners, ids, _rejected = detector.detectMarkers(gray)
        if ids is not None and len(ids) >= 2:
            found.append(name)
    return found
