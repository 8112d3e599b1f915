"""`vl calibrate` and `vl calibrate check` from the command line, good input and bad."""

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from vlcli.pad.board import dump_board
from support.calibration_views import render_set, scenario
from vlcli.camera.file import load_camera
from vlcli.cli import app

SC = scenario("charuco-seed002")
BOARD_ARGS = ["--squares", "7x5", "--square-size", "30mm", "--marker-size", "22mm"]


def vl(*args):
    return CliRunner().invoke(app, [str(a) for a in args])


@pytest.fixture(scope="module")
def images(tmp_path_factory):
    import cv2

    folder = tmp_path_factory.mktemp("views")
    for i, (image, _) in enumerate(render_set(SC.board, SC.camera, SC.specs)):
        cv2.imwrite(str(folder / f"view{i:02d}.png"), image)
    return folder


@pytest.fixture(scope="module")
def video(tmp_path_factory):
    """Eight still places, three frames each, as a handheld board would give them."""
    import cv2

    path = tmp_path_factory.mktemp("video") / "sweep.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 10, SC.camera.size,
                             False)
    for image, _ in render_set(SC.board, SC.camera, SC.specs)[:8]:
        for _ in range(3):
            writer.write(np.ascontiguousarray(image))
    writer.release()
    return path


def assert_camera(cam):
    for name in ("fx", "fy", "cx", "cy"):
        assert abs(getattr(cam, name) - getattr(SC.camera, name)) < 0.003 * getattr(SC.camera, name)


def test_calibrate_images_writes_a_ros_camera_file_with_its_record(images, tmp_path):
    out = tmp_path / "camera.yaml"
    result = vl("calibrate", images / "*.png", *BOARD_ARGS, "-o", out, "--report", tmp_path / "r")
    assert result.exit_code == 0, result.output
    cam = load_camera(out)
    assert_camera(cam)
    assert cam.ros_distortion_model == "plumb_bob"
    assert cam.metadata["board"] == SC.board.describe()
    assert cam.metadata["model"] == "pinhole" and cam.metadata["views"] == 20
    assert 0 < cam.metadata["rms_px"] < 0.2 and cam.metadata["std_fx_px"] > 0
    assert "RMS reprojection error" in result.stdout and "verdict: good" in result.stdout
    assert "fx (px)" in result.stdout and f"wrote {out}" in result.stdout
    assert sorted(p.name for p in (tmp_path / "r").iterdir()) == [
        "coverage.png", "density.png", "uncertainty.png", "undistorted.png",
        "view_errors.png"]


def test_opencv_format_and_a_board_file_from_make_pad(images, tmp_path):
    board_file = tmp_path / "board.yaml"
    board_file.write_text(dump_board(SC.board))
    out = tmp_path / "camera.yml"
    result = vl("calibrate", images, "--board", board_file, "--format", "opencv", "-o", out,
                "--model", "rational")
    assert result.exit_code == 0, result.output
    assert out.read_text().startswith("%YAML")
    cam = load_camera(out)
    assert_camera(cam)
    assert len(cam.distortion) == 8
    assert cam.metadata["board_squares"] == "7x5" and cam.metadata["model"] == "rational"


def test_json_lists_every_view_and_the_standard_deviations(images, tmp_path):
    result = vl("calibrate", images, *BOARD_ARGS, "-o", tmp_path / "c.yaml", "--json")
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    assert len(summary["views"]) == 20 and summary["rejected"] == []
    assert set(summary["std"]) == {"fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"}
    assert summary["camera"]["distortion_model"] == "plumb_bob"
    assert summary["verdict"] == "good"
    # issue 20: the projection uncertainty at the landing range's ends and at infinity
    unc = summary["projection_uncertainty_by_distance_px"]
    assert [u["at_m"] for u in unc] == [1.0, 10.0, None]
    assert summary["projection_uncertainty_px"] == max(unc, key=lambda u: u["p95"])
    for u in unc:
        assert 0 < u["center"] < u["p95"] <= u["worst_corner"] < 5, u
    xv = summary["cross_validation"]
    assert xv["views"] == [10, 10] and xv["too_lean"] is False and 0 < xv["ratio"] < 2.5
    assert summary["undetermined"] == []
    assert all(d["residual_px"] > d["limit_px"] for d in summary["dropped_corners"])
    cam = load_camera(tmp_path / "c.yaml")
    assert cam.metadata["projection_sigma_at_m"] == "1 10 inf"
    assert 0 < cam.metadata["projection_sigma_px"] < max(u["worst_corner"] for u in unc)


