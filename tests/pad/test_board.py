"""Calibration boards: counted in squares, printed as OpenCV expects them."""

import cv2
import numpy as np
import pytest

from vlcli.pad.board import (board_from_dict, board_shapes, dump_board, load_board_file, make_board,
                         parse_length_mm, parse_squares)
from vlcli.errors import InputError
from vlcli.pad.drawing import rasterize

PX_PER_M = 8000


def raster(board, margin_m=0.01):
    w, h = board.size_m
    image = rasterize(None, PX_PER_M, bounds_m=(-w / 2 - margin_m, -h / 2 - margin_m,
                                                 w / 2 + margin_m, h / 2 + margin_m),
                      shapes=board_shapes(board))
    return image, margin_m


def to_px(points_board_m, margin_m):
    return (points_board_m[:, :2] + margin_m) * PX_PER_M - 0.5


def test_chessboard_is_counted_in_squares_and_found_by_opencv():
    board = make_board("chessboard", "10x7", "25mm")
    assert board.inner_corners == (9, 6)
    assert "10x7 squares (9x6 inner corners)" in board.describe()
    image, margin = raster(board)
    found, corners = cv2.findChessboardCorners(image, board.inner_corners)
    assert found
    criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 50, 1e-4)
    corners = cv2.cornerSubPix(image, corners, (11, 11), (-1, -1), criteria)
    assert np.abs(corners.reshape(-1, 2) - to_px(board.corners_board_m(), margin)).max() < 0.05


def test_charuco_matches_opencvs_own_board():
    board = make_board("charuco", "7x5", "30mm", "22mm", "6x6_250")
    image, margin = raster(board)
    detector = cv2.aruco.CharucoDetector(board.to_cv2())
    corners, ids, marker_corners, marker_ids = detector.detectBoard(image)
    assert len(ids) == 6 * 4 and len(marker_ids) == (7 * 5) // 2
    expected = to_px(board.corners_board_m()[ids.ravel()], margin)
    assert np.abs(corners.reshape(-1, 2) - expected).max() < 0.05


@pytest.mark.parametrize("text, mm", [("30mm", 30), ("3cm", 30), ("0.03m", 30), ("30", 30),
                                      ("1in", 25.4), (" 22.5 mm ", 22.5)])
def test_lengths(text, mm):
    assert parse_length_mm(text) == pytest.approx(mm)


@pytest.mark.parametrize("text", ["thirty", "-3mm", "0mm", "3 furlongs"])
def test_bad_lengths(text):
    with pytest.raises(InputError):
        parse_length_mm(text, "--square-size")


def test_squares():
    assert parse_squares("7x5") == (7, 5)
    with pytest.raises(InputError, match="like 7x5"):
        parse_squares("7by5")
    with pytest.raises(InputError, match="at least 3x3"):
        parse_squares("2x5")
    assert parse_squares("50x50") == (50, 50)
    with pytest.raises(InputError, match="'500x500': at most 50 squares a side"):
        parse_squares("500x500")


def test_charuco_needs_marker_smaller_than_square_and_enough_ids():
    with pytest.raises(InputError, match="--marker-size"):
        make_board("charuco", "7x5", "30mm", None)
    with pytest.raises(InputError, match="must be smaller than the square"):
        make_board("charuco", "7x5", "30mm", "30mm")
    with pytest.raises(InputError, match="DICT_4X4_50 has 50 ids; a 12x12 board needs 72"):
        make_board("charuco", "12x12", "30mm", "20mm", "4x4_50")
    with pytest.raises(InputError, match="unknown board 'circles'"):
        make_board("circles", "7x5", "30mm")


def test_boards_too_small_to_print():
    with pytest.raises(InputError, match="--square-size: '0.1mm' is too small"):
        make_board("chessboard", "10x7", "0.1mm")
    with pytest.raises(InputError, match="--marker-size: 6 mm is too small to print"):
        make_board("charuco", "7x5", "8mm", "6mm", "6x6_250")


def test_board_file_round_trip(tmp_path):
    for board in (make_board("charuco", "7x5", "30mm", "22mm", "5x5_100"),
                  make_board("chessboard", "10x7", "25mm")):
        path = tmp_path / "board.yaml"
        path.write_text(dump_board(board))
        assert load_board_file(path) == board


def test_bad_board_file(tmp_path):
    with pytest.raises(InputError, match="squares: .* must be"):
        board_from_dict({"board": "chessboard", "squares": [2, 9], "square_size_mm": 20}, "b.yaml")
    with pytest.raises(InputError, match=r"squares: \[500, 500\] must be \[across, down\], each "
                                         "from 3 to 50"):
        board_from_dict({"board": "chessboard", "squares": [500, 500], "square_size_mm": 20},
                        "b.yaml")
    with pytest.raises(InputError, match="b.yaml: marker_size_mm"):
        board_from_dict({"board": "charuco", "squares": [5, 5], "square_size_mm": 20}, "b.yaml")


@pytest.mark.parametrize("field, value", [
    ("square_size_mm", ".nan"), ("square_size_mm", ".inf"), ("square_size_mm", "1e12"),
    ("square_size_mm", "-30"), ("marker_size_mm", ".nan"), ("marker_size_mm", "-.inf"),
    ("marker_size_mm", "2e4"),
])
def test_board_file_lengths_must_be_finite_and_sane(tmp_path, field, value):
    fields = {"square_size_mm": "30", "marker_size_mm": "22", field: value}
    path = tmp_path / "board.yaml"
    path.write_text("board: charuco\nsquares: [7, 5]\n"
                    + "".join(f"{k}: {v}\n" for k, v in fields.items()))
    with pytest.raises(InputError) as exc:
        load_board_file(path)
    assert str(exc.value).startswith(f"{path}: {field}: ")
    assert "must be a number > 0 and at most 1000" in str(exc.value)


def test_a_square_over_a_metre_is_refused():
    with pytest.raises(InputError, match="--square-size: '2m' is larger than a board square"):
        make_board("chessboard", "7x5", "2m")
