import importlib.util
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from vlcli.errors import InputError
from vlcli.land.events import Event
from vlcli.land.log import Log
from vlcli.land.recorder import Recorder
from vlcli.types import Frame, PoseEstimate, TargetState

SCRIPT = Path(__file__).with_name("record_until_killed.py")


def _script():
    spec = importlib.util.spec_from_file_location("record_until_killed", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def killed_log(tmp_path_factory):
    """A log whose writer was killed with SIGKILL mid-run."""
    log_dir = tmp_path_factory.mktemp("killed") / "run"
    proc = subprocess.Popen([sys.executable, str(SCRIPT), str(log_dir)],
                            stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "ready"
        time.sleep(0.3)
        os.kill(proc.pid, signal.SIGKILL)
        assert proc.wait(10) == -signal.SIGKILL
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        proc.stdout.close()
    return log_dir


def test_a_log_killed_mid_run_reads_back_what_was_written(killed_log):
    s = _script()
    log = Log(killed_log)
    assert not log.complete
    assert any("did not finish cleanly" in p for p in log.problems)
    assert log.sim and log.config["source"] == "synthetic"
    assert log.pad().name == "aruco-8" and log.camera().width_px == 1280

    estimates = log.read("estimates")
    assert len(estimates) > 20
    for r in estimates:
        i = round(r.t_s / s.PERIOD_S)
        want = s.pose(i)
        assert isinstance(r.value, PoseEstimate) and r.value.marker_ids == want.marker_ids
        assert np.array_equal(r.value.t_pad_cam_m, want.t_pad_cam_m)
        assert np.array_equal(r.value.covariance, want.covariance)
    for r in log.read("filter"):
        want = s.state(round(r.t_s / s.PERIOD_S))
        assert isinstance(r.value, TargetState)
        assert np.array_equal(r.value.position_ned_m, want.position_ned_m)
        assert r.value.yaw_pad_rad == want.yaw_pad_rad and r.value.valid == want.valid
    events = log.events()
    assert len(events) >= 3 and all(isinstance(e, Event) for e in events)
    assert [e.state for e in events[:3]] == ["phase0", "phase1", "phase2"]
    assert events[1].previous == "phase0"

    frames = list(log.frames())
    assert len(frames) > 20
    indices = [f.index for f in frames]
    assert indices == sorted(indices) and indices[:20] == list(range(20))
    for f in frames:
        assert np.array_equal(f.image, s.image(f.index))  # every indexed frame is whole
        assert f.t_capture_s == f.index * s.PERIOD_S
        assert np.array_equal(f.truth["t_pad_cam_m"], s.truth(f.index)["t_pad_cam_m"])
        assert np.array_equal(f.truth["markers"][3], s.truth(f.index)["markers"][3])


def test_a_line_cut_short_is_skipped_and_reported(killed_log, tmp_path):
    log_dir = tmp_path / "run"
    shutil.copytree(killed_log, log_dir)
    path = log_dir / "estimates.jsonl"
    whole = path.read_bytes().rstrip(b"\n").split(b"\n")
    path.write_bytes(b"\n".join(whole[:-1]) + b"\n" + whole[-1][: len(whole[-1]) // 2])
    log = Log(log_dir)
    assert len(log.read("estimates")) == len(whole) - 1
    assert f"estimates.jsonl: line {len(whole)} is cut short (the run stopped while writing " \
           "it); skipped" in log.problems


def test_a_damaged_line_inside_a_stream_is_skipped_and_reported(tmp_path):
    with Recorder(tmp_path / "run") as rec:
        for i in range(3):
            rec.record("telemetry", float(i), {"i": i})
    path = tmp_path / "run" / "telemetry.jsonl"
    lines = path.read_text().splitlines()
    path.write_text("\n".join([lines[0], "#garbage", lines[1], '{"value": 1}', lines[2]]) + "\n")
    log = Log(tmp_path / "run")
    assert [r.value["i"] for r in log.read("telemetry")] == [0, 1, 2]
    assert log.problems == ["skipped 2 malformed lines in telemetry.jsonl (lines 2, 4)"]


def test_a_listed_frame_whose_file_is_gone_is_skipped_and_reported(tmp_path):
    with Recorder(tmp_path / "run") as rec:
        for i in range(3):
            rec.frame(Frame(np.full((8, 8), i, np.uint8), 0.1 * i, i))
    (tmp_path / "run" / "frames" / "000001.png").unlink()
    log = Log(tmp_path / "run")
    assert [f.index for f in log.frames()] == [0, 2]
    assert log.problems == ["frames.jsonl: 1 listed frame file is missing (line 2; e.g. "
                            "frames/000001.png); skipped"]


def test_what_is_not_a_log_is_refused_in_one_line(tmp_path):
    with pytest.raises(InputError, match="no such log directory"):
        Log(tmp_path / "nothing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputError, match="not a vl log directory"):
        Log(tmp_path / "empty")
    Recorder(tmp_path / "run").close()
    meta = tmp_path / "run" / "meta.json"
    data = json.loads(meta.read_text())
    meta.write_text(json.dumps({**data, "version": 99}))
    with pytest.raises(InputError, match="version 99 is newer"):
        Log(tmp_path / "run")
    meta.write_text(json.dumps({**data, "format": "other"}))
    with pytest.raises(InputError, match="not a vl log"):
        Log(tmp_path / "run")
    with pytest.raises(InputError, match="the log has no pad.yaml"):
        meta.write_text(json.dumps(data))
        Log(tmp_path / "run").pad()


def test_a_log_killed_before_its_meta_is_read_as_far_as_it_goes(tmp_path):
    with Recorder(tmp_path / "run") as rec:
        rec.record("telemetry", 0.5, {"a": 1})
    (tmp_path / "run" / "meta.json").unlink()
    log = Log(tmp_path / "run")
    assert log.read("telemetry")[0].value == {"a": 1}
    assert log.problems == ["meta.json is missing; reading the streams anyway"]


@pytest.mark.parametrize("version", ['"abc"', "[1]", "null", "1.5", "NaN", "Infinity", "true",
                                     "0", "-3"])
def test_a_meta_version_that_is_no_version_is_one_input_error(tmp_path, version):
    Recorder(tmp_path / "run").close()
    meta = tmp_path / "run" / "meta.json"
    text = meta.read_text()
    meta.write_text(text.replace('"version": 1', f'"version": {version}'))
    assert meta.read_text() != text
    with pytest.raises(InputError) as exc:
        Log(tmp_path / "run")
    assert str(exc.value).startswith(f"{meta}: version: ")
    assert "is not a log format version (a whole number from 1)" in str(exc.value)


def test_a_whole_float_version_is_read(tmp_path):
    Recorder(tmp_path / "run").close()
    meta = tmp_path / "run" / "meta.json"
    meta.write_text(meta.read_text().replace('"version": 1', '"version": 1.0'))
    assert Log(tmp_path / "run").complete


def _three_frames(tmp_path):
    with Recorder(tmp_path / "run") as rec:
        for i in range(3):
            rec.frame(Frame(np.full((8, 8), i, np.uint8), 0.1 * i, i))
    return tmp_path / "run"


def test_frame_files_outside_the_log_directory_are_not_read(tmp_path):
    run = _three_frames(tmp_path)
    secret = tmp_path / "secret.png"
    shutil.copy(run / "frames" / "000000.png", secret)  # a readable image, outside
    (run / "frames" / "000002.png").unlink()
    (run / "frames" / "000002.png").symlink_to(secret)
    index = run / "frames.jsonl"
    lines = index.read_text().splitlines()
    entry = json.loads(lines[1])
    lines += [json.dumps({"t_s": 0.3, "value": {**entry["value"], "index": 3,
                                                "file": "../secret.png"}}),
              json.dumps({"t_s": 0.4, "value": {**entry["value"], "index": 4,
                                                "file": str(secret)}})]
    index.write_text("\n".join(lines) + "\n")
    log = Log(run)
    assert [e.index for e in log.frame_entries()] == [0, 1]
    assert [f.index for f in log.frames()] == [0, 1]
    assert log.problems == ["frames.jsonl: 3 entries name files outside the log directory "
                            "(lines 3-5; e.g. frames/000002.png); not read"]


def test_every_malformed_line_is_counted_per_file_with_its_number(tmp_path):
    with Recorder(tmp_path / "run") as rec:
        for i in range(6):
            rec.record("filter", float(i), TargetState(float(i), np.zeros(3), np.zeros(3),
                                                    np.eye(6), None, 0.0, True))
            rec.event(Event(float(i), "info", f"event {i}"))
    for stream, bad in (("filter", {1: "#garbage", 3: '{"t_s": 3, "value": {"_type": "Nope"}}',
                                    4: '{"t_s": NaN, "value": 1}', 5: "[]"}),
                        ("events", {2: '{"t_s": 2, "value": {"_type": "Event", "t_s": null, '
                                       '"kind": "info", "reason": "x"}}'})):
        path = tmp_path / "run" / f"{stream}.jsonl"
        lines = path.read_text().splitlines()
        for number, text in bad.items():
            lines[number - 1] = text
        path.write_text("\n".join(lines) + "\n")
    log = Log(tmp_path / "run")
    states = log.read("filter", valid=lambda v: isinstance(v, TargetState))
    assert [r.t_s for r in states] == [1.0, 5.0] and [r.line for r in states] == [2, 6]
    assert [e.reason for e in log.events()] == ["event 0", "event 2", "event 3", "event 4",
                                                "event 5"]
    assert log.problems == ["skipped 4 malformed lines in filter.jsonl (lines 1, 3-5)",
                            "skipped 1 malformed line in events.jsonl (line 2)"]


def test_a_meta_json_nested_thousands_deep_is_reported_not_raised(tmp_path):
    run = _three_frames(tmp_path)
    (run / "meta.json").write_text("[" * 100000 + "]" * 100000)
    log = Log(run)
    assert [e.index for e in log.frame_entries()] == [0, 1, 2]
    assert log.problems[0].startswith("meta.json: unreadable (maximum recursion depth")
