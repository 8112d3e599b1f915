"""``vl locate`` from the command line: JSON lines, the table, --annotate, --points, exit codes."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from vlcli.camera.file import load_camera, save_camera
from vlcli.cli import app
from vlcli.geometry import look_down_pose
from vlcli.pad.resolve import resolve_pad
from vlcli.synth.render import render
from vlcli.synth.target import PlanarTarget

CAMERA = load_camera("seed-002").scaled(640, 360)
POSES = {"near.png": look_down_pose(0.1, -0.05, 1.2, 20, 12, -8),
         "far.png": look_down_pose(-0.1, 0.2, 2.2, -70, -6, 10)}

# Seed 000, Table 1: reference points on the ground (m) and in the image (px).
TABLE_1 = """name,x_m,y_m,u_px,v_px
A,0,0.90,51.50,90.50
P1,0,1.80,60.25,47.65
P2,1.2,1.80,164.50,58.15
P3,2.4,1.80,260.75,70.50
N1,0,0,37.25,138.25
N2,1.20,0,160.75,152.25
N3,2.40,0,290.50,165.25
B,,,150.0,100.0
"""


def runner() -> CliRunner:
    try:
        return CliRunner(mix_stderr=False)
    except TypeError:  # click >= 8.2 always keeps them apart
        return CliRunner()


@pytest.fixture(scope="module")
def frames(tmp_path_factory) -> Path:
    """Two renders of aruco-8, a blank image, a corrupt file and a camera file."""
    import cv2

    d = tmp_path_factory.mktemp("frames")
    pad = resolve_pad("aruco-8")
    for name, pose in POSES.items():
        image = render(PlanarTarget.from_pad(pad), CAMERA, pose, oversample=3)
        noisy = image + np.random.default_rng(len(name)).normal(0, 2.0, image.shape)
        cv2.imwrite(str(d / name), np.clip(np.round(noisy), 0, 255).astype(np.uint8))
    cv2.imwrite(str(d / "blank.png"), np.full((360, 640), 200, np.uint8))
    cv2.imwrite(str(d / "big.png"), np.full((720, 1280), 200, np.uint8))
    (d / "corrupt.png").write_bytes(b"\x89PNG\r\n\x1a\n truncated")
    save_camera(CAMERA, d / "camera.yaml")
    return d


def _json_lines(out: str) -> list[dict]:
    return [json.loads(line) for line in out.splitlines() if line.strip()]


def test_json_lines_hold_the_fields(frames):
    result = runner().invoke(app, ["locate", str(frames / "near.png"), str(frames / "far.png"),
                                   "--camera", str(frames / "camera.yaml"), "--json"])
    assert result.exit_code == 0, result.stderr
    objs = _json_lines(result.stdout)
    assert [Path(o["image"]).name for o in objs] == ["near.png", "far.png"]
    for o in objs:
        pose = POSES[Path(o["image"]).name]
        assert o["found"] is True and o["estimator"] == "joint" and o["calibrated"] is True
        assert o["position_m"] == pytest.approx(list(pose.t_pad_cam_m), abs=0.01)
        assert len(o["rpy_deg"]) == 3 and len(o["marker_ids"]) >= 3
        assert 0 <= o["reprojection_px"] < 0.5


def test_table_output(frames):
    result = runner().invoke(app, ["locate", str(frames / "near.png"), "--camera",
                                   str(frames / "camera.yaml")])
    assert result.exit_code == 0, result.stderr
    out = result.stdout
    assert "near.png" in out and "joint" in out and "yaw deg" in out
    assert "1.200" in out and "20.0" in out  # z m and yaw deg of POSES["near.png"]


def test_globs_and_the_uncalibrated_path(frames):
    result = runner().invoke(app, ["locate", str(frames / "*ar.png"), "--json"])
    assert "uncalibrated" in result.stderr
    objs = {Path(o["image"]).name: o for o in _json_lines(result.stdout)}
    assert sorted(objs) == ["far.png", "near.png"]
    assert all(o["estimator"] == "planar" and o["calibrated"] is False for o in objs.values())
    # tilted 12-14 deg, the views show too little perspective for their focal length (given
    # where the principal point may be): refused with the reason, exit status 1
    for o in objs.values():
        assert not o["found"] and "focal length is not observable" in o["reason"]
        assert "--focal-px" in o["reason"]
    assert result.exit_code == 1
    # with the focal length given both are located, near the truth
    f = CAMERA.fx
    result = runner().invoke(app, ["locate", str(frames / "*ar.png"), "--json", "--focal-px",
                                   str(f)])
    assert result.exit_code == 0, result.stderr
    for o in _json_lines(result.stdout):
        truth = POSES[Path(o["image"]).name].t_pad_cam_m
        assert any(f"focal length given, f = {f:.1f} px" in n for n in o["notes"])
        # seed 002's principal point is off the centre the uncalibrated path assumes
        assert abs(o["position_m"][2] - truth[2]) < 0.05 * truth[2]


def test_exit_1_lists_images_without_a_pad(frames):
    result = runner().invoke(app, ["locate", str(frames / "near.png"), str(frames / "blank.png"),
                                   "--camera", str(frames / "camera.yaml")])
    assert result.exit_code == 1
    assert "no pad found in 1 of 2 image(s)" in result.stderr and "blank.png" in result.stderr


def test_bad_items_reported_the_others_still_run(frames):
    result = runner().invoke(app, ["locate", str(frames / "corrupt.png"), str(frames / "big.png"),
                                   str(frames / "near.png"), str(frames / "missing.png"),
                                   "--camera", str(frames / "camera.yaml"), "--json"])
    assert result.exit_code == 2
    errors = [line for line in result.stderr.splitlines() if line.startswith("error: ")]
    assert len(errors) == 3
    assert "corrupt.png: cannot read as an image" in errors[0]
    assert "big.png: image is 1280x720 px but the camera file" in errors[1]
    assert "missing.png: no such file" in errors[2]
    assert "Traceback" not in result.stderr + result.stdout
    objs = {Path(o["image"]).name: o for o in _json_lines(result.stdout)}
    assert objs["near.png"]["found"] is True
    assert objs["corrupt.png"]["found"] is False and "error" in objs["corrupt.png"]


def test_annotate_writes_images(frames, tmp_path):
    import cv2

    out = tmp_path / "annotated"
    result = runner().invoke(app, ["locate", str(frames / "near.png"), str(frames / "blank.png"),
                                   "--camera", str(frames / "camera.yaml"),
                                   "--annotate", str(out)])
    assert result.exit_code == 1
    assert sorted(p.name for p in out.iterdir()) == ["blank.png", "near.png"]
    original = cv2.imread(str(frames / "near.png"))
    drawn = cv2.imread(str(out / "near.png"))
    assert drawn.shape == original.shape
    changed = np.any(drawn != original, axis=2)
    assert 0.005 < changed.mean() < 0.5  # outlines, axes and text, not a repaint
    # marker outlines are drawn in green where the markers' edges are
    green = (drawn[..., 1] > 200) & (drawn[..., 0] < 80) & (drawn[..., 2] < 80)
    assert green.sum() > 200


def test_annotate_into_a_file_is_refused(frames, tmp_path):
    target = tmp_path / "file.txt"
    target.write_text("x")
    result = runner().invoke(app, ["locate", str(frames / "near.png"), "--annotate", str(target)])
    assert result.exit_code == 2 and "not a directory" in result.stderr


def test_points_on_seed_000_table_1(tmp_path):
    csv = tmp_path / "table1.csv"
    csv.write_text(TABLE_1)
    result = runner().invoke(app, ["locate", "--points", str(csv), "--json"])
    assert result.exit_code == 0, result.stderr
    obj = json.loads(result.stdout)
    assert obj["rms_px"] == pytest.approx(1.9, abs=0.05)  # the fit seed 000's figures allow
    assert [r["name"] for r in obj["residuals"]] == ["A", "P1", "P2", "P3", "N1", "N2", "N3"]
    assert all(0 < r["residual_px"] < 4 and 0 < r["residual_m"] < 0.06 for r in obj["residuals"])
    H = np.array(obj["homography"])
    assert H.shape == (3, 3)
    # the homography maps each reference's image point near its ground point
    for r in obj["residuals"]:
        p = H @ [r["u_px"], r["v_px"], 1.0]
        assert np.hypot(p[0] / p[2] - r["x_m"], p[1] / p[2] - r["y_m"]) == \
            pytest.approx(r["residual_m"], abs=1e-5)
    (b,) = obj["points"]
    assert b["name"] == "B" and 0.9 < b["x_m"] < 1.3 and 0.7 < b["y_m"] < 1.1


def test_points_table_output(tmp_path):
    csv = tmp_path / "table1.csv"
    csv.write_text(TABLE_1)
    result = runner().invoke(app, ["locate", "--points", str(csv)])
    assert result.exit_code == 0, result.stderr
    assert "Homography" in result.stdout and "1.887 px" in result.stdout
    assert "P3" in result.stdout and "B" in result.stdout


def test_points_csv_with_trailing_commas(tmp_path):
    """Spreadsheets often end every line with a comma: an unnamed, empty column is ignored."""
    csv = tmp_path / "table1.csv"
    csv.write_text("".join(line + ",\n" for line in TABLE_1.splitlines()))
    result = runner().invoke(app, ["locate", "--points", str(csv), "--json"])
    assert result.exit_code == 0, result.stderr
    assert json.loads(result.stdout)["rms_px"] == pytest.approx(1.887, abs=5e-4)


@pytest.mark.parametrize("text, message", [
    ("x_m,y_m,u_px,v_px\n0,0,1,1\n1,0,5,1\n0,1,1,5\n", "3 reference point(s)"),
    ("x_m,y_m,u_px,v_px\n0,0,1,1\n1,0,2,1\n2,0,3,1\n3,0,4,1\n", "collinear"),
    ("x_m,y_m,u_px\n0,0,1\n", "missing column(s) v_px"),
    ("x_m,y_m,u_px,v_px\n0,0,1,1\n1,zero,5,1\n", "line 3, y_m: 'zero' is not a number"),
    ("x_m,y_m,u_px,v_px\n0,,1,1\n", "line 2: y_m empty"),
    ("x_m,y_m,u_px,v_px,x_m\n0,0,1,1,2\n", "repeated column(s) x_m"),
])
def test_bad_points_csv(tmp_path, text, message):
    csv = tmp_path / "p.csv"
    csv.write_text(text)
    result = runner().invoke(app, ["locate", "--points", str(csv)])
    assert result.exit_code == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {csv}") and message in lines[0]


def test_usage_errors(frames, tmp_path):
    r = runner()
    cases = [
        ([], "no images given"),
        ([str(frames / "near.png"), "--detector", "nope"], "unknown detector 'nope'"),
        ([str(frames / "near.png"), "--pad", "nested-squares"], "no ArUco/AprilTag markers"),
        ([str(frames / "near.png"), "--estimator", "joint"], "needs a camera file"),
        ([str(frames / "near.png"), "--points", str(tmp_path / "p.csv")], "not both"),
        ([str(frames / "near.png"), "--camera", "no-such-camera"], "no-such-camera"),
    ]
    for args, message in cases:
        result = r.invoke(app, ["locate", *args])
        assert result.exit_code == 2, args
        assert message in result.stderr and "Traceback" not in result.stderr, args


def test_squares_pad_from_the_command_line(tmp_path):
    import cv2

    pad = resolve_pad("nested-squares")
    pose = look_down_pose(0.05, 0.02, 1.8, 123, 6, -4)
    image = render(PlanarTarget.from_pad(pad), CAMERA, pose, oversample=3)
    cv2.imwrite(str(tmp_path / "sq.png"), np.clip(np.round(image), 0, 255).astype(np.uint8))
    save_camera(CAMERA, tmp_path / "camera.yaml")
    result = runner().invoke(app, ["locate", str(tmp_path / "sq.png"), "--pad", "nested-squares",
                                   "--detector", "squares", "--camera",
                                   str(tmp_path / "camera.yaml"), "--json"])
    assert result.exit_code == 0, result.stderr
    (obj,) = _json_lines(result.stdout)
    assert obj["position_m"] == pytest.approx(list(pose.t_pad_cam_m), abs=0.01)
    assert obj["rpy_deg"][2] == pytest.approx(123.0, abs=0.5)


def test_video_frames_located_and_annotated(frames, tmp_path):
    import cv2

    video = tmp_path / "flight.mkv"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"FFV1"), 5, (640, 360))
    assert writer.isOpened()
    for name in ("near.png", "blank.png", "far.png"):
        writer.write(cv2.imread(str(frames / name)))
    writer.release()
    out = tmp_path / "annotated"
    result = runner().invoke(app, ["locate", str(video), "--camera", str(frames / "camera.yaml"),
                                   "--json", "--annotate", str(out)])
    assert result.exit_code == 1  # the blank frame has no pad
    objs = _json_lines(result.stdout)
    assert [o["image"] for o in objs] == [f"{video}#{i}" for i in range(3)]
    assert [o["found"] for o in objs] == [True, False, True]
    assert [o["t_s"] for o in objs] == pytest.approx([0.0, 0.2, 0.4])
    assert objs[2]["position_m"] == pytest.approx(list(POSES["far.png"].t_pad_cam_m), abs=0.01)
    assert sorted(p.name for p in out.iterdir()) == [f"flight_{i:06d}.png" for i in range(3)]
    assert f"{video}#1" in result.stderr


@pytest.fixture(scope="module")
def inconsistent(tmp_path_factory) -> Path:
    """A ChArUco board (aruco-8's ids 1-7, another layout) and aruco-8 with marker 2 printed
    80 mm instead of 110 mm, and a camera file."""
    import dataclasses

    import cv2

    from vlcli.pad.board import CHARUCO, Board

    d = tmp_path_factory.mktemp("inconsistent")
    pad = resolve_pad("aruco-8")
    wrong = dataclasses.replace(pad, markers=tuple(
        dataclasses.replace(m, size_m=0.08) if m.id == 2 else m for m in pad.markers))
    scenes = {"board.png": (PlanarTarget.from_board(Board(CHARUCO, 5, 7, 0.04, 0.02)),
                            look_down_pose(0.0, 0.0, 0.45, 10, 12, 0)),
              "wrong-size.png": (PlanarTarget.from_pad(wrong), POSES["near.png"])}
    for name, (target, pose) in scenes.items():
        image = render(target, CAMERA, pose, oversample=3)
        noisy = image + np.random.default_rng(5).normal(0, 2.0, image.shape)
        cv2.imwrite(str(d / name), np.clip(np.round(noisy), 0, 255).astype(np.uint8))
    save_camera(CAMERA, d / "camera.yaml")
    return d


def test_inconsistent_markers_are_refused_or_rejected(inconsistent):
    d = inconsistent
    args = ["locate", str(d / "board.png"), str(d / "wrong-size.png"), "--camera",
            str(d / "camera.yaml")]
    result = runner().invoke(app, [*args, "--json"])
    assert result.exit_code == 1  # the board has no consistent pose
    board, wrong = _json_lines(result.stdout)
    assert board["found"] is False and board["position_m"] is None
    assert board["reason"].startswith("no consistent pose: markers ")
    assert sorted(board["rejected_ids"]) == sorted(x["id"] for x in board["detections"])
    assert wrong["found"] is True and wrong["rejected_ids"] == [2]
    assert 2 not in wrong["marker_ids"]
    assert any(n.startswith("marker 2 rejected: it disagrees with markers") for n in wrong["notes"])
    assert wrong["position_m"] == pytest.approx(list(POSES["near.png"].t_pad_cam_m), abs=0.005)

    table = runner().invoke(app, args)
    assert table.exit_code == 1
    assert "rejected" in table.stdout  # the column
    row = next(line for line in table.stdout.splitlines() if "wrong-size.png" in line)
    assert " 2 " in row.split("wrong-size.png")[1]
    assert "wrong-size.png: marker 2 rejected: it disagrees with markers" in table.stderr
    assert "board.png (no consistent pose: markers" in table.stderr


def test_file_names_print_as_text_whole_and_relative(frames, tmp_path, monkeypatch):
    import shutil

    odd = tmp_path / "shots[" / "b]"  # together: shots[/b]/..., rich's closing tag
    odd.mkdir(parents=True)
    long_dir = tmp_path.joinpath(*["a-rather-long-folder-name"] * 6)
    long_dir.mkdir(parents=True)
    names = [odd / "[left]near.png", long_dir / "far-view-number-one.png"]
    shutil.copy(frames / "near.png", names[0])
    shutil.copy(frames / "far.png", names[1])
    result = runner().invoke(app, ["locate", *map(str, names),
                                   "--camera", str(frames / "camera.yaml")])
    assert result.exit_code == 0, result.output
    assert "Traceback" not in result.output
    for name in names:  # whole, on one line: a pipe is never cut to 80 columns
        assert any(str(name) in line for line in result.stdout.splitlines()), result.stdout
    monkeypatch.chdir(tmp_path)
    result = runner().invoke(app, ["locate", *map(str, names),
                                   "--camera", str(frames / "camera.yaml")])
    rows = [line.split()[0] for line in result.stdout.splitlines() if ".png" in line]
    assert rows == ["shots[/b]/[left]near.png",
                    str(names[1].relative_to(tmp_path))], result.stdout


def test_a_camera_file_without_a_size_takes_the_first_images(frames, tmp_path):
    import cv2

    fs = cv2.FileStorage(str(tmp_path / "sample.yml"), cv2.FILE_STORAGE_WRITE)
    fs.write("camera_matrix", CAMERA.K)
    fs.write("distortion_coefficients", CAMERA.D.reshape(1, -1))
    fs.release()
    args = ["locate", "--camera", str(tmp_path / "sample.yml"), "--json"]
    result = runner().invoke(app, [*args, str(frames / "corrupt.png"), str(frames / "near.png"),
                                   str(frames / "big.png")])
    assert result.exit_code == 2, result.output
    assert (f"the camera file {tmp_path / 'sample.yml'} gives no image size: taking 640x360 px "
            f"from {frames / 'near.png'}") in result.stderr
    lines = _json_lines(result.stdout)
    assert [r["found"] for r in lines] == [False, True, False]
    assert lines[1]["position_m"] == pytest.approx([0.1, -0.05, 1.2], abs=0.02)
    assert "image is 1280x720 px but the camera file" in lines[2]["error"]
    only_bad = runner().invoke(app, [*args, str(frames / "corrupt.png")])
    assert only_bad.exit_code == 2 and "gives no image size" not in only_bad.stderr


def test_a_folder_is_its_images_as_calibrate_takes_it(frames):
    result = runner().invoke(app, ["locate", str(frames), "--camera",
                                   str(frames / "camera.yaml"), "--json"])
    names = [r["image"] for r in _json_lines(result.stdout)]
    assert names == [str(frames / n) for n in ("big.png", "blank.png", "corrupt.png",
                                               "far.png", "near.png")]
    assert result.exit_code == 2  # corrupt.png and big.png are bad input


def test_the_real_photos_are_located(realdata, tmp_path):
    """Every real photo in ../shared/realdata, with the pad file of what it shows and its
    camera file, is located, none refused (exit 0): OpenCV's four ChArUco views (17 markers
    each, the published calibration, which states avg_reprojection_error 0.18 px) and the
    three NASA photos of tag36h11 id 0 (160 mm; PROVENANCE.md's fx = fy = 600 px, principal
    point at the centre: no real calibration)."""
    from vlcli.pad import Marker, Pad
    from vlcli.pad.board import CHARUCO, Board
    from vlcli.pad.file import dump_pad

    charuco = realdata / "opencv_charuco_calib"
    board = PlanarTarget.from_board(Board(CHARUCO, 5, 7, 0.04, 0.02, "DICT_6X6_250"))
    board_pad = tmp_path / "board.yaml"
    board_pad.write_text(dump_pad(Pad("board", markers=board.markers, bounds_m=board.bounds_m)))
    photos = sorted(str(p) for p in charuco.glob("img_*.jpg"))
    result = CliRunner().invoke(app, ["locate", *photos, "--pad", str(board_pad), "--camera",
                                      str(charuco / "tutorial_camera_charuco.yml"), "--json"])
    assert result.exit_code == 0, result.output
    rows = [json.loads(line) for line in result.output.splitlines() if line.startswith("{")]
    assert len(rows) == 4 and all(r["found"] and len(r["marker_ids"]) == 17 for r in rows)
    assert all(r["rejected_ids"] == [] and 0.2 < r["position_m"][2] < 0.4 for r in rows)

    nasa = realdata / "apriltag_nasa"
    tag_pad = tmp_path / "tag.yaml"
    tag_pad.write_text(dump_pad(Pad("tag", markers=(Marker(0, 0.16, (0.0, 0.0),
                                                           "DICT_APRILTAG_36H11"),),
                                    bounds_m=(-0.1, -0.1, 0.1, 0.1))))
    camera = tmp_path / "nasa.yaml"
    camera.write_text("image_width: 799\nimage_height: 533\n"
                      "camera_matrix: [600, 0, 399, 0, 600, 266, 0, 0, 1]\n")
    photos = sorted(str(p) for p in nasa.glob("*.jpg"))
    result = CliRunner().invoke(app, ["locate", *photos, "--pad", str(tag_pad), "--camera",
                                      str(camera), "--json"])
    assert result.exit_code == 0, result.output
    rows = [json.loads(line) for line in result.output.splitlines() if line.startswith("{")]
    assert len(rows) == 3 and all(r["found"] and r["marker_ids"] == [0] for r in rows)


def test_a_pad_file_with_nan_is_refused_with_the_field_named(frames, tmp_path):
    bad = tmp_path / "nan.yaml"
    bad.write_text("vl_pad: 1\ndictionary: 6x6_250\nmarkers:\n"
                   "  - {id: 1, size_mm: 100, center_mm: [0, .nan]}\n")
    result = runner().invoke(app, ["locate", str(frames / "near.png"), "--pad", str(bad)])
    assert result.exit_code == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in result.output, result.output
    assert lines[0] == f"error: {bad}: markers[0].center_mm: [0, nan]: y nan is not a finite number"


def test_an_opencv_camera_file_with_too_few_numbers_is_refused(frames, tmp_path):
    bad = tmp_path / "cv.yaml"
    bad.write_text("%YAML:1.0\n---\nimage_width: 640\nimage_height: 360\n"
                   "camera_matrix: !!opencv-matrix\n  rows: 3\n  cols: 3\n  dt: d\n"
                   "  data: [500., 0., 320., 0., 500., 180., 0., 0.]\n")
    result = runner().invoke(app, ["locate", str(frames / "near.png"), "--camera", str(bad)])
    assert result.exit_code == 2 and "Traceback" not in result.output, result.output
    assert result.stderr.strip() == (f"error: {bad}: camera_matrix: data has 8 numbers, "
                                     "rows x cols is 3 x 3 = 9")
