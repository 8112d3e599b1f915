"""--web-control's ABORT during a `vl land --sim` flight: with the token, vl stops commanding
and the vehicle holds (the pilot's abort, vlcli/land/stop.py); without it or with a wrong one
the request is refused, logged, and the flight lands; without --web-control there is no
endpoint at all."""

import json
import socket
import struct

from support.web_flight import fly_with_web, get, wait_state
from vlcli.land.interrupt import Aborted
from vlcli.land.log import Log


def test_refused_without_the_token_or_with_a_wrong_one_then_aborts_and_holds_with_it(tmp_path):
    def client(url, token):
        wait_state(url, ("descend",))
        refused = [get(url + "abort", data=b""),
                   get(url + "abort", data=b"", headers={"X-VL-Token": token[:-1] + "x"}),
                   get(url + "abort", data=json.dumps({"token": "guess"}).encode(),
                       headers={"Content-Type": "application/json"}),
                   get(url + "abort", data=b"token=", headers={
                       "Content-Type": "application/x-www-form-urlencoded"})]
        # nothing happened: the landing goes on into its final metre
        state = wait_state(url, ("final", "landed", "released"))
        taken = get(url + "abort", data=b"", headers={"X-VL-Token": token})
        again = get(url + "abort", data=b"", headers={"X-VL-Token": token})
        return refused, state, taken, again

    ended, events, notices, (refused, state, taken, again) = fly_with_web(tmp_path, client,
                                                                         control=True)
    assert [status for status, _ in refused] == [403, 403, 403, 403]
    assert [json.loads(body)["reason"] for _, body in refused] == [
        "refused: no token", "refused: wrong token", "refused: wrong token",
        "refused: no token"]
    assert state["state"] == "final" and state["web"]["refused"] == 4
    refusals = [n for n in notices if "refused" in n]
    assert len(refusals) == 4 and all(n.endswith("nothing was done") for n in refusals)
    logged = [r.value["note"] for r in Log(tmp_path / "run").read("web")]
    assert sum("refused" in n for n in logged) == 4
    # the token: vl stops commanding and the vehicle holds, even in the final metre
    assert taken[0] == 202 and json.loads(taken[1])["aborted"] is True
    assert again[0] == 409 and json.loads(again[1])["aborted"] is False
    assert isinstance(ended, Aborted) and ended.exit_code == 1
    aborts = [e for e in events if e.kind == "abort"]
    assert len(aborts) == 1
    abort = aborts[0]
    assert abort.data["cause"] == "abort" and abort.previous == "final"
    assert abort.reason.startswith("ABORT from the web view (127.0.0.1)")
    assert "LOITER holds position" in abort.reason and abort.data["mode"] == "LOITER"
    after = events[events.index(abort) + 1:]
    assert [e.kind for e in after] == ["info", "summary"]
    assert after[0].reason == "the vehicle is in LOITER"
    summary = after[1].data
    assert summary["mode"] == "LOITER" and not summary["landed"]
    assert "landed" not in [e.state for e in events if e.kind == "state"]
    assert any("ABORT from 127.0.0.1: taken" in n for n in notices)
    log = Log(tmp_path / "run")
    assert log.end["stopped_by"] == {"cause": "abort", "reason": abort.reason}
    assert log.end["errors"] == []  # asked for: not an error
    commands = log.read("commands")
    assert commands and commands[-1].t_s <= abort.t_s  # nothing was sent after the stop


def test_without_web_control_there_is_no_endpoint(tmp_path):
    def client(url, token):
        state = wait_state(url, ("descend",))
        page = get(url)[1].decode()
        leave_mid_stream(url)
        return state, page, get(url + "abort", data=b"", headers={"X-VL-Token": "x"}), \
            get(url + "abort")

    ended, events, notices, (state, page, post, plain) = fly_with_web(tmp_path, client)
    assert token_free(notices)
    # a client that left mid-stream is a note; the flight goes on (it lands, below)
    assert any(n.startswith("web: 127.0.0.1 left the stream after") for n in notices), notices
    assert state["web"]["control"] is False and "const CONTROL = false;" in page
    assert post[0] == 404 and plain[0] == 404
    assert isinstance(ended, dict) and ended["landed"]
    assert not [e for e in events if e.kind == "abort"]


def leave_mid_stream(url):
    """Reads two images of the stream, then resets the connection."""
    host, port = url.split("/")[2].split(":")
    sock = socket.create_connection((host, int(port)))
    sock.sendall(b"GET /stream.mjpg HTTP/1.1\r\nHost: x\r\n\r\n")
    got = b""
    while got.count(b"Content-Type: image/jpeg") < 2:
        got += sock.recv(65536)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
    sock.close()


def token_free(notices):
    return notices and not any("token" in n.lower() for n in notices)
