"""The recorder under a real `vl land --sim` landing, killed with SIGKILL mid-descent."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from vlcli.land.events import Event
from vlcli.land.log import Log
from vlcli.types import TargetState

pytest.importorskip("vlcli.land.sim_run", reason="the `vl land --sim` loop is not merged yet")

SCRIPT = Path(__file__).with_name("land_sim_until_killed.py")


def test_a_landing_killed_mid_descent_reads_back(tmp_path):
    log_dir = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, str(SCRIPT), str(log_dir)],
                            stdout=subprocess.DEVNULL)
    events, index = log_dir / "events.jsonl", log_dir / "frames.jsonl"

    def descending_for(frames: int) -> bool:
        return events.is_file() and b'"state":"descend"' in events.read_bytes() \
            and index.is_file() and index.read_bytes().count(b"\n") >= frames

    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None and not descending_for(25):
            time.sleep(0.02)
        assert proc.poll() is None, "the landing ended before its descent could be cut"
        os.kill(proc.pid, signal.SIGKILL)
        assert proc.wait(10) == -signal.SIGKILL
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()

    log = Log(log_dir)
    assert not log.complete and log.sim
    assert all("did not finish cleanly" in p or "cut short" in p for p in log.problems)
    states = [e.state for e in log.events() if isinstance(e, Event) and e.kind == "state"]
    assert "descend" in states and "landed" not in states
    filtered = [r.value for r in log.read("filter")]
    assert filtered and all(isinstance(s, TargetState) for s in filtered)
    frames = list(log.frames())
    assert len(frames) >= 25
    truth = log.truth_by_frame()
    for frame in frames[-5:]:
        assert frame.image.shape == (720, 1280)
        assert frame.truth and np.array_equal(frame.truth["p_ned_m"], truth[frame.index]["p_ned_m"])
    # the height the truth gives falls during the descent
    heights = [-(f.truth["p_ned_m"][2] - f.truth["pad_ned_m"][2]) for f in frames]
    assert heights[-1] < max(heights) - 0.2
