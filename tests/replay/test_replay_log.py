"""`vl replay` of a recorded `vl land --sim` flight: the same numbers back, another estimator
beside it, and a log cut off mid-write."""

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from vlcli.cli import app
from vlcli.land.log import Log
from vlcli.replay.from_log import read_log
from vlcli.replay.measure import Spec
from vlcli.replay.run import replay


def invoke(*args):
    return CliRunner().invoke(app, ["replay", *map(str, args)])


def test_same_plugins_give_the_in_flight_estimates_back(flight_log):
    log = Log(flight_log)
    flight_states = {r.t_s: r.value for r in log.read("filter")}
    flight_poses = {r.t_s: r.value for r in log.read("estimates")}
    rec = read_log(flight_log)
    assert rec.plugins == {"detector": "aruco", "estimator": "joint", "filter": "kf"}
    result = replay(rec, [Spec("flight", "aruco", "joint", "kf")], jobs=2)
    run = result.runs[0]
    assert len(run.results) == len(flight_states) > 50
    for res in run.results:
        want = flight_states[res.t_capture_s]
        np.testing.assert_allclose(res.state.position_ned_m, want.position_ned_m, atol=1e-9)
        np.testing.assert_allclose(res.state.covariance, want.covariance, atol=1e-9)
        assert res.state.valid == want.valid
        if res.pose is not None:
            np.testing.assert_allclose(res.pose.t_pad_cam_m,
                                       flight_poses[res.t_capture_s].t_pad_cam_m, atol=1e-9)
    assert sum(r.pose is not None for r in run.results) == len(flight_poses)


def test_json_summary_compares_another_estimator_with_the_flight(flight_log, tmp_path):
    out = tmp_path / "out"
    result = invoke(flight_log, "--compare", "joint,lmve", "--out", out, "--json", "--no-video")
    assert result.exit_code == 0, result.output
    s = json.loads(result.stdout)
    assert s["frames"] > 50 and 0.9 <= s["detection_rate"] <= 1.0
    joint, lmve = s["pipelines"]["joint"], s["pipelines"]["lmve"]
    assert (joint["estimator"], lmve["estimator"]) == ("joint", "lmve")
    assert joint["filter"] == lmve["filter"] == "kf"  # the flight's filter
    assert joint["max_difference_from_flight_m"] < 1e-9
    assert lmve["max_difference_from_flight_m"] > 1e-6  # another estimator: other numbers
    for p in (joint, lmve):
        assert 0 < p["rmse_m"] < 0.05  # truth from the simulator, a few cm at most
    for name in ("joint.csv", "lmve.csv", "joint.jsonl", "lmve.jsonl", "trajectory.png",
                 "error_vs_height.png", "latency.png", "report.html"):
        assert (out / name).stat().st_size > 0, name
    header = (out / "lmve.csv").read_text().splitlines()[0].split(",")
    assert {"t_s", "markers", "pose_x_m", "pose_sigma_m", "north_m", "truth_north_m",
            "flight_north_m", "error_m"} <= set(header)
    first = json.loads((out / "lmve.jsonl").read_text().splitlines()[0])
    assert first["state"]["_type"] == "TargetState"


