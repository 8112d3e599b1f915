"""Detection benchmark (issue 3): the aruco detector against OpenCV alone on rendered frames with
exact ground truth (seed 002's camera at 1280x720, the aruco-8 pad).

    python bench/detection.py            # 550 frames, a few minutes on 2 cores
    python bench/detection.py --quick    # a smoke run

Every frame: the camera over a random point of the pad, height log-uniform in 0.3-8 m, tilt up
to 20 deg in a random direction, any yaw; rendered exactly, blurred (Gaussian sigma 1 px),
noised (sigma 3 grey levels), rounded to 8 bits. Frames with no marker wholly in view are
skipped. Reports: frames with a marker found, markers found by their size in the image, corner
errors against the exact projection (with and without the camera model for the edge fits), and
time per frame against OpenCV's bare detectMarkers (single thread, interleaved, best of 3).
Then the squares detector over a descent of the nested-squares pad (5 m to 0.1 m), and
aruco-nested's hosts across each nesting level's hand-over heights (area-sampled renders).
"""

from __future__ import annotations

import argparse
import math
import os
import time

import numpy as np

BLUR_PX, NOISE = 1.0, 3.0
BINS_PX = (0, 9, 12, 15, 18, 21, 30, 1e9)


def _pose(rng):
    from vlcli.geometry import look_down_pose

    h = math.exp(rng.uniform(math.log(0.3), math.log(8.0)))
    r, a = 0.7 * math.sqrt(rng.uniform()), rng.uniform(0, 2 * math.pi)
    tilt, ta = 20 * math.sqrt(rng.uniform()), rng.uniform(0, 2 * math.pi)
    return look_down_pose(r * math.cos(a), r * math.sin(a), h, rng.uniform(0, 360),
                          tilt * math.cos(ta), tilt * math.sin(ta))


def _in_view(pad, camera, pose, border_px=3.0):
    """Markers wholly in the image (and not folded in by the lens polynomial)."""
    from vlcli.synth.render import project

    out = []
    for m in pad.markers:
        pc = pose.pad_to_cam(m.corners_pad_m())
        if np.any(pc[:, 2] <= 0):
            continue
        px = project(m.corners_pad_m(), camera, pose)
        inside = px.min() > border_px and px[:, 0].max() < camera.width_px - 1 - border_px \
            and px[:, 1].max() < camera.height_px - 1 - border_px
        if inside and np.abs(camera.undistort_points(px) - pc[:, :2] / pc[:, 2:]).max() < 1e-4:
            out.append(m)
    return out


def _frame(seed: int):
    import cv2

    from vlcli.camera.file import load_camera
    from vlcli.pad.resolve import resolve_pad
    from vlcli.synth.render import render
    from vlcli.synth.target import PlanarTarget

    cv2.setNumThreads(1)
    pad, camera = resolve_pad("aruco-8"), load_camera("seed-002")
    rng = np.random.default_rng(seed)
    while True:
        pose = _pose(rng)
        if _in_view(pad, camera, pose):
            break
    image = render(PlanarTarget.from_pad(pad), camera, pose, oversample=3)
    image = cv2.GaussianBlur(image, (0, 0), BLUR_PX) + rng.normal(0, NOISE, image.shape)
    return pose, np.clip(np.round(image), 0, 255).astype(np.uint8)


def _opencv_alone(pad):
    """OpenCV's detector with its defaults and its own subpixel refinement, pad ids only."""
    import cv2

    from vlcli.pad import dictionaries
    from vlcli.types import Detection

    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    detector = cv2.aruco.ArucoDetector(dictionaries.get(pad.dictionaries[0]), params)

    class Alone:
        def detect(self, image):
            corners, ids, _ = detector.detectMarkers(image)
            out = []
            for c, i in zip(corners, () if ids is None else ids.ravel()):
                m = pad.marker(int(i))
                if m is not None:
                    out.append(Detection(m.id, c.reshape(4, 2).astype(float), m.corners_pad_m(),
                                         m.size_m))
            return out

    return Alone()


def evaluate(detector, frames, pad, camera):
    from vlcli.synth.render import project

    found_frames, per_bin, errors, wrong = 0, {}, [], 0
    for pose, image in frames:
        view = _in_view(pad, camera, pose)
        detections = detector.detect(image)
        ids = {d.marker_id for d in detections}
        found_frames += bool(ids & {m.id for m in view})
        for m in view:
            px = project(m.corners_pad_m(), camera, pose)
            d1, d2 = px[2] - px[0], px[3] - px[1]
            edge = math.sqrt(abs(d1[0] * d2[1] - d1[1] * d2[0]) / 2)
            b = int(np.searchsorted(BINS_PX, edge, side="right")) - 1
            seen, got = per_bin.get(b, (0, 0))
            per_bin[b] = (seen + 1, got + (m.id in ids))
        for d in detections:
            e = np.linalg.norm(d.corners_px - project(d.points_pad_m, camera, pose), axis=1)
            if e.max() > 5:
                wrong += 1
            else:
                errors.extend(e)
    return found_frames, per_bin, np.array(errors), wrong


