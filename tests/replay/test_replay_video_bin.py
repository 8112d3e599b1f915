"""`vl replay VIDEO --telemetry FLIGHT.bin`: the rendered rocking flight of
test_replay_video_tlog with its attitude and rangefinder in an ArduPilot dataflash log (written
byte for byte as AP_Logger does, read by pymavlink's DFReader), its clock ahead by a known
offset, a forward-facing rangefinder beside the downward one."""

import math
import re

import numpy as np
import pytest

from support.replay_media import (HEIGHT_M, P_NED_M, csv_rows, replay_json, rocking_rpy,
                                  save_camera_file, valid_column, write_bin, write_video)
from vlcli.replay.telemetry_log import read_telemetry

FPS = 15.0
SECONDS = 4.0
OFFSET_S = 7.61  # vehicle clock (TimeUS) minus video clock
FORWARD_M = 7.5  # what the forward-facing rangefinder reads: never the height


def slant_range_m(t: float) -> float:
    """What the downward rangefinder reads over flat ground at video time t."""
    roll, pitch, _ = rocking_rpy(t)
    return HEIGHT_M / (math.cos(roll) * math.cos(pitch))


@pytest.fixture(scope="module")
def media(tmp_path_factory):
    d = tmp_path_factory.mktemp("media_bin")
    camera = save_camera_file(d)
    write_video(d / "flight.mp4", camera, FPS, SECONDS)
    write_bin(d / "flight.bin", OFFSET_S, SECONDS + OFFSET_S + 3, height_m=slant_range_m,
              forward_range_m=FORWARD_M)
    write_bin(d / "legacy.bin", OFFSET_S, SECONDS + OFFSET_S + 3, height_m=slant_range_m,
              legacy=True)
    return d


def replay(media, *args, log="flight.bin"):
    return replay_json(media / "flight.mp4", "--telemetry", media / log, "--camera",
                       media / "camera.yaml", "--no-video", "--filter", "none", *args)


def angle_deg(a, b):
    return (np.asarray(a) - np.asarray(b) + 180.0) % 360.0 - 180.0


@pytest.mark.parametrize("log, roll_lsb_deg", [("flight.bin", 1e-4), ("legacy.bin", 0.01)])
def test_dfreader_reads_the_log_back_as_ardupilot_defines_it(media, log, roll_lsb_deg):
    from pymavlink import DFReader, mavutil

    reader = mavutil.mavlink_connection(str(media / log))
    assert isinstance(reader, DFReader.DFReader_binary)
    atts, ranges = [], []
    while (m := reader.recv_match(type=["ATT", "RFND"])) is not None:
        (atts if m.get_type() == "ATT" else ranges).append(m)
    assert len(atts) == int((SECONDS + OFFSET_S + 3) / 0.02) and len(ranges) > 100
    for m in atts[::37]:
        t = m.TimeUS / 1e6 - OFFSET_S
        want = [math.degrees(a) for a in rocking_rpy(t)]
        assert m.Roll == pytest.approx(want[0], abs=roll_lsb_deg)
        assert m.Pitch == pytest.approx(want[1], abs=roll_lsb_deg)
        assert 0.0 <= m.Yaw < 360.0  # ArduPilot's heading, not -180..180
        assert angle_deg(m.Yaw, want[2]) == pytest.approx(0.0, abs=roll_lsb_deg)
    down = [m for m in ranges if m.Orient == 25]
    assert {m.Instance for m in down} == {0}
    for m in down[::13]:
        assert m.Dist == pytest.approx(slant_range_m(m.TimeUS / 1e6 - OFFSET_S), abs=0.005)
        assert m.Stat == 4
    forward = [m for m in ranges if m.Orient != 25]
    assert (len(forward) > 100) == (log == "flight.bin")


