"""A short ``vl land --sim --web`` flight in this process with a client thread beside it:
the client is started once the web view has said its address (and token), and runs
``client(url, token)`` while the flight goes on in the calling thread."""

from __future__ import annotations

import json
import threading
import time
import urllib.error
import urllib.request

from vlcli.errors import VlError
from vlcli.land.events import NullSink
from vlcli.land.request import LandRequest, land

SMALL_SIM = ["camera.width_px=640", "camera.height_px=360"]


class Events(NullSink):
    def __init__(self):
        self.events = []

    def event(self, event):
        self.events.append(event)


def fly_with_web(tmp_path, client, *, control=False, speedup="max", start_height_m=3.0,
                 web="127.0.0.1:0"):
    """-> (summary or the VlError that ended the run, events, notices, the client's result)."""
    notices, events, out = [], Events(), {}
    said = {}

    def run_client():
        try:
            out["result"] = client(said["url"], said.get("token"))
        except BaseException as exc:  # noqa: BLE001 - handed to the test
            out["error"] = exc

    thread = threading.Thread(target=run_client, daemon=True)

    def notice(line):
        notices.append(line)
        if line.startswith("web view: http"):
            said["url"] = line.split()[2]
            if not control:
                thread.start()
        elif "ABORT token" in line:
            said["token"] = line.split()[4]
            thread.start()

    request = LandRequest(sim=True, set_=SMALL_SIM, speedup=speedup,
                          start_height_m=start_height_m, log_dir=tmp_path / "run", web=web,
                          web_control=control)
    try:
        ended = land(request, lambda recorder: events, notice=notice)
    except VlError as exc:
        ended = exc
    thread.join(timeout=60)
    if "error" in out:
        raise out["error"]
    return ended, events.events, notices, out.get("result")


def get(url, data=None, headers=None, timeout=5.0):
    """(status, body) of a GET (or a POST with ``data``)."""
    req = urllib.request.Request(url, data=data, headers=headers or {},
                                 method="POST" if data is not None else "GET")
    try:
        with urllib.request.urlopen(req, timeout=timeout) as r:
            return r.status, r.read()
    except urllib.error.HTTPError as exc:
        return exc.code, exc.read()


def wait_state(url, states, timeout_s=60.0):
    """The /state snapshot once its state is one of ``states``."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        status, body = get(url + "state")
        state = json.loads(body)
        if state["state"] in states:
            return state
        time.sleep(0.02)
    raise AssertionError(f"the web view never showed {states}")
