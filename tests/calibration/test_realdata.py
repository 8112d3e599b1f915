"""OpenCV's own four ChArUco photos (../shared/realdata/opencv_charuco_calib/)."""



from vlcli.pad.board import make_board
from vlcli.calibration.inputs import Frames, expand
from vlcli.calibration.run import calibrate_detected, detect_frames

BOARD = make_board("charuco", "5x7", "40mm", "20mm", "6x6_250")


def test_every_corner_and_marker_is_found_and_the_fit_is_tight(realdata):
    folder = realdata / "opencv_charuco_calib"
    # Four views do not pin down the focal length (PROVENANCE.md): check detection and RMS.
    detected = detect_frames(Frames(expand([str(folder / "img_0*.jpg")])), BOARD)
    assert [(v.count, v.markers) for v in detected.views] == [(24, 17)] * 4
    outcome = calibrate_detected(detected, BOARD, "pinhole")
    assert outcome.calibration.rejected == []
    assert outcome.calibration.solution.rms_px < 0.25
    assert outcome.quality.verdict != "good"  # four views are too few, and it says so
    assert any("only 4 views" in line for line in outcome.quality.advice)
