"""`vl replay` of a recorded `vl land --sim` flight: the same numbers back, another estimator
beside it, and a log cut off mid-write."""

import json

import numpy as np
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