def test_uncertainty_at_a_chosen_distance_in_the_table(images, tmp_path):
    result = vl("calibrate", images, *BOARD_ARGS, "-o", tmp_path / "c.yaml",
                "--uncertainty-at-m", "2.5")
    assert result.exit_code == 0, result.output
    assert "projection uncertainty" in result.stdout
    assert "2.5 m" in result.stdout and "infinity" in result.stdout


def test_check_reads_the_board_from_the_camera_file(images, tmp_path):
    out = tmp_path / "camera.yaml"
    assert vl("calibrate", images, *BOARD_ARGS, "-o", out).exit_code == 0
    result = vl("calibrate", "check", out, images / "view1*.png", "--json")
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    assert len(summary["views"]) == 10
    assert summary["rms_px"] < 0.2 and summary["verdict"] == "good"
    assert summary["recorded_rms_px"] == pytest.approx(load_camera(out).metadata["rms_px"])

    table = vl("calibrate", "check", out, images / "view0*.png")
    assert table.exit_code == 0 and "RMS reprojection error" in table.stdout


def test_check_with_a_camera_file_that_gives_no_image_size(images, tmp_path):
    import cv2

    sample = tmp_path / "sample.yml"  # as OpenCV's samples write one: no image size
    fs = cv2.FileStorage(str(sample), cv2.FILE_STORAGE_WRITE)
    fs.write("camera_matrix", SC.camera.K)
    fs.write("distortion_coefficients", SC.camera.D.reshape(1, -1))
    fs.release()
    result = vl("calibrate", "check", sample, images / "view0*.png", *BOARD_ARGS, "--json")
    assert result.exit_code == 0, result.output
    assert (f"the camera file {sample} gives no image size: taking 800x450 px from "
            f"{images / 'view00.png'}") in result.stderr
    assert json.loads(result.stdout)["rms_px"] < 0.2


def test_check_of_a_preset_needs_the_board_and_the_right_image_size(images):
    result = vl("calibrate", "check", "seed-002", images)
    assert result.exit_code == 2 and "does not say which board" in result.stderr
    result = vl("calibrate", "check", "seed-002", images, *BOARD_ARGS)
    assert result.exit_code == 2
    assert "800x450 but the camera file is for 1280x720" in result.stderr


def test_live_capture_from_a_stream_keeps_still_views_headless(video, tmp_path):
    out = tmp_path / "camera.yaml"
    result = vl("calibrate", "--live", video, "--views", 6, *BOARD_ARGS, "-o", out, "--json")
    assert result.exit_code == 0, result.output
    assert "no display: views are kept automatically" in result.stderr
    assert "kept view 6/6" in result.stderr
    summary = json.loads(result.stdout)
    assert [v["source"] for v in summary["views"]] == [f"live#{3 * i + 2}" for i in range(6)]
    assert load_camera(out).metadata["views"] == 6


def test_a_video_file_as_input(video, tmp_path):
    result = vl("calibrate", video, "--video-step", 1, *BOARD_ARGS, "-o", tmp_path / "c.yaml",
                "--json")
    assert result.exit_code == 0, result.output
    sources = [v["source"] for v in json.loads(result.stdout)["views"]]
    assert sources == [f"{video}#{3 * i + 2}" for i in range(8)]


def test_help_shows_both_forms():
    result = vl("calibrate", "--help")
    assert result.exit_code == 0
    assert "vl calibrate [OPTIONS]" in result.stdout and "vl calibrate check" in result.stdout
    result = vl("calibrate", "check", "--help")
    assert result.exit_code == 0 and "CAMERA" in result.stdout


