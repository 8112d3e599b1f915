"""`vl replay FOLDER` and `vl replay TIMES.csv`: rendered images of a vehicle moving and rocking
over the pad, their times in their names or in a CSV, replayed against the render's truth; and
the bad inputs (images without times, a CSV naming missing files, an empty folder, telemetry
that does not overlap the images), each a clear line and never a traceback."""

import json
import math
import shutil

import cv2
import numpy as np
import pytest
from typer.testing import CliRunner

from support.replay_media import (csv_rows, replay_json, rocking_rpy, save_camera_file,
                                  valid_column, write_bin)
from support.replay_media import render as render_frames
from vlcli.cli import app

TIMES_S = [6.6 + 0.37 * k for k in range(14)]  # 10.3 after 9.93: name order is not time order
OFFSET_S = 20.0  # the telemetry's clock minus the images'


def p_ned_m(t):
    """The vehicle: drifting and climbing over the pad, so each frame's pose is its own."""
    return (0.3 * math.sin(0.9 * t), 0.2 * math.cos(0.7 * t), -(1.9 + 0.06 * t))


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    """The images in a scratch folder (``frame_K.png``) and their true camera poses by time."""
    d = tmp_path_factory.mktemp("images")
    camera = save_camera_file(d)
    truth = {}
    for k, (t, image, pose) in enumerate(render_frames(camera, TIMES_S, p_ned_m=p_ned_m)):
        cv2.imwrite(str(d / f"render_{k}.png"), image)
        truth[k] = (t, pose)
    write_bin(d / "flight.bin", OFFSET_S, TIMES_S[-1] + OFFSET_S + 1, start_s=OFFSET_S)
    return d, truth


def folder(rendered, tmp_path, name_of, extra=()):
    """The renders copied under the names ``name_of(k, t)`` gives (None: left out)."""
    src, truth = rendered
    out = tmp_path / "frames"
    out.mkdir()
    for k, (t, _) in truth.items():
        name = name_of(k, t)
        if name is not None:
            shutil.copy(src / f"render_{k}.png", out / name)
    for name in extra:
        shutil.copy(src / "render_0.png", out / name)
    return out


def write_times(path, header, rows):
    path.write_text(header + "\n" + "".join(",".join(map(str, r)) + "\n" for r in rows))
    return path


def invoke(*args):
    return CliRunner().invoke(app, ["replay", *map(str, args)])


def one_error(result, *words):
    """Exit 2, one ``error:`` line holding every word, no traceback."""
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output
    lines = [line for line in result.output.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), result.output
    for w in words:
        assert w in lines[0], lines[0]
    return lines[0]


def check_poses(rows, truth, times=None):
    """Each row's time is a frame's, in order, and its pose (the camera in the pad frame) is
    that frame's rendered pose."""
    by_time = {round(t, 6): pose for t, pose in truth.values()}
    times = sorted(by_time) if times is None else times
    assert [round(float(r["t_s"]), 6) for r in rows] == [round(t, 6) for t in times]
    for r in rows:
        want = by_time[round(float(r["t_s"]), 6)].t_pad_cam_m
        got = [float(r[k]) for k in ("pose_x_m", "pose_y_m", "pose_z_m")]
        np.testing.assert_allclose(got, want, atol=0.03)


NAMINGS = {
    "seconds": lambda k, t: f"frame_{t:.3f}.png",  # frame_10.300.png sorts before frame_6.600.png
    "milliseconds": lambda k, t: f"{k:06d}_{round(t * 1000)}ms.png",
    "nanoseconds": lambda k, t: f"cam0-{round(t * 1e9)}ns.png",
}


@pytest.mark.parametrize("naming", sorted(NAMINGS))
def test_images_with_their_times_in_their_names(rendered, tmp_path, naming):
    frames = folder(rendered, tmp_path, NAMINGS[naming])
    s = replay_json(frames, "--camera", rendered[0] / "camera.yaml", "--no-video",
                    "--out", tmp_path / "out")
    assert s["kind"] == "images" and s["frames"] == len(TIMES_S)
    assert s["pipelines"]["aruco/joint/none"]["detection_rate"] == 1.0
    assert s["skipped"] == []
    assert any(f"{len(TIMES_S)} images from" in u and "times from their names" in u
               for u in s["used"])
    check_poses(csv_rows(tmp_path / "out" / "aruco_joint_none.csv"), rendered[1])


@pytest.mark.parametrize("column, scale", [("t_s", 1.0), ("time_ms", 1e3), ("timestamp", 1.0)])
def test_images_with_a_csv_of_times_in_the_folder(rendered, tmp_path, column, scale):
    # the names hold misleading numbers: the CSV's times rule
    frames = folder(rendered, tmp_path, lambda k, t: f"shot{99 - k}.png")
    write_times(frames / "times.csv", f"file,{column}",
                [(f"shot{99 - k}.png", t * scale) for k, (t, _) in rendered[1].items()])
    s = replay_json(frames, "--camera", rendered[0] / "camera.yaml", "--no-video",
                    "--out", tmp_path / "out")
    assert s["frames"] == len(TIMES_S) and s["skipped"] == []
    assert any(f"times from times.csv ({column})" in u for u in s["used"])
    check_poses(csv_rows(tmp_path / "out" / "aruco_joint_none.csv"), rendered[1])


