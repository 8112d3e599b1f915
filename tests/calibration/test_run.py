"""The whole job: board options, frames in, a camera with its record out, or a clear error."""

import numpy as np
import pytest

from vlcli.pad.board import dump_board, make_board
from vlcli.calibration.run import (
    board_from_metadata,
    calibrate_detected,
    detect_frames,
    resolve_board,
)
from support.calibration_views import ViewSpec, render_set, render_view, scenario
from vlcli.errors import InputError

SC = scenario("charuco-seed002")


def frames(n=None):
    renders = render_set(SC.board, SC.camera, SC.specs)[:n]
    return [(f"view{i}.png", image, None) for i, (image, _) in enumerate(renders)]


def test_board_words_and_board_files_give_the_same_board(tmp_path):
    path = tmp_path / "board.yaml"
    path.write_text(dump_board(SC.board))
    assert resolve_board("charuco", "7x5", "30mm", "22mm", "6x6_250") == SC.board
    assert resolve_board(str(path)) == SC.board
    assert resolve_board("chessboard", "9x6", "25mm") == make_board("chessboard", "9x6", "25mm")


@pytest.mark.parametrize("args, field", [
    (("charuco", None, "30mm", "22mm"), "--squares"),
    (("chessboard", "9x6", None), "--square-size"),
    (("charuco", "7x5", "30mm", None), "--marker-size"),
])
def test_a_board_missing_a_size_says_which(args, field):
    with pytest.raises(InputError) as info:
        resolve_board(*args)
    assert info.value.field == field


def test_sizes_given_with_a_board_file_are_refused(tmp_path):
    path = tmp_path / "board.yaml"
    path.write_text(dump_board(SC.board))
    with pytest.raises(InputError, match="the board file defines the board") as info:
        resolve_board(str(path), squares="7x5")
    assert info.value.field == "--squares"


def test_frames_to_a_camera_file_record():
    detected = detect_frames(frames(), SC.board)
    assert detected.frames_read == len(SC.specs) and detected.image_size == (800, 450)
    outcome = calibrate_detected(detected, SC.board, "pinhole", name="bench-cam")
    cam = outcome.camera
    assert cam.name == "bench-cam"
    assert abs(cam.fx - SC.camera.fx) < 0.003 * SC.camera.fx
    m = cam.metadata
    assert m["board"] == SC.board.describe() and m["board_squares"] == "7x5"
    assert m["model"] == "pinhole" and m["views"] == len(SC.specs) and m["images"] == len(SC.specs)
    assert m["rms_px"] == pytest.approx(outcome.calibration.solution.rms_px, abs=1e-5)
    assert m["std_fx_px"] == pytest.approx(outcome.calibration.solution.std["fx"], rel=1e-5)
    assert board_from_metadata(cam, "cam.yaml") == SC.board


def test_images_of_two_sizes_are_refused_naming_the_odd_one():
    small = np.full((240, 320), 128, np.uint8)
    with pytest.raises(InputError, match="320x240 but view0.png is 800x450") as info:
        detect_frames(frames(2) + [("small.png", small, None)], SC.board)
    assert info.value.source == "small.png"


def test_too_few_usable_views_says_how_many_are_needed():
    blank = np.full((450, 800), 128, np.uint8)
    detected = detect_frames(frames(3) + [("blank.png", blank, None)], SC.board)
    with pytest.raises(InputError, match=r"only 3 usable views of 4 \(1 with no board\); a "
                                         r"pinhole calibration needs at least 4"):
        calibrate_detected(detected, SC.board, "pinhole")


def test_no_board_anywhere_says_so():
    blank = np.full((450, 800), 128, np.uint8)
    detected = detect_frames([("a.png", blank, None), ("b.png", blank, None)], SC.board)
    with pytest.raises(InputError, match="no charuco 7x5 squares .* found in any of the 2 images"):
        calibrate_detected(detected, SC.board, "pinhole")


@pytest.mark.parametrize("seen, told, hint", [
    (make_board("charuco", "7x5", "30mm", "22mm"), make_board("charuco", "5x7", "30mm", "22mm"),
     "check --squares"),
    (make_board("charuco", "9x7", "30mm", "22mm"), make_board("charuco", "7x5", "30mm", "22mm"),
     "ids up to 30"),
    (make_board("charuco", "7x5", "30mm", "22mm", "4x4_50"),
     make_board("charuco", "7x5", "30mm", "22mm"), "4X4_50 markers"),
    # (a ChArUco print is also a chessboard of its own size, which works: told another size)
    (make_board("charuco", "7x5", "30mm", "22mm"), make_board("chessboard", "9x6", "30mm"),
     "--board charuco"),
    (make_board("chessboard", "9x6", "25mm"), make_board("chessboard", "8x6", "25mm"),
     "inner corners"),
])
def test_a_board_definition_that_does_not_match_the_pictures_is_explained(seen, told, hint):
    image, _ = render_view(seen, SC.camera, ViewSpec(0.5, 0.5, 0.35, 10, 5), oversample=1)
    detected = detect_frames([("board.png", image, None)], told)
    with pytest.raises(InputError) as info:
        calibrate_detected(detected, told, "pinhole")
    assert "found in any of the 1 images" in str(info.value) and hint in str(info.value)
    assert info.value.field == "--board"


def test_video_frames_are_kept_only_when_still_and_somewhere_new():
    images = [image for image, _ in render_set(SC.board, SC.camera, SC.specs)[:3]]
    video = [(f"clip.avi#{i}", image, "clip.avi") for i, image in
             enumerate([images[0]] * 4 + [images[1]] * 4 + [images[0]] * 3 + [images[2]] * 3)]
    detected = detect_frames(video, SC.board)
    assert [v.source for v in detected.views] == ["clip.avi#2", "clip.avi#6", "clip.avi#13"]
    assert detected.frames_read == 14 and detected.video_frames_skipped == 11


def test_a_video_whose_board_never_holds_still_says_so():
    images = [image for image, _ in render_set(SC.board, SC.camera, SC.specs)[:6]]
    video = [(f"clip.avi#{i}", image, "clip.avi") for i, image in enumerate(images)]
    detected = detect_frames(video, SC.board)
    assert detected.views == [] and detected.video_frames_skipped_with_board == 6
    with pytest.raises(InputError, match="found in 6 of the 6 frames but never held still"):
        calibrate_detected(detected, SC.board, "pinhole")


def test_check_takes_the_board_from_the_options_or_else_the_camera_file():
    from dataclasses import replace

    from vlcli.calibration.run import check_board

    recorded = replace(SC.camera, metadata={"board_kind": "chessboard", "board_squares": "9x6",
                                            "board_square_mm": 25.0})
    assert check_board(recorded, "cam.yaml") == make_board("chessboard", "9x6", "25mm")
    assert check_board(recorded, "cam.yaml", None, "7x5", "30mm", "22mm") == SC.board
    with pytest.raises(InputError) as info:  # a dictionary alone is not ignored
        check_board(recorded, "cam.yaml", dictionary="4x4_50")
    assert info.value.field == "--squares"
