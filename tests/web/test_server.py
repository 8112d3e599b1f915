"""The web view's server without a flight (frames fed as the loop feeds them), and its bad
input through `vl land`: one `error:` line before anything flies."""

import json
import socket
import struct
import threading
import time
import urllib.error
import urllib.request

import numpy as np
import pytest
from typer.testing import CliRunner

from vlcli.cli import app
from vlcli.errors import InputError
from vlcli.land.events import Event, Status
from vlcli.types import Frame, TargetState
from vlcli.web.server import WebServer, parse_bind
from vlcli.web.view import LiveView


@pytest.mark.parametrize("text, bind", [
    ("8080", ("127.0.0.1", 8080)), ("0", ("127.0.0.1", 0)),
    ("0.0.0.0:8080", ("0.0.0.0", 8080)), ("localhost:9000", ("localhost", 9000)),
    ("[::1]:9000", ("::1", 9000)),
])
def test_bind_parsing(text, bind):
    assert parse_bind(text) == bind


@pytest.mark.parametrize("text, says", [
    ("http", "the port is not a number"), ("70000", "the port is not a number"),
    ("host:", "the port is not a number"), (":8080", "no host before"),
    ("::1:8080", "an IPv6 host goes in brackets"), ("[::1]8080", "expected [IPV6]:PORT"),
    ("-1", "the port is not a number"),
])
def test_bad_binds_are_refused(text, says):
    with pytest.raises(InputError, match=says.replace("[", r"\[")):
        parse_bind(text)


@pytest.fixture
def busy_port():
    sock = socket.socket()
    sock.bind(("127.0.0.1", 0))
    sock.listen(1)
    yield sock.getsockname()[1]
    sock.close()


