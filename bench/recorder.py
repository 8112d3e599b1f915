"""What recording costs the flight loop: the time the loop thread spends in the recorder per
frame, against encoding that frame's PNG (the work the recorder's writer thread takes off the
loop), and how many frames a second the writer keeps (docs/logs.md).

    python bench/recorder.py [--frames 150] [--format png|jpg]

Frames are 1280x720 sim-camera renders of aruco-8 at 1.5-4 m with vlcli.synth's default
effects (noise, vignetting: compressed like a real camera's, not like a flat synthetic image).
Per frame the loop records what `vl land` does: the frame, its truth, 4 detections, a pose
estimate, a filter state, 5 telemetry items and a command.

Rows:
- encode (baseline): cv2.imencode of one frame, on the calling thread;
- loop thread: all the recorder calls for one frame, unpaced (frames dropped when the writer
  is behind: the loop never waits for it);
- writer: frames written per second with a queue long enough to hold every frame (its
  throughput), and the frames dropped with the default queue when fed at 30 Hz (camera rate).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))


def frames(count: int):
    from vlcli.camera.file import load_camera
    from vlcli.geometry import CameraPose
    from vlcli.pad.resolve import resolve_pad
    from vlcli.synth.capture import SyntheticCamera
    from vlcli.synth.effects import Effects
    from vlcli.types import Frame

    camera = load_camera("seed-002")
    cam = SyntheticCamera(camera, resolve_pad("aruco-8"))
    rng = np.random.default_rng(0)
    out = []
    for i in range(min(count, 20)):  # rendering is slow; reuse 20 distinct images
        z = 1.5 + 2.5 * i / 19
        pose = CameraPose(np.diag([1.0, -1.0, -1.0]), np.array([0.1 * np.sin(i), 0.05, z]))
        image, truth = cam.capture(pose, Effects(), rng)
        out.append((image, truth.as_dict()))
    return [Frame(out[i % len(out)][0], i / 30, i, truth=out[i % len(out)][1])
            for i in range(count)]


def items():
    from vlcli.types import Detection, PoseEstimate, TargetState

    rng = np.random.default_rng(1)
    dets = [Detection(k, rng.random((4, 2)) * 700, rng.random((4, 3)), 0.1, dictionary="d")
            for k in range(4)]
    cov = rng.normal(size=(6, 6))
    pose = PoseEstimate(np.eye(3), rng.normal(size=3), cov @ cov.T, (0, 1, 2, 3), 0.3, "joint")
    state = TargetState(0.0, rng.normal(size=3), rng.normal(size=3), cov @ cov.T, 0.2, 0.0, True)
    telemetry = {"roll_rad": 0.01, "pitch_rad": -0.02, "yaw_rad": 1.0, "rangefinder_m": 2.5,
                 "time_boot_s": 12.3}
    command = {"msg": "LANDING_TARGET", "x_m": 0.1, "y_m": -0.2, "z_m": 2.5, "angle_x": 0.04,
               "angle_y": -0.08, "distance_m": 2.6, "latency_ms": 12.0}
    return dets, pose, state, telemetry, command


def record_all(rec, frame, dets, pose, state, telemetry, command) -> None:
    t = frame.t_capture_s
    rec.frame(frame)
    rec.record("detections", t, dets)
    rec.record("estimates", t, pose)
    rec.record("filter", t, state)
    for _ in range(5):
        rec.record("telemetry", t, telemetry)
    rec.record("commands", t, command)


def main() -> None:
    import cv2

    from vlcli.land.recorder import FRAME_FORMATS, Recorder, _encode_params

    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=150)
    ap.add_argument("--format", choices=sorted(FRAME_FORMATS), default="png")
    args = ap.parse_args()
    fs = frames(args.frames)
    extra = items()
    ext, params = FRAME_FORMATS[args.format], _encode_params(args.format, 95)

    encode = []
    for f in fs[:40]:
        t0 = time.perf_counter()
        cv2.imencode(ext, f.image, params)
        encode.append(time.perf_counter() - t0)
    enc_ms = statistics.median(encode) * 1e3

    with tempfile.TemporaryDirectory() as tmp:
        rec = Recorder(os.path.join(tmp, "unpaced"), frame_format=args.format)
        loop = []
        t_start = time.perf_counter()
        for f in fs:
            t0 = time.perf_counter()
            record_all(rec, f, *extra)
            loop.append(time.perf_counter() - t0)
        rec.close()
        dropped = rec.frames_dropped

        rec = Recorder(os.path.join(tmp, "throughput"), frame_format=args.format,
                       queue_frames=len(fs))
        t_start = time.perf_counter()
        for f in fs:
            rec.frame(f)
        rec.close()
        throughput = rec.frames_written / (time.perf_counter() - t_start)
        size = sum(os.path.getsize(os.path.join(tmp, "throughput", "frames", n))
                   for n in os.listdir(os.path.join(tmp, "throughput", "frames")))

        rec = Recorder(os.path.join(tmp, "paced"), frame_format=args.format)
        t_start = time.perf_counter()
        for i, f in enumerate(fs):
            while time.perf_counter() < t_start + i / 30:
                time.sleep(0.0005)
            record_all(rec, f, *extra)
        rec.close()
        paced_dropped = rec.frames_dropped

    loop_ms = statistics.median(loop) * 1e3
    print(f"recorder, {len(fs)} frames 1280x720 grey, {args.format}, {os.cpu_count()} cores")
    print(f"  encode one frame (baseline)   {enc_ms:7.2f} ms  1.00")
    print(f"  loop thread per frame, median {loop_ms:7.3f} ms  {loop_ms / enc_ms:.3f} x encode "
          f"(max {max(loop) * 1e3:.2f} ms)")
    print(f"  (unpaced, the loop ran {len(fs) / sum(loop):.0f} frames/s and {dropped} frames "
          f"were dropped)")
    print(f"  writer throughput             {throughput:7.1f} frames/s  "
          f"{throughput * enc_ms / 1e3:.2f} x 1/encode, {size / len(fs) / 1e3:.0f} kB/frame")
    print(f"  writer, fed at 30 Hz          {paced_dropped} of {len(fs)} frames dropped")


if __name__ == "__main__":
    main()
