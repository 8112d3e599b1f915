"""How fast `vl replay` goes: a 60 s 1280x720 flight (30 fps, 1800 frames) replayed with every
output (CSV, JSON lines, plots, annotated video, report.html), against the bare pipeline
(``Pipeline.process`` on the same frames, already decoded, one process) in the same run.

The flight is a vl log written by the recorder: seed 002's camera over the aruco-8 pad,
descending from 6 m to 0.6 m while it rocks (roll, pitch, yaw), with the truth and the attitude
each frame's pipeline got. Prints the replay's real-time factor and its time over the bare
pipeline's, and where the replay's time goes: the replay core (decoding, detection and
estimation in the worker processes, the filter in order; no output); with ``--out``, the replay
with the annotated video drawn beside it, and the other outputs (tables, plots, report.html)
after it.

Run: ``python bench/replay.py`` (``--seconds 20`` for a shorter flight; ``--log-dir DIR`` keeps
the recorded flight there and replays it again on the next run instead of recording it anew).
The flight is rendered in ``--jobs`` processes (setup, not measured).
"""

from __future__ import annotations

import argparse
import math
import multiprocessing
import os
import shutil
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from vlcli.camera.file import load_camera
from vlcli.frames import CameraMount, PadPlacement, camera_pose_in_pad
from vlcli.geometry import matrix_from_rpy
from vlcli.land.log import Log
from vlcli.pipeline.pipeline import Pipeline
from vlcli.land.recorder import Recorder
from vlcli.mavlink.telemetry import Attitude
from vlcli.pad.resolve import resolve_pad
from vlcli.replay.measure import default_jobs
from vlcli.replay.session import ReplayOptions, run_replay
from vlcli.synth.capture import SyntheticCamera
from vlcli.synth.effects import Effects
from vlcli.types import Frame

FPS = 30.0
RENDER_CHUNK = 30  # frames a render process takes at a time


def _flight(i: int, seconds: float):
    """Frame i's time, attitude (roll, pitch, yaw) and vehicle position (NED, pad at 0)."""
    t = 1.0 + i / FPS
    s = i / (seconds * FPS)
    roll = math.radians(4) * math.sin(2 * math.pi * 0.5 * t)
    pitch = math.radians(3) * math.sin(2 * math.pi * 0.31 * t + 1)
    yaw = math.radians(20) * math.sin(2 * math.pi * 0.05 * t)
    p = np.array([0.3 * math.sin(0.2 * t), 0.2 * math.cos(0.15 * t), -(6.0 - 5.4 * s)])
    return t, (roll, pitch, yaw), p


_CAM: dict = {}


def _render(indices: list[int], seconds: float) -> list[np.ndarray]:
    if "cam" not in _CAM:
        _CAM["cam"] = SyntheticCamera(load_camera("seed-002"), resolve_pad("aruco-8"))
    out = []
    for i in indices:
        _, (roll, pitch, yaw), p = _flight(i, seconds)
        pose = camera_pose_in_pad(p, matrix_from_rpy(roll, pitch, yaw), CameraMount(),
                                  PadPlacement())
        out.append(_CAM["cam"].capture(pose, Effects.none())[0])
    return out


def record(log_dir: Path, seconds: float, jobs: int = 1) -> None:
    camera = load_camera("seed-002")
    pad = resolve_pad("aruco-8")
    placement = PadPlacement()
    n = int(seconds * FPS)
    parts = [list(range(i, min(n, i + RENDER_CHUNK))) for i in range(0, n, RENDER_CHUNK)]
    rec = Recorder(log_dir, config={"detector": "aruco", "estimator": "joint", "filter": "kf"},
                   pad=pad, camera=camera, sim=True, queue_frames=4096)
    pool = None
    try:
        if jobs > 1:
            pool = ProcessPoolExecutor(jobs, mp_context=multiprocessing.get_context("spawn"))
            rendered = pool.map(_render, parts, [seconds] * len(parts))
        else:
            rendered = map(_render, parts, [seconds] * len(parts))
        for part, images in zip(parts, rendered):
            for i, image in zip(part, images):
                t, (roll, pitch, yaw), p = _flight(i, seconds)
                truth = {"p_ned_m": p, "pad_ned_m": placement.origin_ned_m, "pad_yaw_deg": 0.0}
                rec.frame(Frame(image, t, i, truth=truth))
                rec.record("inputs", t, {"frame": i, "attitude": Attitude(t, t, roll, pitch, yaw),
                                         "rangefinder_m": None})
    finally:
        if pool is not None:
            pool.shutdown(cancel_futures=True)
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


def timed(fn):
    start = time.perf_counter()
    value = fn()
    return time.perf_counter() - start, value


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--jobs", type=int, default=None)
    ap.add_argument("--log-dir", type=Path, default=None,
                    help="keep the recorded flight here (reused when it is already there)")
    args = ap.parse_args()
    work = Path(tempfile.mkdtemp(prefix="vl-bench-replay-"))
    log_dir = args.log_dir or work / "log"
    try:
        if args.log_dir is not None and (log_dir / "end.json").is_file():
            print(f"replaying the flight already recorded in {log_dir}")
        else:
            if log_dir.exists():
                shutil.rmtree(log_dir)
            took, _ = timed(lambda: record(log_dir, args.seconds, args.jobs or default_jobs()))
            print(f"recorded {args.seconds:g} s at 1280x720 in {took:.1f} s (setup)")
        seconds = float(args.seconds)
        bare_s, n = bare(log_dir)
        core_s, _ = timed(lambda: run_replay(log_dir, ReplayOptions(jobs=args.jobs)))
        full_s, s = timed(lambda: run_replay(log_dir, ReplayOptions(out=work / "out",
                                                                    jobs=args.jobs)))
        p = next(iter(s["pipelines"].values()))
        rows = [("bare pipeline (decoded frames, 1 process)", bare_s),
                ("replay core (decode, detect, estimate in workers; filter in order)", core_s),
                ("  vl replay --out, replay with the video drawn beside it", s["wall_s"]),
                ("  vl replay --out, the other outputs after it", full_s - s["wall_s"]),
                ("vl replay --out with every output", full_s)]
        print(f"frames {n} ({seconds:g} s at {FPS:g} fps); 1-minute load average "
              f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
        for name, took in rows:
            factor = "" if name.startswith("  ") else \
                f"{seconds / took:6.2f}x real time  {took / bare_s:5.2f}x the bare pipeline"
            print(f"{name:70s} {took:7.2f} s  {factor}")
        print(f"bare pipeline {bare_s / n * 1000:.1f} ms a frame; rmse {p.get('rmse_m')} m; "
              f"outputs: {', '.join(sorted(Path(v).name for v in s['outputs'].values()))}")
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
