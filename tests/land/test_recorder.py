import dataclasses
import datetime as dt
import json
import threading

import cv2
import numpy as np
import pytest

from vlcli.camera.file import load_camera
from vlcli.errors import InputError
from vlcli.land.events import Event, Status
from vlcli.land.log import Log, Record
from vlcli.land.recorder import Recorder, default_log_dir, utc_stamp
from vlcli.pad.resolve import resolve_pad
from vlcli.types import Detection, Frame, PoseEstimate, TargetState


def grey(i, shape=(30, 40)):
    return np.random.default_rng(i).integers(0, 256, shape, dtype=np.uint8)


def test_a_closed_run_reads_back_whole(tmp_path):
    pad, camera = resolve_pad("aruco-8"), load_camera("seed-002")
    pose = PoseEstimate(np.eye(3), np.array([0.1, -0.2, 3.0]), np.diag([1e-4] * 6), (1, 2),
                        0.31, "joint")
    det = Detection(4, np.array([[1.5, 2.0], [3, 4], [5, 6], [7, 8.25]]), np.zeros((4, 3)),
                    0.12, dictionary="DICT_4X4_50")
    state = TargetState(0.5, np.array([0.1, 0.2, 3.0]), np.zeros(3), np.eye(6), float("nan"),
                        0.0, True, marker_ids=(1, 2))
    log_dir = tmp_path / "run"
    with Recorder(log_dir, config={"pad": "aruco-8", "rate_hz": 30.0}, pad=pad, camera=camera,
                  sim=True) as rec:
        rec.event(Event(0.0, "state", "connected", state="wait", previous=None))
        for i in range(5):
            image = grey(i) if i % 2 == 0 else cv2.merge([grey(i), grey(i + 9), grey(i + 7)])
            rec.frame(Frame(image, 0.1 * i, i, truth={"markers": {7: np.ones((4, 2)) * i}}))
        rec.record("detections", 0.5, [det])
        rec.record("estimates", 0.5, pose)
        rec.record("filter", 0.5, state)
        rec.record("commands", 0.5, {"msg": "LANDING_TARGET", "x_m": 0.1})
        rec.status(Status(0.6, "approach", latency_ms=12.5, position_ned_m=(0.1, 0.2, 3.0)))

    log = Log(log_dir)
    assert log.complete and log.problems == [] and log.sim
    assert log.meta["format"] == "vl-log" and log.end["frames_written"] == 5
    assert log.config == {"pad": "aruco-8", "rate_hz": 30.0}
    assert dataclasses.replace(log.pad(), source=pad.source) == pad
    assert np.allclose(log.camera().K, camera.K) and log.camera().width_px == camera.width_px
    assert log.events() == [Event(0.0, "state", "connected", state="wait", previous=None)]
    (got_det,) = log.read("detections")[0].value
    assert got_det.marker_id == 4 and np.array_equal(got_det.corners_px, det.corners_px)
    got_pose = log.read("estimates")[0].value
    assert isinstance(got_pose, PoseEstimate) and got_pose.marker_ids == (1, 2)
    assert np.array_equal(got_pose.t_pad_cam_m, pose.t_pad_cam_m)
    assert np.array_equal(got_pose.covariance, pose.covariance)
    got_state = log.read("filter")[0].value
    assert got_state.yaw_pad_rad is None  # NaN is written as null
    assert got_state.marker_ids == (1, 2) and got_state.valid
    assert log.read("commands") == [Record(0.5, {"msg": "LANDING_TARGET", "x_m": 0.1})]
    assert log.read("status")[0].value.latency_ms == 12.5
    frames = list(log.frames())
    assert [f.index for f in frames] == list(range(5))
    for f in frames:
        expected = grey(f.index) if f.index % 2 == 0 else \
            cv2.merge([grey(f.index), grey(f.index + 9), grey(f.index + 7)])
        assert f.image.dtype == np.uint8 and np.array_equal(f.image, expected)  # lossless
        assert f.t_capture_s == pytest.approx(0.1 * f.index, abs=0)
        assert np.array_equal(f.truth["markers"][7], np.ones((4, 2)) * f.index)
    assert set(log.streams()) == {"events", "detections", "estimates", "filter", "commands",
                                  "status", "truth"}


