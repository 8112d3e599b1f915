"""How fast `vl replay` goes: a 60 s 1280x720 flight (30 fps, 1800 frames) replayed with every
output (CSV, JSON lines, plots, annotated video, report.html), against the bare pipeline
(``Pipeline.process`` on the same frames, already decoded, one process) in the same run.

The flight is a vl log written by the recorder: seed 002's camera over the aruco-8 pad,
descending from 6 m to 0.6 m while it rocks (roll, pitch, yaw), with the truth and the attitude
each frame's pipeline got. Prints the replay's real-time factor and its time over the bare
pipeline's. Run: ``python bench/replay.py`` (``--seconds 20`` for a shorter flight).
"""

from __future__ import annotations

import argparse
import math
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

from vlcli.camera.file import load_camera
from vlcli.frames import CameraMount, PadPlacement, camera_pose_in_pad
from vlcli.geometry import matrix_from_rpy
from vlcli.land.log import Log
from vlcli.pipeline.pipeline import Pipeline
from vlcli.land.recorder import Recorder
from vlcli.mavlink.telemetry import Attitude
from vlcli.pad.resolve import resolve_pad
from vlcli.replay.session import ReplayOptions, run_replay
from vlcli.synth.capture import SyntheticCamera
from vlcli.synth.effects import Effects
from vlcli.types import Frame

FPS = 30.0


def record(log_dir: Path, seconds: float) -> None:
    camera = load_camera("seed-002")
    pad = resolve_pad("aruco-8")
    cam = SyntheticCamera(camera, pad)
    placement = PadPlacement()
    rec = Recorder(log_dir, config={"detector": "aruco", "estimator": "joint", "filter": "kf"},
                   pad=pad, camera=camera, sim=True, queue_frames=4096)
    try:
        for i in range(int(seconds * FPS)):
            t = 1.0 + i / FPS
            s = i / (seconds * FPS)
            roll = math.radians(4) * math.sin(2 * math.pi * 0.5 * t)
            pitch = math.radians(3) * math.sin(2 * math.pi * 0.31 * t + 1)
            yaw = math.radians(20) * math.sin(2 * math.pi * 0.05 * t)
            R = matrix_from_rpy(roll, pitch, yaw)
            p = np.array([0.3 * math.sin(0.2 * t), 0.2 * math.cos(0.15 * t),
                          -(6.0 - 5.4 * s)])
            image, _ = cam.capture(camera_pose_in_pad(p, R, CameraMount(), placement),
                                   Effects.none())
            truth = {"p_ned_m": p, "pad_ned_m": placement.origin_ned_m, "pad_yaw_deg": 0.0}
            rec.frame(Frame(image, t, i, truth=truth))
            rec.record("inputs", t, {"frame": i, "attitude": Attitude(t, t, roll, pitch, yaw),
                                     "rangefinder_m": None})
    finally:
        rec.close()


def bare(log_dir: Path) -> tuple[float, int]:
    log = Log(log_dir)
    frames = list(log.frames())
    inputs = {r.value["frame"]: r.value["attitude"] for r in log.read("inputs")}
    pipeline = Pipeline.from_plugins(log.pad(), log.camera(), detector="aruco",
                                     estimator="joint", filter="kf")
    start = time.perf_counter()
    for f in frames:
        pipeline.process(f, inputs[f.index], None)
    return time.perf_counter() - start, len(frames)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--jobs", type=int, default=None)
    args = ap.parse_args()
    work = Path(tempfile.mkdtemp(prefix="vl-bench-replay-"))
    try:
        t0 = time.perf_counter()
        record(work / "log", args.seconds)
        print(f"recorded {args.seconds:g} s at 1280x720 in {time.perf_counter() - t0:.1f} s")
        bare_s, n = bare(work / "log")
        t0 = time.perf_counter()
        s = run_replay(work / "log", ReplayOptions(out=work / "out", jobs=args.jobs))
        replay_s = time.perf_counter() - t0
        p = next(iter(s["pipelines"].values()))
        print(f"frames {n}; bare pipeline {bare_s:.2f} s ({bare_s / n * 1000:.1f} ms a frame, "
              f"{args.seconds / bare_s:.2f}x real time)")
        print(f"vl replay with every output: {replay_s:.2f} s = {args.seconds / replay_s:.2f}x "
              f"real time, {replay_s / bare_s:.2f}x the bare pipeline's time "
              f"(detection + estimation {s['wall_s']:.2f} s of it incl. filter); "
              f"rmse {p.get('rmse_m')} m")
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
