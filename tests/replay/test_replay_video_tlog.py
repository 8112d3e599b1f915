"""`vl replay VIDEO --telemetry FLIGHT.tlog`: a rendered video of a rocking vehicle over the
pad and the same motion in a tlog written by pymavlink, its clock ahead by a known offset."""

import numpy as np
import pytest

from support.replay_media import (HEIGHT_M, csv_rows, replay_json, save_camera_file,
                                  write_tlog, write_video)

FPS = 15.0
SECONDS = 4.0
OFFSET_S = 12.34  # vehicle clock minus video clock


@pytest.fixture(scope="module")
def media(tmp_path_factory):
    d = tmp_path_factory.mktemp("media")
    camera = save_camera_file(d)
    write_video(d / "flight.mp4", camera, FPS, SECONDS)
    write_tlog(d / "flight.tlog", OFFSET_S, SECONDS + OFFSET_S + 5)  # from boot, before the video
    return d


def replay(media, *args):
    return replay_json(media / "flight.mp4", "--telemetry", media / "flight.tlog", "--camera",
                       media / "camera.yaml", "--no-video", "--filter", "none", *args)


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
    rows = csv_rows(tmp_path / "found" / "aruco_joint_none.csv")
    north = np.array([float(r["north_m"]) for r in rows if r["valid"] == "True"])
    down = np.array([float(r["down_m"]) for r in rows if r["valid"] == "True"])
    assert np.abs(north - (-0.1)).max() < 0.03 and np.abs(down - HEIGHT_M).max() < 0.05


def test_a_wrong_offset_is_visible_and_a_tlog_outside_the_video_is_reported(media, tmp_path):
    wrong = replay(media, "--offset-s", OFFSET_S + 0.5, "--out", tmp_path / "wrong")
    rows = csv_rows(tmp_path / "wrong" / "aruco_joint_none.csv")
    north = np.array([float(r["north_m"]) for r in rows if r["valid"] == "True"])
    assert np.abs(north - (-0.1)).max() > 0.05  # attitude at the wrong time: the pad swings
    outside = replay(media, "--offset-s", 1000, "--jobs", 1)
    assert outside["frames"] == int(SECONDS * FPS)
    assert any("no attitude" in line and "telemetry covers" in line
               for line in outside["skipped"])
