"""Board corners found in rendered views, against the exact corners of the render."""

import numpy as np

from vlcli.pad.board import make_board
from support.calibration_views import ViewSpec, render_set, render_view, scenario
from vlcli.calibration.views import detect_view, markers_of_any_dictionary


def test_charuco_corners_are_where_the_render_put_them():
    sc = scenario("charuco-seed002")
    errors = []
    for image, truth in render_set(sc.board, sc.camera, sc.specs)[:8]:
        view = detect_view(image, sc.board)
        assert view.count >= 6 and view.markers >= 4
        assert len(set(view.ids.tolist())) == view.count
        assert np.allclose(view.points_board_m, sc.board.corners_board_m()[view.ids])
        errors.append(np.linalg.norm(view.corners_px - truth[view.ids], axis=1))
    errors = np.concatenate(errors)
    assert errors.mean() < 0.12 and errors.max() < 0.6


def test_chessboard_corners_in_one_of_the_two_orders_opencv_gives():
    sc = scenario("chessboard-wide")
    for image, truth in render_set(sc.board, sc.camera, sc.specs)[:4]:
        view = detect_view(image, sc.board)
        assert view.count == 40 and view.markers == 0
        forward = np.linalg.norm(view.corners_px - truth, axis=1)
        backward = np.linalg.norm(view.corners_px[::-1] - truth, axis=1)
        error = forward if forward.mean() < backward.mean() else backward
        assert error.mean() < 0.1 and error.max() < 0.4


def test_a_charuco_board_half_out_of_the_picture_gives_the_corners_in_it():
    sc = scenario("charuco-seed002")
    spec = ViewSpec(0.97, 0.5, 0.3, 10, -20, 5)
    image, truth = render_view(sc.board, sc.camera, spec, oversample=2)
    inside = (truth[:, 0] > 3) & (truth[:, 0] < sc.camera.width_px - 4)
    view = detect_view(image, sc.board)
    assert 6 <= view.count < len(truth)
    assert set(view.ids.tolist()) <= set(np.flatnonzero(inside).tolist())
    assert np.linalg.norm(view.corners_px - truth[view.ids], axis=1).max() < 0.5


def test_a_blank_picture_has_no_board():
    sc = scenario("charuco-seed002")
    view = detect_view(np.full((120, 160), 128, np.uint8), sc.board, "blank.png")
    assert view.count == 0 and view.markers == 0 and view.source == "blank.png"
    assert view.image_size == (160, 120)


def test_markers_of_another_dictionary_are_named():
    sc = scenario("charuco-seed002")
    other = make_board("charuco", "7x5", "30mm", "22mm", "4x4_50")
    image, _ = render_view(other, sc.camera, ViewSpec(0.5, 0.5, 0.3), oversample=1)
    assert detect_view(image, sc.board).count == 0
    assert markers_of_any_dictionary(image, sc.board)[0] == "DICT_4X4_50"