def test_every_line_is_strict_json_with_its_time(tmp_path):
    with Recorder(tmp_path / "run") as rec:
        rec.record("telemetry", 1.25, {"v": np.array([np.inf, 1.0]), "n": np.int64(3)})
    (line,) = (tmp_path / "run" / "telemetry.jsonl").read_text().splitlines()

    def refuse(token):
        raise AssertionError(f"non-standard JSON token {token}")

    assert json.loads(line, parse_constant=refuse) == {"t_s": 1.25,
                                                       "value": {"v": [None, 1.0], "n": 3}}


def test_jpeg_frames_are_smaller_and_close(tmp_path):
    image = cv2.GaussianBlur(grey(0, (120, 160)), (0, 0), 2)
    with Recorder(tmp_path / "run", frame_format="jpg") as rec:
        rec.frame(Frame(image, 0.0, 0))
    (frame,) = Log(tmp_path / "run").frames()
    assert (tmp_path / "run" / "frames" / "000000.jpg").is_file()
    assert np.abs(frame.image.astype(int) - image).mean() < 2.0


def test_a_full_queue_drops_frames_without_waiting(tmp_path, monkeypatch):
    entered, release = threading.Event(), threading.Event()
    real = cv2.imencode

    def slow(*args, **kwargs):
        entered.set()
        release.wait(10)
        return real(*args, **kwargs)

    monkeypatch.setattr(cv2, "imencode", slow)
    rec = Recorder(tmp_path / "run", queue_frames=1)
    rec.frame(Frame(grey(0), 0.0, 0))
    assert entered.wait(10)  # the writer holds frame 0; the queue has room for one more
    for i in range(1, 5):
        rec.frame(Frame(grey(i), 0.1 * i, i))  # would hang here if frame() blocked
    assert rec.frames_dropped == 3
    release.set()
    rec.close()
    entries = Log(tmp_path / "run").frame_entries()
    assert [(e.index, e.path is not None, e.dropped) for e in entries] == [
        (0, True, None), (1, True, None), (2, False, "writer queue full"),
        (3, False, "writer queue full"), (4, False, "writer queue full")]
    assert json.loads((tmp_path / "run" / "end.json").read_text())["frames_dropped"] == 3


def test_a_write_failure_in_flight_warns_once_and_goes_on(tmp_path):
    rec = Recorder(tmp_path / "run")
    rec.record("telemetry", 0.0, {"a": 1})

    def full(_text):
        raise OSError(28, "No space left on device")

    rec._files["telemetry"].write = full
    with pytest.warns(RuntimeWarning, match="No space left on device"):
        rec.record("telemetry", 0.1, {"a": 2})
        rec.record("telemetry", 0.2, {"a": 3})
    rec.record("estimates", 0.3, {"b": 1})  # other streams still work
    rec.close()
    assert len(rec.errors) == 1
    log = Log(tmp_path / "run")
    assert [r.value for r in log.read("telemetry")] == [{"a": 1}]
    assert [r.value for r in log.read("estimates")] == [{"b": 1}]


def test_unwritable_items_and_bad_stream_names_are_skipped_with_a_warning(tmp_path):
    with Recorder(tmp_path / "run") as rec:
        with pytest.warns(RuntimeWarning, match="cannot write object as JSON"):
            rec.record("telemetry", 0.0, {"x": object()})
        with pytest.warns(RuntimeWarning, match="stream name"):
            rec.record("../etc", 0.0, {})
        with pytest.warns(RuntimeWarning, match="stream name"):
            rec.record("frames", 0.0, {})
        rec.record("telemetry", 0.1, {"x": 1})
    assert [r.value for r in Log(tmp_path / "run").read("telemetry")] == [{"x": 1}]
    assert sorted(p.name for p in (tmp_path / "run").iterdir()) == [
        "config.json", "end.json", "frames", "meta.json", "telemetry.jsonl"]