@pytest.fixture(autouse=True)
def _logs_in_tmp(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # the default log directory runs/<UTC time>/ goes there


@pytest.mark.parametrize("args, says", [
    (["--web", "99999"], "--web: '99999': the port is not a number in 0..65535"),
    (["--web", "no-such-host.invalid:8080"], "--web: cannot listen on 'no-such-host.invalid': "
     "not an address or a known host name"),
    (["--web", "192.0.2.1:8080"], "--web: 192.0.2.1 is not an address of this machine"),
    (["--web-control"], "--web-control: --web-control needs --web [HOST:]PORT"),
    (["--web", "BUSY"], "--web: port BUSY on 127.0.0.1 is in use"),
])
def test_bad_web_input_is_one_line_before_anything_flies(tmp_path, busy_port, args, says):
    args = [a.replace("BUSY", str(busy_port)) for a in args]
    result = CliRunner().invoke(app, ["land", "--sim", *args])
    assert result.exit_code == 2, result.output
    errors = [line for line in result.output.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and "Traceback" not in result.output
    assert errors[0].startswith("error: " + says.replace("BUSY", str(busy_port))), errors[0]
    assert not (tmp_path / "runs").exists()  # nothing was written


def _state(t_s):
    return TargetState(t_s, np.array([0.5, -0.2, 3.0]), np.zeros(3), np.eye(6) * 1e-4, 0.0,
                       0.0, True)


def _feed(view, stop, rate_hz=100.0, size=(360, 640)):
    """Frames as the runner gives them: frame, then what the pipeline found."""
    y, x = np.mgrid[:size[0], :size[1]]
    image = ((x // 40 + y // 40) % 2 * 200 + 20).astype(np.uint8)  # a checkerboard
    n = 0
    while not stop.is_set():
        n += 1
        t = n / rate_hz
        view.frame(Frame(np.roll(image, n, axis=1), t, n))
        view.record("detections", t, [])
        view.record("filter", t, _state(t))
        if n % 20 == 0:
            view.status(Status(t, "descend", mode="LAND", armed=True))
        time.sleep(1 / rate_hz)


def _images(data: bytes) -> int:
    return data.count(b"--vlframe\r\nContent-Type: image/jpeg")


def test_a_slow_client_skips_images_and_one_that_leaves_is_a_note(tmp_path):
    view, notes = LiveView(), []
    server = WebServer(view, "127.0.0.1:0", max_fps=50.0, notice=notes.append).start()
    stop = threading.Event()
    feeder = threading.Thread(target=_feed, args=(view, stop), daemon=True)
    feeder.start()
    url = f"http://127.0.0.1:{server.port}/"
    try:
        slow = socket.socket()
        slow.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        slow.connect(("127.0.0.1", server.port))
        slow.sendall(b"GET /stream.mjpg HTTP/1.1\r\nHost: x\r\n\r\n")
        slow_got, reading = [], threading.Event()

        def read_slowly():  # 2 KB every 20 ms: 100 KB/s, a few images a second at most
            while not reading.is_set():
                slow_got.append(slow.recv(2048))
                time.sleep(0.02)

        slow_reader = threading.Thread(target=read_slowly, daemon=True)
        slow_reader.start()
        leaving = socket.create_connection(("127.0.0.1", server.port))
        leaving.sendall(b"GET /stream.mjpg HTTP/1.1\r\nHost: x\r\n\r\n")
        got = b""
        while _images(got) < 3:
            got += leaving.recv(65536)
        leaving.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
        leaving.close()  # a reset mid-stream
        fast, t0 = b"", time.monotonic()
        with urllib.request.urlopen(url + "stream.mjpg", timeout=5) as r:
            while time.monotonic() - t0 < 2.0:
                fast += r.read1(65536)
        state = json.loads(urllib.request.urlopen(url + "state", timeout=5).read())
        reading.set()
        slow_reader.join()
        slow.close()
    finally:
        stop.set()
        feeder.join()
        server.close()
    assert _images(fast) >= 20  # the fast reader is served at the stream's rate
    assert _images(b"".join(slow_got)) < _images(fast) / 2  # the slow one got fewer...
    assert state["web"]["images_skipped"] > 0  # ...skipping the images it had no room for
    assert any("left the stream after" in n for n in notes), notes
    assert state["state"] == "descend" and state["frames"] > 100 and len(state["path"]) > 5
    assert state["path"][-1][1:] == pytest.approx([-0.5, 0.2, -3.0])  # the vehicle from the pad
    assert view.errors == 0


def test_the_view_never_raises_into_the_loop():
    view = LiveView()
    view.record("filter", 1.0, object())  # no frame yet: ignored
    view.frame(Frame(np.zeros((4, 4), np.uint8), 1.0, 1))
    view.record("filter", 1.0, object())  # not a TargetState: counted, not raised
    view.event(Event(1.0, "state", "landed", state="landed", previous="final"))
    assert view.errors == 1
    assert view.snapshot()["history"][0]["state"] == "landed"


def test_a_failure_in_the_server_is_a_note_and_the_next_request_is_served(monkeypatch):
    view, notes = LiveView(), []
    server = WebServer(view, "127.0.0.1:0", notice=notes.append).start()
    url = f"http://127.0.0.1:{server.port}/"
    try:
        snapshot = view.snapshot
        monkeypatch.setattr(view, "snapshot", lambda: {"bad": float("nan")})  # not JSON
        with pytest.raises(urllib.error.HTTPError) as failed:
            urllib.request.urlopen(url + "state", timeout=5)
        assert failed.value.code == 500
        monkeypatch.setattr(view, "snapshot", snapshot)
        state = json.loads(urllib.request.urlopen(url + "state", timeout=5).read())
        # a frame the stream cannot draw: a note, once; the server goes on
        view.frame(Frame(np.zeros(5, np.uint8), 1.0, 7))
        view.record("filter", 1.0, _state(1.0))
        with urllib.request.urlopen(url + "stream.mjpg", timeout=5) as r:
            deadline = time.monotonic() + 5
            while time.monotonic() < deadline and not any("cannot draw" in n for n in notes):
                time.sleep(0.05)
            r.close()
        page = urllib.request.urlopen(url, timeout=5).read().decode()
    finally:
        server.close()
    assert state["state"] == "connecting" and "const CONTROL = false;" in page
    assert any(n.startswith("/state cannot be written: ValueError") for n in notes), notes
    assert any(n.startswith("the stream cannot draw frame 7") for n in notes), notes