def timing(frames, pad, camera, vl, vl_no_lens):
    import cv2

    from vlcli.pad import dictionaries
    from vlcli.detection.aruco import default_parameters

    cv2.setNumThreads(1)
    dictionary = dictionaries.get(pad.dictionaries[0])
    runs = {"OpenCV detectMarkers, its defaults":
            cv2.aruco.ArucoDetector(dictionary, cv2.aruco.DetectorParameters()).detectMarkers,
            "OpenCV detectMarkers, vl's parameters":
            cv2.aruco.ArucoDetector(dictionary, default_parameters()).detectMarkers,
            "vl aruco detector (all of it)": vl.detect,
            "vl aruco detector, no camera model (edges fitted in distorted pixels)":
            vl_no_lens.detect}
    totals = dict.fromkeys(runs, 0.0)
    for _, image in frames:
        best = dict.fromkeys(runs, math.inf)
        for _ in range(3):
            for k, fn in runs.items():
                t0 = time.perf_counter()
                fn(image)
                best[k] = min(best[k], time.perf_counter() - t0)
        for k in runs:
            totals[k] += best[k]
    return {k: v / len(frames) for k, v in totals.items()}


def _squares_frame(seed: int):
    """A frame of the squares descent: nested-squares from 5 m to 0.1 m (log-uniform), the camera
    drifting in toward the centre, tilt up to 3 deg, any yaw."""
    import cv2

    from vlcli.camera.file import load_camera
    from vlcli.geometry import look_down_pose
    from vlcli.pad.resolve import resolve_pad
    from vlcli.synth.render import render
    from vlcli.synth.target import PlanarTarget

    cv2.setNumThreads(1)
    pad, camera = resolve_pad("nested-squares"), load_camera("seed-002")
    rng = np.random.default_rng(seed)
    h = math.exp(rng.uniform(math.log(0.1), math.log(5.0)))
    a = rng.uniform(0, 2 * math.pi)
    pose = look_down_pose(0.02 * h * math.cos(a), 0.02 * h * math.sin(a), h, rng.uniform(0, 360),
                          *rng.uniform(-3, 3, 2))
    image = render(PlanarTarget.from_pad(pad), camera, pose, oversample=3)
    image = cv2.GaussianBlur(image, (0, 0), BLUR_PX) + rng.normal(0, NOISE, image.shape)
    return pose, np.clip(np.round(image), 0, 255).astype(np.uint8)


def squares_descent(pool, n: int, seed: int) -> None:
    """The squares detector over a descent: frames found, by height, and corner errors (up to
    the quarter turn when the cue is out of view)."""
    from vlcli.camera.file import load_camera
    from vlcli.detection.squares import SquaresPadDetector
    from vlcli.geometry import rot_z
    from vlcli.pad.resolve import resolve_pad
    from vlcli.synth.render import project

    pad, camera = resolve_pad("nested-squares"), load_camera("seed-002")
    frames = pool.map(_squares_frame, [seed * 7_000_003 + i for i in range(n)], chunksize=4)
    detector = SquaresPadDetector(pad, camera)
    bins = (0.1, 0.3, 0.6, 1.2, 2.5, 5.0)
    rows = {b: [0, 0, 0] for b in bins[:-1]}  # frames, found, yaw resolved
    errors = []
    for pose, image in frames:
        b = bins[int(np.searchsorted(bins, pose.t_pad_cam_m[2], side="right")) - 1]
        found = detector.detect(image)
        rows[b][0] += 1
        if found:
            d = found[0]
            rows[b][1] += 1
            rows[b][2] += d.yaw_resolved
            errors.append(min(np.linalg.norm(d.corners_px - project(
                d.points_pad_m @ rot_z(k * np.pi / 2).T, camera, pose), axis=1).max()
                for k in range(4)))
    print("\n| squares, height m | frames | found | yaw resolved |\n|---|---|---|---|")
    for lo, hi in zip(bins[:-1], bins[1:]):
        f, got, res = rows[lo]
        print(f"| {lo:g}-{hi:g} | {f} | {got} | {res} |")
    errors = np.array(errors)
    print(f"\nworst corner per frame: median {np.median(errors):.3f} px, "
          f"p95 {np.percentile(errors, 95):.3f} px, max {errors.max():.2f} px")


HAND_OVER_M = {(5, 21): (2.6, 13.0), (21, 55): (0.6, 3.2), (55, 164): (0.15, 0.8)}