def _blank(path, size=(800, 450)):
    import cv2

    cv2.imwrite(str(path), np.full((size[1], size[0]), 128, np.uint8))
    return path


@pytest.mark.parametrize("case", ["no board", "too few", "mixed sizes", "unreadable",
                                  "wrong squares", "missing file", "no output", "no squares",
                                  "bad camera", "zero distance", "nan distance"])
def test_bad_input_is_one_error_line_exit_2_and_nothing_written(case, images, tmp_path):
    out = tmp_path / "camera.yaml"
    out.write_text("the old calibration\n")
    views = sorted(images.glob("*.png"))
    args, expected = {
        "no board": ([_blank(tmp_path / "a.png"), _blank(tmp_path / "b.png"), *BOARD_ARGS],
                     "no charuco 7x5 squares"),
        "too few": ([*views[:3], *BOARD_ARGS], "needs at least 4"),
        "mixed sizes": ([*views[:5], _blank(tmp_path / "small.png", (640, 360)), *BOARD_ARGS],
                        "small.png: the image is 640x360"),
        "unreadable": ([*views[:5], tmp_path / "notes.png", *BOARD_ARGS],
                       "notes.png: cannot read as an image"),
        "wrong squares": ([*views[:5], "--squares", "5x7", "--square-size", "30mm",
                           "--marker-size", "22mm"], "check --squares"),
        "missing file": ([tmp_path / "gone.png", *BOARD_ARGS], "gone.png: no such file"),
        "no output": ([*views[:5], *BOARD_ARGS, "-o", None], "-o: missing"),
        "no squares": ([*views[:5], "--square-size", "30mm"], "--squares"),
        "bad camera": (["--live", tmp_path / "nothing.mp4", *BOARD_ARGS], "--live "),
        "zero distance": ([*views[:5], *BOARD_ARGS, "--uncertainty-at-m", "0"],
                          "--uncertainty-at-m: 0 is not a distance"),
        "nan distance": ([*views[:5], *BOARD_ARGS, "--uncertainty-at-m", "nan"],
                         "--uncertainty-at-m: nan is not a distance"),
    }[case]
    (tmp_path / "notes.png").write_text("not a picture")
    if args[-2:] == ["-o", None]:
        result = vl("calibrate", *args[:-2])
    else:
        result = vl("calibrate", *args, "-o", out, "--report", tmp_path / "report")
    assert result.exit_code == 2, result.output
    assert result.stderr.startswith("error: ") and result.stderr.count("\n") == 1, result.stderr
    assert expected in result.stderr
    assert "Traceback" not in result.output
    assert out.read_text() == "the old calibration\n"
    assert not (tmp_path / "report").exists()


def test_piped_output_names_every_view_whole_for_paths_of_any_length(images, tmp_path,
                                                                     monkeypatch):
    import shutil

    deep = tmp_path.joinpath(*[f"session-{i}-of-a-long-calibration-day" for i in range(5)])
    deep.mkdir(parents=True)
    views = []
    for i, src in enumerate(sorted(images.glob("*.png"))[:12]):
        name = deep / (f"[left]view{i:02d}.png" if i == 3 else f"camera-a-view-{i:02d}.png")
        shutil.copy(src, name)
        views.append(name)
    result = vl("calibrate", *views, *BOARD_ARGS, "-o", tmp_path / "c.yaml", "--keep-outliers")
    assert result.exit_code == 0, result.output
    lines = result.stdout.splitlines()
    for view in views:
        assert sum(str(view) in line for line in lines) == 1, (view, result.stdout)
    assert "…" not in result.stdout
    monkeypatch.chdir(tmp_path)
    result = vl("calibrate", *views, *BOARD_ARGS, "-o", tmp_path / "c.yaml", "--keep-outliers")
    shown = [line.split()[1] for line in result.stdout.splitlines() if "view" in line
             and "used" in line]
    assert shown == [str(v.relative_to(tmp_path)) for v in views]
    assert "wrote c.yaml (ROS camera_info YAML)" in result.stdout


