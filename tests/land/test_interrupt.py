"""Ctrl-C and SIGTERM in flight do what a pilot's abort does (vlcli/land/interrupt.py): in
`vl land --sim`, at a given frame of each phase, then for real from outside the process."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from support.faulty_plugins import PHASE_FRAME, SMALL, land_cli, stop_events
from vlcli.land.log import Log


@pytest.mark.parametrize("phase, how, args, code, mode", [
    ("search", "SIGINT", [], 130, "LOITER"),
    ("descend", "SIGTERM", [], 143, "LOITER"),
    ("final", "SIGINT", [], 130, "LOITER"),  # the pilot's abort holds, even in the final metre
    # servo's descent: frames 25-88; PX4's precland descent: frames 25-133
    ("descend", "SIGINT", ["--strategy", "servo"], 130, "LOITER"),
    ("descend", "SIGINT", ["--autopilot", "px4"], 130, "AUTO.LOITER"),
])
def test_a_signal_stops_commanding_and_holds(tmp_path, monkeypatch, phase, how, args, code,
                                             mode):
    at = 60 if args else PHASE_FRAME[phase]
    result, log = land_cli(tmp_path, monkeypatch, at, how, *args)
    assert result.exit_code == code, result.output
    assert "Traceback" not in result.output
    abort, after = stop_events(log)
    assert abort.previous == phase and abort.data == {
        "cause": "signal", "signal": how, "phase": phase, "mode": mode}
    assert abort.reason.startswith(how) and f"{mode} holds position" in abort.reason
    assert [e.kind for e in after] == ["info", "summary"]
    assert after[0].reason == f"the vehicle is in {mode}"
    assert after[1].data["mode"] == mode and not after[1].data["landed"]
    # said on the console: the event, then one line
    assert f"abort: {how}" in result.output
    assert f"error: stopped by {how}" in result.output.splitlines()[-1]
    assert log.end["stopped_by"] == {"cause": "signal", "reason": abort.reason}
    assert log.end["errors"] == []
    # nothing went out after the stop: every command was logged before it
    commands = log.read("commands")
    assert commands and commands[-1].t_s <= abort.t_s
    if "servo" in args:  # GUIDED's last setpoint was a descent; LOITER flies none of it
        assert commands[-1].value.kind == "velocity" and commands[-1].value.velocity_ned_mps[2] > 0


SCRIPT = ["-m", "vlcli", "land", "--sim", *SMALL]
TWICE = Path(__file__).with_name("land_sim_ctrl_c_twice.py")


def _start(tmp_path):
    log_dir = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, *SCRIPT, "--json", "--log-dir", str(log_dir)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=tmp_path)
    events = log_dir / "events.jsonl"
    deadline = time.monotonic() + 180
    while time.monotonic() < deadline and proc.poll() is None:
        if events.is_file() and b'"state":"descend"' in events.read_bytes():
            return proc, log_dir
        time.sleep(0.02)
    proc.kill()
    pytest.fail("the landing never reached its descent")


def test_ctrl_c_from_outside_mid_descent(tmp_path):
    proc, log_dir = _start(tmp_path)
    try:
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    lines = [json.loads(line) for line in out.splitlines()]
    abort = next(e for e in lines if e["event"] == "abort")
    assert abort["signal"] == "SIGINT" and abort["previous"] == "descend"
    assert lines[-1]["event"] == "summary" and lines[-1]["mode"] == "LOITER"
    assert err.decode().strip().splitlines()[-1].startswith("error: stopped by SIGINT")
    log = Log(log_dir)
    assert log.complete and log.end["stopped_by"]["cause"] == "signal"


def test_a_second_ctrl_c_exits_at_once(tmp_path):
    """The second SIGINT comes while vl is stopping (on its abort event): exit at once,
    130, without waiting for the hold or closing the log (which reads back as cut short)."""
    log_dir = tmp_path / "run"
    proc = subprocess.run([sys.executable, str(TWICE), str(log_dir)], capture_output=True,
                          timeout=300)
    assert proc.returncode == 130, proc.stderr
    assert proc.stderr.decode().strip().splitlines()[-1] == "SIGINT again: exiting at once"
    log = Log(log_dir)
    assert not log.complete
    assert log.events()[-1].kind == "abort" and log.events()[-1].data["signal"] == "SIGINT"


def test_a_signal_before_anything_flies_ends_at_once_and_the_log_says_so(tmp_path,
                                                                       monkeypatch):
    """SIGTERM while preflight reads the parameters: nothing was commanded, nothing is
    switched, the run ends (143) and its log's last event says why."""
    from typer.testing import CliRunner

    from vlcli.cli import app
    from vlcli.land import runner

    read = runner.read_params

    def read_and_get_killed(*args, **kwargs):
        os.kill(os.getpid(), signal.SIGTERM)
        return read(*args, **kwargs)

    monkeypatch.setattr(runner, "read_params", read_and_get_killed)
    log_dir = tmp_path / "run"
    result = CliRunner().invoke(app, ["land", "--sim", *SMALL, "--log-dir", str(log_dir)])
    assert result.exit_code == 143, result.output
    assert result.output.splitlines()[-1] == "error: stopped by SIGTERM"
    log = Log(log_dir)
    last = log.events()[-1]
    assert last.kind == "abort" and last.data["cause"] == "signal"
    assert log.end["stopped_by"] == {"cause": "signal", "reason": "stopped by SIGTERM"}
    assert not any(e.reason.startswith("arming") for e in log.events())
