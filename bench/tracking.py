"""Tracking benchmark (issue 24): the per-frame cost of vl's pipeline with and without tracking
against OpenCV's bare detectMarkers, at 1280x720, 1920x1080 and 3840x2160, as a companion
computer runs it: one pinned core, OpenCV on one thread.

    taskset -c 1 python bench/tracking.py --quick    # 90 frames a resolution, a few minutes
    python bench/tracking.py                         # 300 frames a resolution

Frames: rendered descents of the aruco-nested pad from 20 m to 0.2 m
(:func:`vlcli.synth.poses.descent_poses`: 30 Hz, the vehicle swaying about the pad, rolling and
pitching up to 8 deg, turning 15 deg/s), seed 002's lens scaled to each resolution, rendered
(fast, oversample 2), blurred (sigma 1 px), noised (sigma 3 grey levels), 8 bits. Each frame
is rendered once (in a worker process, while the timed process works on the frame before) and
run through all three in turn, interleaved: bare ``detectMarkers`` (OpenCV's defaults), the
pipeline (registered ``aruco`` detector + gated ``joint`` + the ``none`` filter, the vehicle's
attitude given) searching every frame whole, and the same pipeline tracking. The clock is this
process's CPU time. Ratios are of medians per frame over the same frames in the same run.

Accounting: the detection rate (frames with a marker found) of both pipelines; the median
corner error against the exact projection; markers the full search found that tracking did
not, and the longest run of frames a marker was so missed (the delay); the largest corner
difference where both found a marker. The last line is JSON.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np

RESOLUTIONS = ((1280, 720), (1920, 1080), (3840, 2160))
BUDGET_S = 1 / 30
PAD = "aruco-nested"

_CONTEXT: dict = {}


def _setup(width: int, height: int, frames: int, seed: int) -> None:
    import cv2

    from vlcli.camera.file import load_camera
    from vlcli.pad.resolve import resolve_pad
    from vlcli.synth.poses import descent_poses
    from vlcli.synth.target import PlanarTarget

    cv2.setNumThreads(1)
    pad = resolve_pad(PAD)
    _CONTEXT.update(pad=pad, camera=load_camera("seed-002").scaled(width, height),
                    target=PlanarTarget.from_pad(pad),
                    poses=descent_poses(frames, seed=seed), seed=seed)


def _render(i: int) -> np.ndarray:
    from vlcli.synth.effects import add_noise, gaussian_blur, quantize
    from vlcli.synth.render import render

    c = _CONTEXT
    image = render(c["target"], c["camera"], c["poses"][i][1], oversample=2, mode="fast")
    image = gaussian_blur(image, 1.0)
    image = add_noise(image, np.random.default_rng(c["seed"] * 100_003 + i), 3.0)
    return quantize(image)


def _attitude(t_s: float, pose, mount):
    """The autopilot's attitude for a camera pose (the pad frame's x east, y north)."""
    from vlcli.geometry import rpy_from_matrix
    from vlcli.mavlink.telemetry import Attitude

    R_ned_pad = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
    R_ned_body = R_ned_pad @ pose.R_pad_cam @ mount.R_body_cam.T
    roll, pitch, yaw = rpy_from_matrix(R_ned_body)
    return Attitude(t_s, t_s, roll, pitch, yaw)


def run_resolution(width: int, height: int, frames: int, seed: int, workers: int,
                   core: int | None) -> dict:
    import multiprocessing

    import cv2

    from vlcli.frames import CameraMount
    from vlcli.pad import dictionaries
    from vlcli.pipeline.pipeline import Pipeline
    from vlcli.synth.render import project
    from vlcli.types import Frame

    _setup(width, height, frames, seed)
    pad, camera, poses = _CONTEXT["pad"], _CONTEXT["camera"], _CONTEXT["poses"]
    ctx = multiprocessing.get_context("fork")
    pool = ctx.Pool(workers, initializer=_setup, initargs=(width, height, frames, seed))
    if core is not None:  # the workers keep the affinity they were forked with
        os.sched_setaffinity(0, {core})
    cv2.setNumThreads(1)
    mount = CameraMount()
    bare = cv2.aruco.ArucoDetector(dictionaries.get(pad.dictionaries[0]),
                                   cv2.aruco.DetectorParameters())
    full = Pipeline.from_plugins(pad, camera, mount, filter="none")
    tracked = Pipeline.from_plugins(pad, camera, mount, filter="none", tracking=True)
    times = {"bare": [], "full": [], "tracked": []}
    found = {"full": 0, "tracked": 0}
    errors = {"full": [], "tracked": []}
    missed, worst_delay, run = 0, 0, {}
    differ = 0.0
    try:
        for i, image in enumerate(pool.imap(_render, range(frames), chunksize=2)):
            t_s, pose = poses[i]
            frame, att = Frame(image, t_s, i), _attitude(t_s, pose, mount)
            t0 = time.process_time()
            bare.detectMarkers(image)
            t1 = time.process_time()
            rf = full.process(frame, att)
            t2 = time.process_time()
            rt = tracked.process(frame, att)
            t3 = time.process_time()
            for k, dt in zip(times, (t1 - t0, t2 - t1, t3 - t2)):
                times[k].append(dt)
            got = {}
            for k, res in (("full", rf), ("tracked", rt)):
                found[k] += bool(res.detections)
                got[k] = {d.marker_id: d for d in res.detections}
                for d in res.detections:
                    errors[k].extend(np.linalg.norm(
                        d.corners_px - project(d.points_pad_m, camera, pose), axis=1))
            for mid, d in got["full"].items():
                if mid in got["tracked"]:
                    differ = max(differ, float(np.abs(
                        d.corners_px - got["tracked"][mid].corners_px).max()))
                    run[mid] = 0
                else:
                    missed += 1
                    run[mid] = run.get(mid, 0) + 1
                    worst_delay = max(worst_delay, run[mid])
    finally:
        pool.close()
        pool.join()
        if core is not None:
            os.sched_setaffinity(0, _ALL_CORES)
    ms = {k: 1000 * np.array(v) for k, v in times.items()}
    return {"size": f"{width}x{height}", "frames": frames, "ms": ms,
            "found": found, "errors": {k: np.array(v) for k, v in errors.items()},
            "missed": missed, "worst_delay": worst_delay, "differ_px": differ,
            "full_searches": tracked.tracker.full_searches}


_ALL_CORES = set(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else set()


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="90 frames a resolution")
    parser.add_argument("--frames", type=int, default=300, help="frames a resolution")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--workers", type=int, default=1, help="processes rendering frames")
    parser.add_argument("--sizes", default=",".join(f"{w}x{h}" for w, h in RESOLUTIONS),
                        help="WIDTHxHEIGHT,... (default: the three)")
    parser.add_argument("--core", type=int, default=None,
                        help="the core the timed process is pinned to (default: the last one "
                        "it may use; taskset pins the whole run instead)")
    args = parser.parse_args(argv)
    frames = 90 if args.quick else args.frames
    core = args.core
    if core is None and len(_ALL_CORES) > 1:
        core = max(_ALL_CORES)
    print(f"# vl tracking benchmark: pad {PAD}, seed 002's lens scaled to each size, descents "
          f"20 m -> 0.2 m at 30 Hz, {frames} frames a size, seed {args.seed}; timed process "
          f"on core {core if core is not None else sorted(_ALL_CORES)}, OpenCV on one thread, "
          "CPU time\n")
    rows, out = [], {}
    t_start = time.perf_counter()
    try:
        sizes = [tuple(int(v) for v in s.lower().split("x")) for s in args.sizes.split(",")]
    except ValueError:
        parser.error(f"--sizes {args.sizes!r}: give WIDTHxHEIGHT,...")
    for w, h in sizes:
        r = run_resolution(w, h, frames, args.seed, args.workers, core)
        rows.append(r)
        print(f"# {r['size']} done ({time.perf_counter() - t_start:.0f} s)", file=sys.stderr)
    print("| size | run | ms/frame median | mean | p95 | fps (median) | frames over 33 ms | "
          "ratio to bare (median) |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        base = np.median(r["ms"]["bare"])
        for k, label in (("bare", "bare detectMarkers"), ("full", "pipeline, whole frame"),
                         ("tracked", "pipeline, tracking")):
            v = r["ms"][k]
            print(f"| {r['size']} | {label} | {np.median(v):.2f} | {v.mean():.2f} | "
                  f"{np.percentile(v, 95):.2f} | {1000 / np.median(v):.0f} | "
                  f"{100 * np.mean(v > 1000 * BUDGET_S):.1f} % | {np.median(v) / base:.3f} |")
        out[f"ratio_{r['size'].split('x')[1]}p"] = round(float(np.median(r["ms"]["tracked"])
                                                             / base), 4)
    print("\n| size | frames | found, whole frame | found, tracking | median corner error px, "
          "whole / tracking | markers missed by tracking | worst delay, frames | largest "
          "corner difference px | whole-frame searches while tracking |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        e = r["errors"]
        print(f"| {r['size']} | {r['frames']} | {r['found']['full']} | {r['found']['tracked']} "
              f"| {np.median(e['full']):.3f} / {np.median(e['tracked']):.3f} | {r['missed']} | "
              f"{r['worst_delay']} | {r['differ_px']:.3f} | {r['full_searches']} |")
    n = sum(r["frames"] for r in rows)
    out["detection_rate_tracked"] = round(sum(r["found"]["tracked"] for r in rows) / n, 4)
    out["detection_rate_full"] = round(sum(r["found"]["full"] for r in rows) / n, 4)
    out["median_corner_error_px_tracked"] = round(float(np.median(np.concatenate(
        [r["errors"]["tracked"] for r in rows]))), 4)
    out["median_corner_error_px_full"] = round(float(np.median(np.concatenate(
        [r["errors"]["full"] for r in rows]))), 4)
    out["worst_delay_frames"] = max(r["worst_delay"] for r in rows)
    print()
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