def test_a_csv_given_as_the_argument_with_paths_below_it(rendered, tmp_path):
    folder(rendered, tmp_path, lambda k, t: f"img_{k}.png")  # frames/img_K.png
    table = write_times(tmp_path / "flight_times.csv", "Image,Time_S",  # any case
                        [(f"frames/img_{k}.png", t) for k, (t, _) in rendered[1].items()])
    s = replay_json(table, "--camera", rendered[0] / "camera.yaml", "--no-video",
                    "--out", tmp_path / "out")
    assert s["frames"] == len(TIMES_S)
    check_poses(csv_rows(tmp_path / "out" / "aruco_joint_none.csv"), rendered[1])


def test_images_without_times_are_skipped_by_name_and_the_rest_replayed(rendered, tmp_path):
    untimed = ["cover.png", "pad.png", "setup.png", "zzz.png"]
    frames = folder(rendered, tmp_path, lambda k, t: f"f_{t:.2f}.png" if k % 2 else None,
                    extra=untimed)
    result = invoke(frames, "--camera", rendered[0] / "camera.yaml", "--no-video",
                    "--out", tmp_path / "out")
    assert result.exit_code == 0, result.output
    assert "Traceback" not in result.output
    kept = [t for k, t in enumerate(TIMES_S) if k % 2]
    assert f"used: {len(kept)} images from {frames}, times from their names" in result.output
    assert ("skipped: 4 images without a time in their name (cover.png, pad.png, setup.png, "
            "...): skipped") in result.output
    check_poses(csv_rows(tmp_path / "out" / "aruco_joint_none.csv"), rendered[1],
                [round(t, 2) for t in kept])
    wrote = next(line for line in result.output.splitlines() if line.startswith("wrote: "))
    names = wrote.removeprefix("wrote: ").split(", ")
    assert "aruco_joint_none.csv" in names and "aruco_joint_none.jsonl" in names, wrote
    assert all((tmp_path / "out" / name).is_file() for name in names), wrote


def test_an_unreadable_image_is_skipped_and_the_rest_replayed(rendered, tmp_path):
    frames = folder(rendered, tmp_path, NAMINGS["seconds"])
    broken = frames / f"frame_{TIMES_S[3]:.3f}.png"
    broken.write_bytes(broken.read_bytes()[:200])  # cut off: no image left in it
    s = replay_json(frames, "--camera", rendered[0] / "camera.yaml", "--no-video",
                    "--out", tmp_path / "out")
    assert s["frames"] == len(TIMES_S) - 1
    assert [line for line in s["skipped"] if "could not be read" in line] == [
        "1 frames could not be read (e.g. frame 3): skipped"]
    check_poses(csv_rows(tmp_path / "out" / "aruco_joint_none.csv"), rendered[1],
                [t for k, t in enumerate(TIMES_S) if k != 3])


def test_a_folder_of_images_none_with_a_time_is_an_error(rendered, tmp_path):
    frames = folder(rendered, tmp_path, lambda k, t: None, extra=["cover.png", "pad.png"])
    line = one_error(invoke(frames, "--camera", rendered[0] / "camera.yaml"),
                     str(frames), "no image with a time to replay",
                     "2 images without a time in their name (cover.png, pad.png)")
    assert not (tmp_path / "out").exists(), line


def test_an_empty_folder_is_an_error(rendered, tmp_path):
    (tmp_path / "empty").mkdir()
    (tmp_path / "empty" / "readme.txt").write_text("nothing here")
    one_error(invoke(tmp_path / "empty", "--camera", rendered[0] / "camera.yaml",
                     "--out", tmp_path / "out"), "no images in this folder")
    assert not (tmp_path / "out").exists()


def test_a_csv_naming_missing_files_and_bad_times(rendered, tmp_path):
    frames = folder(rendered, tmp_path, lambda k, t: f"img_{k}.png" if k > 1 else None,
                    extra=["stray_77.png"])
    rows = [(f"img_{k}.png", t) for k, (t, _) in rendered[1].items()]
    rows += [("lost.png", 30.0), ("", 31.0), ("img_5.png", "soon"), ("img_6.png", "nan")]
    write_times(frames / "times.csv", "file,t_s", rows)
    result = invoke(frames, "--camera", rendered[0] / "camera.yaml", "--no-video", "--json")
    assert result.exit_code == 0, result.output
    s = json.loads(result.stdout)
    assert s["frames"] == len(TIMES_S) - 2
    assert s["skipped"] == [
        "2 rows of times.csv whose t_s is not a time (line 18: 'soon', line 19: 'nan'): "
        "skipped",
        "4 rows of times.csv naming no file there (line 2: img_0.png, line 3: img_1.png, "
        "line 16: lost.png, ...): skipped",
        "1 image in the folder not in times.csv (stray_77.png): skipped"]
    # every named file gone: nothing to replay
    for p in frames.glob("*.png"):
        p.unlink()
    one_error(invoke(frames, "--camera", rendered[0] / "camera.yaml"), "times.csv",
              "no image with a time to replay", "naming no file there")