def test_calibrate_with_a_dictionary_file(tmp_path, monkeypatch):
    import cv2

    from tests.support.media import write_dictionary
    from vlcli.pad.board import make_board

    write_dictionary(tmp_path / "ours.yml", markers=17, bits=5, seed=11)
    monkeypatch.chdir(tmp_path)
    board = make_board("charuco", "7x5", "30mm", "22mm", "ours.yml")
    for i, (image, _) in enumerate(render_set(board, SC.camera, SC.specs[:8])):
        cv2.imwrite(str(tmp_path / f"v{i}.png"), image)
    result = vl("calibrate", *sorted(tmp_path.glob("v*.png")), *BOARD_ARGS,
                "--dict", "ours.yml", "-o", "c.yaml", "--json")
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["rms_px"] < 0.2
    assert load_camera(tmp_path / "c.yaml").metadata["board_dictionary"] == str(tmp_path / "ours.yml")
    wrong = vl("calibrate", *sorted(tmp_path.glob("v*.png")), *BOARD_ARGS, "-o", "d.yaml")
    assert wrong.exit_code == 2  # the default 6x6_250 finds none of these markers


def test_opencvs_own_sample_camera_file_checks_its_own_photos(realdata, tmp_path):
    folder = realdata / "opencv_charuco_calib"
    text = (folder / "tutorial_camera_charuco.yml").read_text()
    sample = tmp_path / "tutorial_camera_charuco.yml"  # as older samples carry it: no size
    sample.write_text("".join(line for line in text.splitlines(keepends=True)
                              if not line.startswith(("image_width", "image_height"))))
    result = vl("calibrate", "check", sample, folder, "--squares", "5x7", "--square-size", "40mm",
                "--marker-size", "20mm", "--json")
    assert result.exit_code == 0, result.output
    assert "gives no image size: taking 640x480 px from" in result.stderr
    assert json.loads(result.stdout)["rms_px"] < 0.25


def test_check_refuses_a_camera_file_with_a_plain_list(images, tmp_path):
    bad = tmp_path / "cv.yaml"
    bad.write_text("%YAML:1.0\n---\nimage_width: 640\nimage_height: 360\n"
                   "camera_matrix: [500., 0., 320., 0., 500., 180., 0., 0., 1.]\n")
    result = vl("calibrate", "check", bad, images, *BOARD_ARGS)
    assert result.exit_code == 2 and "Traceback" not in result.output, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1, result.output
    assert lines[0].startswith(f"error: {bad}: camera_matrix: a plain list: write it as an "
                               "!!opencv-matrix")


@pytest.mark.parametrize("case", ["report under a file", "report file is a folder",
                                  "camera folder missing"])
