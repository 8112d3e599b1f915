"""`vl replay VIDEO --telemetry FLIGHT.tlog`: a rendered video of a rocking vehicle over the
pad and the same motion in a tlog written by pymavlink, its clock ahead by a known offset."""

import json
import math
import struct

import cv2
import numpy as np
import pytest
from typer.testing import CliRunner

from vlcli.camera.file import load_camera, save_camera
from vlcli.cli import app
from vlcli.frames import CameraMount, PadPlacement, camera_pose_in_pad
from vlcli.geometry import matrix_from_rpy
from vlcli.pad.resolve import resolve_pad
from vlcli.synth.capture import SyntheticCamera
from vlcli.synth.effects import Effects

FPS = 15.0
SECONDS = 4.0
OFFSET_S = 12.34  # vehicle clock minus video clock
HEIGHT_M = 2.0


def rpy(t):
    return (math.radians(6) * math.sin(2 * math.pi * 0.7 * t),
            math.radians(5) * math.sin(2 * math.pi * 0.45 * t + 1.0),
            math.radians(25) * math.sin(2 * math.pi * 0.23 * t))


@pytest.fixture(scope="module")
def media(tmp_path_factory):
    d = tmp_path_factory.mktemp("media")
    camera = load_camera("generic-720p").scaled(640, 360)
    save_camera(camera, d / "camera.yaml", "ros")
    pad = resolve_pad("aruco-8")
    cam = SyntheticCamera(camera, pad)
    writer = cv2.VideoWriter(str(d / "flight.mp4"), cv2.VideoWriter_fourcc(*"mp4v"), FPS,
                             (640, 360), True)
    for i in range(int(SECONDS * FPS)):
        R = matrix_from_rpy(*rpy(i / FPS))
        pose = camera_pose_in_pad([0.1, -0.05, -HEIGHT_M], R, CameraMount(), PadPlacement())
        image, _ = cam.capture(pose, Effects.none())
        writer.write(cv2.cvtColor(image, cv2.COLOR_GRAY2BGR) if image.ndim == 2 else image)
    writer.release()
    from pymavlink import mavutil

    tlog = mavutil.mavlogfile(str(d / "flight.tlog"), write=True)
    t = 0.0
    while t < SECONDS + OFFSET_S + 5:  # the log starts at boot, before the video
        tlog.write(struct.pack(">Q", int((1.7e9 + t) * 1e6)))  # a tlog's own time stamp
        r, p, y = rpy(t - OFFSET_S)
        tlog.mav.attitude_send(int(round(t * 1000)), r, p, y, 0.0, 0.0, 0.0)
        t += 0.02
    tlog.close()
    return d


def replay(media, *args):
    result = CliRunner().invoke(app, ["replay", str(media / "flight.mp4"), "--telemetry",
                                      str(media / "flight.tlog"), "--camera",
                                      str(media / "camera.yaml"), "--json", "--no-video",
                                      "--filter", "none", *map(str, args)])
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout)


def frames_with_attitude_consistent(out_csv):
    import csv

    rows = list(csv.DictReader(open(out_csv)))
    return rows


def test_offset_given_and_found_from_the_motion_agree(media, tmp_path):
    given = replay(media, "--offset-s", OFFSET_S, "--out", tmp_path / "given")
    found = replay(media, "--out", tmp_path / "found")
    assert given["offset_s"] == pytest.approx(OFFSET_S)
    assert "alignment" not in given
    assert found["alignment"]["offset_s"] == pytest.approx(OFFSET_S, abs=0.01)
    assert found["frames"] == given["frames"] == int(SECONDS * FPS)
    for s in (given, found):
        p = next(iter(s["pipelines"].values()))
        assert p["detection_rate"] > 0.95
        assert p["accepted"] >= 0.95 * s["frames"]  # the filter had the attitude
        assert not any("no attitude" in line for line in s["skipped"])
    # with the attitude at the right time the pad stays put under the rocking vehicle
    rows = frames_with_attitude_consistent(tmp_path / "found" / "aruco_joint_none.csv")
    north = np.array([float(r["north_m"]) for r in rows if r["valid"] == "True"])
    down = np.array([float(r["down_m"]) for r in rows if r["valid"] == "True"])
    assert np.abs(north - (-0.1)).max() < 0.03 and np.abs(down - HEIGHT_M).max() < 0.05


def test_a_wrong_offset_is_visible_and_a_tlog_outside_the_video_is_reported(media, tmp_path):
    wrong = replay(media, "--offset-s", OFFSET_S + 0.5, "--out", tmp_path / "wrong")
    rows = frames_with_attitude_consistent(tmp_path / "wrong" / "aruco_joint_none.csv")
    north = np.array([float(r["north_m"]) for r in rows if r["valid"] == "True"])
    assert np.abs(north - (-0.1)).max() > 0.05  # attitude at the wrong time: the pad swings
    outside = replay(media, "--offset-s", 1000, "--jobs", 1)
    assert outside["frames"] == int(SECONDS * FPS)
    assert any("no attitude" in line and "telemetry covers" in line
               for line in outside["skipped"])
