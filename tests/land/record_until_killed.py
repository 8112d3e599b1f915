"""A stand-in flight for the kill test: records synthetic frames and streams until killed.

``python record_until_killed.py LOG_DIR`` prints ``ready`` once 20 frames are recorded, then
goes on until the test sends SIGKILL. The data are functions of the frame index, so the test
knows exactly what each line must hold."""

from __future__ import annotations

import sys
import time

import numpy as np

from vlcli.land.events import Event, Status
from vlcli.types import Frame, PoseEstimate, TargetState

PERIOD_S = 0.01


def image(i: int) -> np.ndarray:
    rng = np.random.default_rng(i)
    shape = (48, 64, 3) if i % 2 else (48, 64)
    return rng.integers(0, 256, shape, dtype=np.uint8)


def truth(i: int) -> dict:
    return {"t_pad_cam_m": np.array([0.1 * i, -0.2, 5.0 - 0.01 * i]),
            "markers": {3: np.arange(8, dtype=float).reshape(4, 2) + i}}


def pose(i: int) -> PoseEstimate:
    rng = np.random.default_rng(1000 + i)
    cov = rng.normal(size=(6, 6))
    return PoseEstimate(np.eye(3), rng.normal(size=3), cov @ cov.T, (1, 3, i % 7), 0.1 + i / 3,
                        "joint")


def state(i: int) -> TargetState:
    rng = np.random.default_rng(2000 + i)
    return TargetState(i * PERIOD_S, rng.normal(size=3), rng.normal(size=3), np.eye(6) * i,
                       None if i % 3 else 0.5, 0.01 * (i % 4), bool(i % 5), marker_ids=(i,))


def main(log_dir: str) -> None:
    from vlcli.camera.file import load_camera
    from vlcli.land.recorder import Recorder
    from vlcli.pad.resolve import resolve_pad

    rec = Recorder(log_dir, config={"source": "synthetic", "rate_hz": 1 / PERIOD_S},
                   pad=resolve_pad("aruco-8"), camera=load_camera("seed-002"), sim=True)
    previous = None
    for i in range(10**9):
        t = i * PERIOD_S
        rec.frame(Frame(image(i), t, i, truth=truth(i)))
        rec.record("telemetry", t, {"frame": i, "alt_m": 5.0 - 0.01 * i})
        rec.record("estimates", t, pose(i))
        rec.record("filter", t, state(i))
        if i % 10 == 0:
            new = f"phase{i // 10}"
            rec.event(Event(t, "state", f"frame {i}", state=new, previous=previous))
            previous = new
            rec.status(Status(t, new, camera_hz=100.0, marker_ids=(1, 3)))
        if i == 20:
            print("ready", flush=True)
        time.sleep(0.002)


if __name__ == "__main__":
    main(sys.argv[1])