def test_nothing_is_written_until_everything_can_be(case, images, tmp_path):
    out, report = tmp_path / "camera.yaml", tmp_path / "report"
    out.write_text("the old calibration\n")
    (tmp_path / "afile").write_text("")
    if case == "report under a file":
        report = tmp_path / "afile" / "report"
    elif case == "report file is a folder":
        (report / "view_errors.png").mkdir(parents=True)
    else:
        out = tmp_path / "gone" / "camera.yaml"
    result = vl("calibrate", *sorted(images.glob("*.png"))[:6], *BOARD_ARGS, "-o", out,
                "--report", report)
    assert result.exit_code == 2, result.output
    assert result.stderr.startswith("error: ") and result.stderr.count("\n") == 1, result.stderr
    assert "Traceback" not in result.output
    if case == "camera folder missing":
        assert not out.parent.exists() and not report.exists()  # no report made for nothing
    else:
        assert (tmp_path / "camera.yaml").read_text() == "the old calibration\n"
    left = sorted(p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*"))
    expected = {"report under a file": ["afile", "camera.yaml"],
                "report file is a folder": ["afile", "camera.yaml", "report",
                                            "report/view_errors.png"],
                "camera folder missing": ["afile", "camera.yaml"]}[case]
    assert left == expected  # no temporary file anywhere


def test_calibrate_with_a_nan_board_file_is_one_line(tmp_path):
    import cv2

    board = tmp_path / "board.yaml"
    board.write_text("board: charuco\nsquares: [7, 5]\nsquare_size_mm: .nan\n"
                     "marker_size_mm: 22\n")
    image = tmp_path / "view.png"
    cv2.imwrite(str(image), np.full((480, 640), 255, np.uint8))
    out = tmp_path / "camera.yaml"
    result = CliRunner().invoke(app, ["calibrate", str(image), "--board", str(board),
                                      "-o", str(out)])
    assert result.exit_code == 2, result.output
    assert result.output == f"error: {board}: square_size_mm: nan must be a number > 0 and " \
                            "at most 1000\n"
    assert not out.exists()


def test_mrcal_files_out_and_a_corners_file_back_in(images, tmp_path):
    """--export-corners and --cameramodel beside the camera file; --corners calibrates from
    the corners file to the same camera."""
    out = tmp_path / "camera.yaml"
    result = vl("calibrate", images, *BOARD_ARGS, "-o", out, "--export-corners",
                tmp_path / "corners.vnl", "--cameramodel", tmp_path / "camera.cameramodel")
    assert result.exit_code == 0, result.output
    assert "mrcal-calibrate-cameras --corners-cache corners.vnl --lensmodel LENSMODEL_OPENCV5" \
        in result.stdout and "--object-width-n 6 --object-height-n 4" in result.stdout
    model = (tmp_path / "camera.cameramodel").read_text()
    assert "'lensmodel': 'LENSMODEL_OPENCV5'" in model and "'imagersize': [ 800, 450 ]" in model
    again = tmp_path / "again.yaml"
    result = vl("calibrate", "--corners", tmp_path / "corners.vnl", "--image-size", "800x450",
                *BOARD_ARGS, "-o", again, "--json")
    assert result.exit_code == 0, result.output
    a, b = load_camera(out), load_camera(again)
    for name in ("fx", "fy", "cx", "cy"):
        assert getattr(b, name) == pytest.approx(getattr(a, name), abs=1e-4)  # 1e-6 px rows


@pytest.mark.parametrize("args, expected", [
    (["--image-size", "800x450"], "--corners: cannot read: no such file"),
    ([], "--image-size: --corners needs --image-size WxH"),
    (["--image-size", "big"], "'big' is not an image size"),
    (["--image-size", "400x300"], "has corners outside a 400x300 image"),
])
def test_bad_corners_input_is_one_error_line(args, expected, images, tmp_path):
    corners = tmp_path / "corners.vnl"
    assert vl("calibrate", images, *BOARD_ARGS, "-o", tmp_path / "c.yaml", "--export-corners",
              corners).exit_code == 0
    if "no such file" in expected:
        corners = tmp_path / "missing.vnl"
    result = vl("calibrate", "--corners", corners, *args, *BOARD_ARGS, "-o", tmp_path / "d.yaml")
    assert result.exit_code == 2, result.output
    assert result.stderr.startswith("error: ") and result.stderr.count("\n") == 1, result.stderr
    assert expected.split(": ", 1)[-1] in result.stderr
    assert not (tmp_path / "d.yaml").exists()


def test_board_warp_is_solved_and_reported_in_mm(images, tmp_path):
    out = tmp_path / "c.yaml"
    result = vl("calibrate", images, *BOARD_ARGS, "-o", out, "--board-warp", "--json")
    assert result.exit_code == 0, result.output
    warp = json.loads(result.stdout)["board_warp_mm"]
    assert abs(warp["centre"]) < 0.2 and warp["std_x"] > 0  # the renders' board is flat
    assert load_camera(out).metadata["board_warp_mm"] == pytest.approx(warp["centre"], abs=1e-3)
    text = vl("calibrate", images, *BOARD_ARGS, "-o", out, "--board-warp")
    assert "board warp: " in text.stdout and "mm at the centre" in text.stdout