def _nested_frame(args):
    """An area-sampled frame (4x4 samples a pixel) of aruco-nested in one level's hand-over."""
    import cv2

    from vlcli.camera.file import load_camera
    from vlcli.geometry import look_down_pose
    from vlcli.pad.resolve import resolve_pad
    from vlcli.synth.render import render
    from vlcli.synth.target import PlanarTarget

    levels, seed = args
    cv2.setNumThreads(1)
    pad, camera = resolve_pad("aruco-nested"), load_camera("seed-002")
    rng = np.random.default_rng(seed)
    lo, hi = HAND_OVER_M[levels]
    h = math.exp(rng.uniform(math.log(lo), math.log(hi)))
    pose = look_down_pose(rng.uniform(-0.3, 0.3) * h, rng.uniform(-0.2, 0.2) * h, h,
                          rng.uniform(0, 360), *rng.uniform(-14, 14, 2))
    image = render(PlanarTarget.from_pad(pad), camera, pose, oversample=4, mode="fast")
    image = image + rng.normal(0, NOISE, image.shape)
    return levels, pose, np.clip(np.round(image), 0, 255).astype(np.uint8)


def nested_hand_over(pool, n: int, seed: int) -> None:
    """aruco-nested: in frames where the nested marker is found and its host whole in view, how
    often the host is found too."""
    from vlcli.camera.file import load_camera
    from vlcli.detection.aruco import ArucoPadDetector
    from vlcli.pad.resolve import resolve_pad

    pad, camera = resolve_pad("aruco-nested"), load_camera("seed-002")
    jobs = [(levels, seed * 9_000_011 + 1000 * k + i) for k, levels in enumerate(HAND_OVER_M)
            for i in range(n)]
    frames = pool.map(_nested_frame, jobs, chunksize=4)
    detector = ArucoPadDetector(pad, camera)
    print("\n| aruco-nested, host / nested (hand-over m) | host whole in view | nested found "
          "| host found too |\n|---|---|---|---|")
    for levels, (lo, hi) in HAND_OVER_M.items():
        whole = nested = both = 0
        host = pad.marker(levels[0])
        for lv, pose, image in frames:
            if lv != levels or len(_in_view_markers(pad, camera, pose, host)) == 0:
                continue
            ids = {d.marker_id for d in detector.detect(image)}
            whole += 1
            if levels[1] in ids:
                nested += 1
                both += levels[0] in ids
        print(f"| {levels[0]} / {levels[1]} ({lo:g}-{hi:g}) | {whole} | {nested} | {both} |")


def _in_view_markers(pad, camera, pose, marker):
    return [m for m in _in_view(pad, camera, pose) if m.id == marker.id]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a smoke run (40 frames)")
    parser.add_argument("--frames", type=int, default=550)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    parser.add_argument("--squares-frames", type=int, default=200)
    parser.add_argument("--nested-frames", type=int, default=60, help="per nesting level")
    args = parser.parse_args(argv)
    n = 40 if args.quick else args.frames

    import multiprocessing

    from vlcli.camera.file import load_camera
    from vlcli.detection.aruco import ArucoPadDetector
    from vlcli.pad.resolve import resolve_pad

    pad, camera = resolve_pad("aruco-8"), load_camera("seed-002")
    seeds = [args.seed * 1_000_003 + i for i in range(n)]
    t0 = time.perf_counter()
    pool = multiprocessing.get_context("fork").Pool(args.workers)
    frames = pool.map(_frame, seeds, chunksize=4)
    print(f"# {n} frames rendered in {time.perf_counter() - t0:.0f} s; pad {pad.name}, camera "
          f"{camera.name} {camera.width_px}x{camera.height_px}; noise {NOISE}, blur {BLUR_PX} px; "
          f"seed {args.seed}\n")
    vl = ArucoPadDetector(pad, camera)
    vl_no_lens = ArucoPadDetector(pad)  # edges fitted in distorted pixels
    results = {"vl aruco": evaluate(vl, frames, pad, camera),
               "vl aruco, no camera model": evaluate(vl_no_lens, frames, pad, camera),
               "OpenCV alone": evaluate(_opencv_alone(pad), frames, pad, camera)}
    labels = [f"{lo:g}-{hi:g}" if hi < 1e9 else f"{lo:g}+" for lo, hi in
              zip(BINS_PX[:-1], BINS_PX[1:])]
    print("| detector | frames found | " + " | ".join(f"{b} px" for b in labels)
          + " | corner err median px | p95 px | max px | wrong |")
    print("|" + "---|" * (len(labels) + 6))
    for name, (found, per_bin, err, wrong) in results.items():
        cells = [f"{per_bin[b][1]}/{per_bin[b][0]}" if b in per_bin else "-"
                 for b in range(len(labels))]
        print(f"| {name} | {found}/{n} ({100 * found / n:.1f} %) | " + " | ".join(cells)
              + f" | {np.median(err):.3f} | {np.percentile(err, 95):.3f} | {err.max():.2f} "
                f"| {wrong} |")
    times = timing(frames[: min(len(frames), 120)], pad, camera, vl, vl_no_lens)
    base = times["OpenCV detectMarkers, its defaults"]
    print("\n| run (single thread, best of 3) | ms/frame | ratio |\n|---|---|---|")
    for k, v in times.items():
        print(f"| {k} | {1000 * v:.2f} | {v / base:.3f} |")
    with pool:
        squares_descent(pool, 40 if args.quick else args.squares_frames, args.seed)
        nested_hand_over(pool, 10 if args.quick else args.nested_frames, args.seed)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