def test_several_csvs_in_the_folder_are_named_and_the_names_used(rendered, tmp_path):
    frames = folder(rendered, tmp_path, NAMINGS["seconds"])
    for name in ("a.csv", "b.csv"):
        write_times(frames / name, "file,t_s", [("frame_6.600.png", 99.0)])
    s = replay_json(frames, "--camera", rendered[0] / "camera.yaml", "--no-video",
                    "--out", tmp_path / "out")
    assert s["skipped"] == ["2 CSV files in the folder (a.csv, b.csv): none used, times from "
                            "the names; give one CSV as the argument"]
    check_poses(csv_rows(tmp_path / "out" / "aruco_joint_none.csv"), rendered[1])


def test_a_csv_without_a_file_or_time_column_is_an_error(rendered, tmp_path):
    table = write_times(tmp_path / "times.csv", "picture,when", [("a.png", 1.0)])
    one_error(invoke(table, "--camera", rendered[0] / "camera.yaml"), str(table),
              "needs a file column", "its header is picture, when")
    empty = tmp_path / "empty.csv"
    empty.write_text("")
    one_error(invoke(empty, "--camera", rendered[0] / "camera.yaml"), "its header is empty")


def test_images_with_a_dataflash_log_overlapping_and_not(rendered, tmp_path):
    frames = folder(rendered, tmp_path, NAMINGS["seconds"])
    common = [frames, "--camera", rendered[0] / "camera.yaml", "--telemetry",
              rendered[0] / "flight.bin", "--filter", "none", "--no-video"]
    s = replay_json(*common, "--offset-s", OFFSET_S, "--out", tmp_path / "with")
    assert s["pipelines"]["aruco/joint/none"]["accepted"] == len(TIMES_S)
    rows = csv_rows(tmp_path / "with" / "aruco_joint_none.csv")
    times = np.array([float(r["t_s"]) - OFFSET_S for r in rows if r["valid"] == "True"])
    truth = np.array([[-c for c in p_ned_m(t)] for t in times])
    for k, name in enumerate(("north_m", "east_m", "down_m")):
        assert np.abs(valid_column(rows, name) - truth[:, k]).max() < 0.04, name
    for r in rows:  # the log's attitude at each image's own time
        t = float(r["t_s"]) - OFFSET_S
        assert float(r["roll_deg"]) == pytest.approx(math.degrees(rocking_rpy(t)[0]), abs=0.05)
    # without the offset the log (vehicle clock 20 s on) misses every image: all replayed
    # without attitude, said so, exit 0
    apart = replay_json(*common, "--offset-s", 0)
    assert apart["frames"] == len(TIMES_S)
    assert apart["pipelines"]["aruco/joint/none"]["detection_rate"] == 1.0
    assert apart["pipelines"]["aruco/joint/none"]["accepted"] == 0
    note = [line for line in apart["skipped"] if "no attitude" in line]
    assert len(note) == 1
    assert note[0].startswith(f"the telemetry covers {OFFSET_S:.2f}-")
    assert (f"the frames {TIMES_S[0]:.2f}-{TIMES_S[-1]:.2f} s (vehicle clock); "
            f"{len(TIMES_S)} of {len(TIMES_S)} frames have no attitude") in note[0]


def test_a_mount_is_parsed_and_a_bad_one_refused(rendered, tmp_path):
    frames = folder(rendered, tmp_path, NAMINGS["seconds"])
    one_error(invoke(frames, "--camera", rendered[0] / "camera.yaml", "--mount", "1,2"),
              "--mount", "'1,2'", "ROLL,PITCH,YAW")
    s = replay_json(frames, "--camera", rendered[0] / "camera.yaml", "--no-video",
                    "--mount", "0,0,0", "--out", tmp_path / "out")
    check_poses(csv_rows(tmp_path / "out" / "aruco_joint_none.csv"), rendered[1])
    assert s["frames"] == len(TIMES_S)


def test_a_camera_file_with_a_huge_skew_is_refused(rendered, tmp_path):
    bad = tmp_path / "cv.yaml"
    bad.write_text("%YAML:1.0\n---\nimage_width: 640\nimage_height: 360\n"
                   "camera_matrix: !!opencv-matrix\n  rows: 3\n  cols: 3\n  dt: d\n"
                   "  data: [500., 2.0e+5, 320., 0., 500., 180., 0., 0., 1.]\n")
    one_error(invoke(rendered[0], "--camera", bad, "--no-video"), str(bad),
              "camera_matrix: skew K[0][1] = 200000 px: vl's camera model has none")