@pytest.mark.parametrize("log", ["flight.bin", "legacy.bin"])
def test_read_telemetry_gives_radians_and_metres_on_the_boot_clock(media, log):
    store, info = read_telemetry(media / log)
    assert info["attitude"] == int((SECONDS + OFFSET_S + 3) / 0.02)
    assert info["start_s"] == 0.0 and info["end_s"] == pytest.approx(SECONDS + OFFSET_S + 3,
                                                                     abs=0.03)
    for t_video in np.linspace(0.1, SECONDS - 0.1, 23):
        att = store.attitude_at(t_video + OFFSET_S, vehicle_clock=True, max_gap_s=0.1)
        want = rocking_rpy(t_video)
        assert att.roll_rad == pytest.approx(want[0], abs=2e-4)
        assert att.pitch_rad == pytest.approx(want[1], abs=2e-4)
        assert math.remainder(att.yaw_rad - want[2], 2 * math.pi) == pytest.approx(0, abs=3e-4)
        rng = store.rangefinder_at(t_video + OFFSET_S, vehicle_clock=True, max_gap_s=0.1)
        assert rng.in_range
        assert rng.distance_m == pytest.approx(slant_range_m(t_video), abs=0.006)
    left_out = info.get("left_out", [])
    if log == "flight.bin":  # the forward rangefinder is named, not mixed into the height
        assert left_out == ["RFND instance 1 (Orient 0): not facing down"]
        assert info["rangefinder"] == len(range(0, int((SECONDS + OFFSET_S + 3) / 0.02), 2))
    else:
        assert left_out == []


def check_against_the_render(out_csv, summary):
    """Every frame had the log's attitude and range at its own time: the pad stays where the
    render put it (north, east, down of the pad from the vehicle, and its heading) while the
    vehicle rocks and turns under the log's yaw of 0-360 degrees."""
    p = next(iter(summary["pipelines"].values()))
    assert p["detection_rate"] > 0.95
    assert p["accepted"] >= 0.95 * summary["frames"]
    assert not any("no attitude" in line for line in summary["skipped"])
    rows = csv_rows(out_csv)
    north, east, down = (valid_column(rows, k) for k in ("north_m", "east_m", "down_m"))
    assert len(north) >= 0.95 * summary["frames"]
    assert np.abs(north - (-P_NED_M[0])).max() < 0.03
    assert np.abs(east - (-P_NED_M[1])).max() < 0.03
    assert np.abs(down - HEIGHT_M).max() < 0.05
    yaw = valid_column(rows, "yaw_deg")
    assert np.abs(angle_deg(yaw, 0.0)).max() < 1.0  # the pad's heading: its x axis east
    for r in rows:
        t = float(r["t_s"]) - summary["offset_s"]  # the frame's video time
        roll, pitch, _ = (math.degrees(a) for a in rocking_rpy(t))
        assert float(r["roll_deg"]) == pytest.approx(roll, abs=0.05)
        assert float(r["pitch_deg"]) == pytest.approx(pitch, abs=0.05)
        assert float(r["rangefinder_m"]) == pytest.approx(slant_range_m(t), abs=0.01)


def test_offset_given_and_found_from_the_motion_agree_with_the_render(media, tmp_path):
    given = replay(media, "--offset-s", OFFSET_S, "--out", tmp_path / "given")
    found = replay(media, "--out", tmp_path / "found")
    assert given["offset_s"] == pytest.approx(OFFSET_S)
    assert "alignment" not in given
    assert found["alignment"]["offset_s"] == pytest.approx(OFFSET_S, abs=0.01)
    assert found["frames"] == given["frames"] == int(SECONDS * FPS)
    for summary, out in ((given, "given"), (found, "found")):
        check_against_the_render(tmp_path / out / "aruco_joint_none.csv", summary)
        assert any("telemetry from" in u and "flight.bin" in u for u in summary["used"])
        assert any("RFND instance 1 (Orient 0): not facing down" in s
                   for s in summary["skipped"])


def test_a_legacy_centidegree_log_replays_the_same(media, tmp_path):
    found = replay(media, "--out", tmp_path / "legacy", log="legacy.bin")
    assert found["alignment"]["offset_s"] == pytest.approx(OFFSET_S, abs=0.01)
    check_against_the_render(tmp_path / "legacy" / "aruco_joint_none.csv", found)


def test_a_bin_that_is_no_log_is_one_error_line(media, tmp_path):
    from typer.testing import CliRunner

    from vlcli.cli import app

    noise = tmp_path / "noise.bin"
    noise.write_bytes(bytes(range(256)) * 40)
    result = CliRunner().invoke(app, ["replay", str(media / "flight.mp4"), "--telemetry",
                                      str(noise), "--camera", str(media / "camera.yaml"),
                                      "--out", str(tmp_path / "out")])
    assert result.exit_code == 2, result.output
    lines = [line for line in result.output.splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in result.output
    assert re.fullmatch(rf"error: {re.escape(str(noise))}: --telemetry: no attitude in this "
                        r"telemetry log \(ATTITUDE in a tlog, ATT in a dataflash log\); "
                        r"9\d\d\d bytes were no dataflash record", lines[0]), lines[0]
    assert not (tmp_path / "out").exists()
