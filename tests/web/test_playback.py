"""`vl replay LOG --serve`: a recorded flight played into the live view at its pace (here
50 times it), the page's /state and stream following it; bad input is one line."""

import json
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from typer.testing import CliRunner

from support.web_flight import get
from vlcli.cli import app
from vlcli.land.events import Event, Status
from vlcli.land.recorder import Recorder
from vlcli.pad.resolve import resolve_pad
from vlcli.types import Frame, TargetState
from vlcli.web.playback import timeline
from vlcli.land.log import Log

FRAMES = 40  # 10 Hz: 4 s of flight


@pytest.fixture
def recorded(tmp_path):
    """A log as `vl land` writes one: frames, the filter's states, events, status."""
    path = tmp_path / "run"
    y, x = np.mgrid[:120, :160]
    with Recorder(path, pad=resolve_pad("aruco-8"), frame_format="png") as rec:
        rec.event(Event(0.0, "state", "connected", state="connect"))
        rec.event(Event(0.5, "state", "searching", state="search", previous="handover"))
        for i in range(FRAMES):
            t = 1.0 + i / 10
            rec.frame(Frame(((x + 4 * i) % 64 * 4).astype(np.uint8), t, i + 1))
            rec.record("detections", t, [])
            rec.record("filter", t, TargetState(t, np.array([1.0 - i / FRAMES, 0.5, 3.0]),
                                                np.zeros(3), np.eye(6) * 1e-4, 0.0, 0.0, True))
            rec.status(Status(t, "descend", mode="LAND", armed=True))
            if i == 2:
                rec.event(Event(t, "state", "over the pad", state="descend",
                                previous="search"))
        rec.event(Event(5.0, "state", "touchdown", state="landed", previous="descend"))
        rec.event(Event(0.0, "summary", "landed", data={"landed": True}))
    return path


def test_the_timeline_is_the_loops_order(recorded):
    items = list(timeline(Log(recorded)))
    kinds = [k for _, _, k, _ in items]
    assert kinds.count("frame") == FRAMES and kinds.count("filter") == FRAMES
    first = kinds.index("frame")
    assert kinds[first:first + 3] == ["frame", "detections", "filter"]  # as the loop gave them
    assert [t for t, *_ in items] == sorted(t for t, *_ in items)
    assert kinds[-1] == "event" and items[-1][3].kind == "summary"  # last, though at t 0


def test_replay_serve_plays_the_flight_into_the_page(recorded, tmp_path):
    proc = subprocess.Popen([sys.executable, "-m", "vlcli", "replay", str(recorded), "--serve",
                             "127.0.0.1:0", "--serve-speed", "8"], stderr=subprocess.PIPE,
                            stdout=subprocess.PIPE, text=True, cwd=tmp_path)
    try:
        url = next(line.split()[2] for line in proc.stderr if line.startswith("web view: http"))
        seen, image = set(), None
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            state = json.loads(get(url + "state")[1])
            seen.add(state["state"])
            if image is None and state["frames"]:
                status, body = get_stream_image(url)
                image = body
            if state["ended"]:
                break
            time.sleep(0.05)
        said = proc.stderr.readline()
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert state["ended"] and state["frames"] == FRAMES
    assert [e["state"] for e in state["history"]] == ["connect", "search", "descend", "landed"]
    assert state["state"] == "landed" and state["summary"] == {"landed": True}
    assert len(seen) >= 2  # it was followed as it played, not all at once
    assert state["path"][0][1:] == pytest.approx([-1.0, -0.5, -3.0])
    assert state["touchdown"]["north_m"] == pytest.approx(-1.0 + (FRAMES - 1) / FRAMES, abs=0.03)
    import cv2

    decoded = cv2.imdecode(np.frombuffer(image, np.uint8), cv2.IMREAD_COLOR)
    assert decoded.shape == (120, 160, 3) and decoded.std() > 10
    assert said.startswith(f"web view: the flight has been played ({FRAMES} frames)")
    assert proc.returncode == 0


def get_stream_image(url):
    """The first image of the stream."""
    import urllib.request

    with urllib.request.urlopen(url + "stream.mjpg", timeout=10) as r:
        data = b""
        while b"\xff\xd9" not in data[data.find(b"\xff\xd8"):]:
            data += r.read1(65536)
    start = data.index(b"\xff\xd8")
    return 200, data[start:data.index(b"\xff\xd9", start) + 2]


@pytest.mark.parametrize("args, says", [
    (["--serve", "99999"], "--serve: '99999': the port is not a number"),
    (["--serve", "8080", "--serve-speed", "0"], "--serve-speed: 0.0 is not a speed above 0"),
    (["--serve", "8080", "--serve-speed", "nan"], "--serve-speed: nan is not a speed above 0"),
])
def test_bad_serve_input_is_one_line(recorded, args, says):
    result = CliRunner().invoke(app, ["replay", str(recorded), *args])
    assert result.exit_code == 2, result.output
    errors = [line for line in result.output.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and errors[0].startswith("error: " + says), result.output


def test_serving_what_is_not_a_log_is_one_line(tmp_path):
    result = CliRunner().invoke(app, ["replay", str(tmp_path), "--serve", "8080"])
    assert result.exit_code == 2
    assert "not a vl log directory" in result.output and "Traceback" not in result.output