def test_an_existing_log_is_never_overwritten(tmp_path):
    Recorder(tmp_path / "run").close()
    before = (tmp_path / "run" / "meta.json").read_text()
    with pytest.raises(InputError, match="already holds files"):
        Recorder(tmp_path / "run")
    assert (tmp_path / "run" / "meta.json").read_text() == before
    (tmp_path / "file").write_text("x")
    with pytest.raises(InputError, match="not a directory"):
        Recorder(tmp_path / "file")
    with pytest.raises(InputError, match="cannot create"):
        Recorder(tmp_path / "file" / "run")
    with pytest.raises(InputError, match="png or jpg"):
        Recorder(tmp_path / "other", frame_format="tiff")
    assert not (tmp_path / "other").exists()


def test_default_log_dir_is_utc_time_and_unique(tmp_path):
    now = dt.datetime(2026, 12, 15, 20, 4, 5, tzinfo=dt.timezone(dt.timedelta(hours=1)))
    assert utc_stamp(now) == "2026-12-15T19-04-05Z"
    first = default_log_dir(tmp_path, now)
    assert first == tmp_path / "2026-12-15T19-04-05Z"
    Recorder(first).close()
    assert default_log_dir(tmp_path, now) == tmp_path / "2026-12-15T19-04-05Z-2"


def test_a_synthetic_cameras_truth_comes_back_with_its_frame(tmp_path):
    from vlcli.geometry import CameraPose
    from vlcli.synth.capture import SyntheticCamera
    from vlcli.synth.effects import Effects

    camera = load_camera("seed-002").scaled(320, 180)
    pose = CameraPose(np.diag([1.0, -1.0, -1.0]), np.array([0.05, -0.1, 2.0]))
    image, truth = SyntheticCamera(camera, resolve_pad("aruco-8")).capture(
        pose, Effects.none(), np.random.default_rng(0))
    with Recorder(tmp_path / "run") as rec:
        rec.frame(Frame(image, 4.0, 9, truth={**truth.as_dict(), "pad_yaw_deg": 30.0}))
    (frame,) = Log(tmp_path / "run").frames()
    assert frame.index == 9 and np.array_equal(frame.image, image)
    assert np.array_equal(frame.truth["t_pad_cam_m"], pose.t_pad_cam_m)
    assert np.array_equal(frame.truth["R_pad_cam"], pose.R_pad_cam)
    assert np.array_equal(frame.truth["corner_ids"], truth.corner_ids)
    assert frame.truth["markers"].keys() == {m.marker.id for m in truth.markers} != set()
    for m in truth.markers:
        assert np.array_equal(frame.truth["markers"][m.marker.id], m.corners_px)
    assert frame.truth["pad_yaw_deg"] == 30.0


def test_a_refused_start_leaves_nothing_behind(tmp_path):
    with pytest.raises(TypeError):
        Recorder(tmp_path / "runs" / "one", config={"x": object()})
    assert list((tmp_path / "runs").iterdir()) == []
    (tmp_path / "empty").mkdir()
    with pytest.raises(TypeError):
        Recorder(tmp_path / "empty", config={"x": object()})
    assert (tmp_path / "empty").is_dir() and list((tmp_path / "empty").iterdir()) == []


def test_models_known_later_are_written_later(tmp_path):
    pad, camera = resolve_pad("aruco-8"), load_camera("generic-720p")
    with Recorder(tmp_path / "run") as rec:
        rec.write_models(pad=pad, camera=camera)
    log = Log(tmp_path / "run")
    assert log.pad().markers == pad.markers and np.array_equal(log.camera().K, camera.K)


def test_truth_is_written_once_per_frame_though_the_runner_also_records_it(tmp_path):
    # the runner hands each frame to the sinks and records its truth as a stream too: the
    # recorder keeps the frame's copy (it carries the frame index) and not a second one
    log_dir = tmp_path / "run"
    with Recorder(log_dir, config={}, sim=True) as rec:
        for i in range(3):
            truth = {"pad_yaw_deg": float(i)}
            rec.frame(Frame(np.zeros((8, 8), np.uint8), 0.1 * i, i, truth=truth))
            rec.record("truth", 0.1 * i, truth)
    lines = (log_dir / "truth.jsonl").read_text().splitlines()
    assert [json.loads(line)["value"]["frame"] for line in lines] == [0, 1, 2]