def test_a_log_cut_off_mid_write_replays_what_is_whole(flight_copy):
    (flight_copy / "end.json").unlink()
    entries = Log(flight_copy).frame_entries()
    keep = len(entries) * 2 // 3
    for e in entries[keep:]:  # the images after the kill never made it to disk...
        e.path.unlink()
    for stream in ("frames", "inputs", "filter"):  # ...and each stream ends mid-line
        path = flight_copy / f"{stream}.jsonl"
        lines = path.read_bytes().split(b"\n")
        if stream == "frames":
            lines = lines[:keep]
        path.write_bytes(b"\n".join(lines[:-1]) + b"\n" + lines[-1][: len(lines[-1]) // 2]
                         if lines[-1] else b"\n".join(lines[:-2]) + b"\n" + lines[-2][:20])
    result = invoke(flight_copy, "--json", "--no-video")
    assert result.exit_code == 0, result.output
    s = json.loads(result.stdout)
    assert 0 < s["frames"] < len(entries)
    skipped = " ".join(s["skipped"])
    assert "did not finish cleanly" in skipped and "cut short" in skipped
    p = s["pipelines"]["aruco/joint/kf"]
    assert p["max_difference_from_flight_m"] < 1e-9 and p["rmse_m"] < 0.05


def test_summary_alone_prints_the_table(flight_log):
    result = invoke(flight_log, "--summary", "--estimator", "ippe", "--filter", "none")
    assert result.exit_code == 0, result.output
    assert "aruco/ippe/none" in result.stdout and "RMSE" in result.stdout
    assert "used:" not in result.stdout and "wrote:" not in result.stdout


def test_bad_input_is_one_line_and_exit_2(tmp_path, flight_copy):
    missing = invoke(tmp_path / "nope")
    assert missing.exit_code == 2 and missing.output.startswith("error: ")
    assert "no such file" in missing.output and len(missing.output.strip().splitlines()) == 1
    for e in Log(flight_copy).frame_entries():
        e.path.unlink()
    empty = invoke(flight_copy, "--json")
    assert empty.exit_code == 2 and "no frame in the log can be replayed" in empty.output
    unknown = invoke(tmp_path / "nope", "--compare", "joint,nosuch")
    assert unknown.exit_code == 2


def _listing(path):
    return sorted((str(p.relative_to(path)), p.stat().st_size, p.stat().st_mtime_ns)
                  for p in path.rglob("*"))


@pytest.mark.parametrize("args, said", [
    (["--mount", "nan,0,0"], "error: --mount: roll_deg nan is not a finite number\n"),
    (["--mount", "0,0,0,0,inf,0"], "error: --mount: right_m inf is not a finite number\n"),
    (["--mount", "720,0,0"], "error: --mount: roll_deg 720 is beyond +-180 deg\n"),
    (["--mount", "0,0,0,0,0,1e6"], "error: --mount: down_m 1e+06 is beyond +-5 m\n"),
    (["--offset-s", "inf"], "error: --offset-s: inf s: the clock offset must be a finite "
                            "number of seconds within +-1e+10\n"),
    (["--offset-s", "nan"], "error: --offset-s: nan s: the clock offset must be a finite "
                            "number of seconds within +-1e+10\n"),
    (["--offset-s", "-1e12"], "error: --offset-s: -1e+12 s: the clock offset must be a "
                              "finite number of seconds within +-1e+10\n"),
])
@pytest.mark.parametrize("json_out", [True, False])
def test_non_finite_or_absurd_options_are_refused_before_anything_is_written(
        flight_log, tmp_path, args, said, json_out):
    out = tmp_path / "out"
    before = _listing(flight_log)
    result = invoke(flight_log, *args, "--out", out, *(["--json"] if json_out else []))
    assert result.exit_code == 2, result.output
    assert result.output == said
    assert not out.exists() and _listing(flight_log) == before


def test_out_inside_the_flight_log_is_refused_and_the_log_left_alone(flight_copy):
    before = _listing(flight_copy)
    for out in (flight_copy, flight_copy / "review", flight_copy / "frames"):
        result = invoke(flight_copy, "--out", out, "--json", "--no-video")
        assert result.exit_code == 2, result.output
        assert result.output.startswith(f"error: --out: {out} is inside the flight log ")
        assert "replay never writes into" in result.output
        assert len(result.output.splitlines()) == 1
        assert _listing(flight_copy) == before


def test_frame_paths_outside_the_log_are_not_read(flight_copy, tmp_path):
    index = flight_copy / "frames.jsonl"
    lines = index.read_text().splitlines()
    outside = tmp_path / "elsewhere"
    outside.mkdir()
    moved = []
    for number in (3, 8):  # these two now point out of the log, at real images
        record = json.loads(lines[number - 1])
        target = outside / f"{number}.png"
        (flight_copy / record["value"]["file"]).rename(target)
        record["value"]["file"] = "../../elsewhere/" + target.name if number == 3 \
            else str(target)
        lines[number - 1] = json.dumps(record)
        moved.append(record["value"]["index"])
    index.write_text("\n".join(lines) + "\n")
    total = len(lines)
    result = invoke(flight_copy, "--json", "--no-video")
    assert result.exit_code == 0, result.output
    s = json.loads(result.stdout)
    assert s["frames"] == total - 2
    assert ("frames.jsonl: 2 entries name files outside the log directory (lines 3, 8; e.g. "
            "../../elsewhere/3.png); not read") in s["skipped"]


def test_frames_of_another_size_are_named_and_not_replayed(flight_copy):
    import cv2

    entries = Log(flight_copy).frame_entries()
    for e in entries[5:8]:
        image = cv2.imread(str(e.path), cv2.IMREAD_UNCHANGED)
        cv2.imwrite(str(e.path), cv2.resize(image, (320, 180)))
    result = invoke(flight_copy, "--json", "--no-video")
    assert result.exit_code == 0, result.output
    s = json.loads(result.stdout)
    assert s["frames"] == len(entries) - 3
    assert (f"3 frames are not the camera model's 640x360 px (e.g. frame {entries[5].index}: "
            "320x180 px): not replayed, its intrinsics do not hold for them") in s["skipped"]
    for e in entries:
        image = cv2.imread(str(e.path), cv2.IMREAD_UNCHANGED)
        cv2.imwrite(str(e.path), cv2.resize(image, (320, 180)))
    out = flight_copy.parent / "out"
    none = invoke(flight_copy, "--json", "--out", out)
    assert none.exit_code == 2 and none.output.startswith(f"error: {flight_copy}: no frame can "
                                                          "be replayed: ")
    assert "give the camera model they were taken with (--camera)" in none.output
    assert not out.exists()  # the annotated video begun is removed, and the folder made


def test_every_malformed_line_of_every_stream_is_reported_with_its_number(flight_copy):
    bad = {"inputs": {2: "#garbage", 5: '{"t_s": 1, "value": {"frame": "x"}}'},
           "estimates": {4: "{not json", 9: '{"t_s": 1, "value": {"_type": "Nope"}}',
                         12: '{"t_s": 1, "value": 7}'},
           "detections": {3: '{"t_s": 1, "value": [{"_type": "Detection"}]}'},
           "events": {1: '{"t_s": 1, "value": {"_type": "Event", "t_s": null, "kind": "x", '
                         '"reason": "y"}}'},
           "filter": {6: '{"t_s": Infinity, "value": 1}', 7: '"just text"'}}
    for stream, lines_ in bad.items():
        path = flight_copy / f"{stream}.jsonl"
        lines = path.read_text().splitlines()
        for number, text in lines_.items():
            lines[number - 1] = text
        path.write_text("\n".join(lines) + "\n")
    result = invoke(flight_copy, "--json", "--no-video")
    assert result.exit_code == 0, result.output
    skipped = json.loads(result.stdout)["skipped"]
    for line in ("skipped 2 malformed lines in inputs.jsonl (lines 2, 5)",
                 "skipped 3 malformed lines in estimates.jsonl (lines 4, 9, 12)",
                 "skipped 1 malformed line in detections.jsonl (line 3)",
                 "skipped 1 malformed line in events.jsonl (line 1)",
                 "skipped 2 malformed lines in filter.jsonl (lines 6-7)"):
        assert line in skipped, skipped
    text = invoke(flight_copy, "--no-video")
    assert text.exit_code == 0, text.output
    assert "skipped: skipped 3 malformed lines in estimates.jsonl (lines 4, 9, 12)" \
        in " ".join(text.output.split())


def test_a_sim_log_s_bad_scenario_is_named_with_its_file(flight_copy):
    config = json.loads((flight_copy / "config.json").read_text())
    config["scenario"] = {"camera": {"rate_hz": "fast"}}
    (flight_copy / "config.json").write_text(json.dumps(config))
    (flight_copy / "camera.yaml").unlink()  # a sim log from before camera.yaml was recorded
    result = invoke(flight_copy, "--json")
    assert result.exit_code == 2
    assert result.output == (f"error: {flight_copy / 'config.json'}: scenario: camera.rate_hz: "
                             "'fast' is not a number\n")


def test_a_meta_version_that_is_no_number_is_one_line(flight_copy):
    meta = flight_copy / "meta.json"
    meta.write_text(json.dumps({**json.loads(meta.read_text()), "version": "one"}))
    result = invoke(flight_copy, "--json")
    assert result.exit_code == 2
    assert result.output == (f"error: {meta}: version: 'one' is not a log format version (a "
                             "whole number from 1)\n")


def test_a_log_without_inputs_counts_malformed_telemetry_lines(flight_copy):
    """An older log: no inputs.jsonl, the attitude from telemetry.jsonl."""
    inputs = [json.loads(line) for line in (flight_copy / "inputs.jsonl").read_text()
              .splitlines()]
    (flight_copy / "inputs.jsonl").unlink()
    lines = [json.dumps({"t_s": r["t_s"], "value": r["value"]["attitude"]}) for r in inputs
             if r["value"]["attitude"] is not None]
    lines[3] = '{"t_s": 1, "value": {"_type": "Attitude", "t_s": 1, "time_boot_s": 1, ' \
               '"roll_rad": null, "pitch_rad": 0, "yaw_rad": 0}}'
    lines[6] = '{"t_s": 1, "value": 42}'
    (flight_copy / "telemetry.jsonl").write_text("\n".join(lines) + "\n")
    result = invoke(flight_copy, "--json", "--no-video")
    assert result.exit_code == 0, result.output
    s = json.loads(result.stdout)
    assert "attitude and rangefinder interpolated from telemetry.jsonl" in s["used"]
    assert "skipped 2 malformed lines in telemetry.jsonl (lines 4, 7)" in s["skipped"]


def test_the_vehicles_velocity_is_recorded_and_replayed(flight_copy):
    """Each frame's inputs carry the LOCAL_POSITION_NED velocity the pipeline was given (for a
    rolling shutter's correction), and the replay hands the same back; a bad one is a
    malformed line."""
    lines = (flight_copy / "inputs.jsonl").read_text().splitlines()
    values = [json.loads(line)["value"] for line in lines]
    with_velocity = [v for v in values if v.get("velocity_ned_mps") is not None]
    assert len(with_velocity) > len(values) / 2
    rec = read_log(flight_copy)
    v = with_velocity[0]
    assert rec.inputs[v["frame"]].velocity_ned_mps == pytest.approx(tuple(v["velocity_ned_mps"]))
    bad = json.loads(lines[0])
    bad["value"]["velocity_ned_mps"] = [1.0, "x", 0.0]
    lines[0] = json.dumps(bad)
    (flight_copy / "inputs.jsonl").write_text("\n".join(lines) + "\n")
    rec = read_log(flight_copy)
    assert bad["value"]["frame"] not in rec.inputs
    assert any("inputs.jsonl (line 1)" in s for s in rec.skipped)


def test_a_log_is_replayed_tracking_as_its_flight_did(flight_copy):
    assert read_log(flight_copy).tracking is False  # vl land's default: whole frames
    config = json.loads((flight_copy / "config.json").read_text())
    (flight_copy / "config.json").write_text(json.dumps({**config, "tracking": True}))
    assert read_log(flight_copy).tracking is True
