"""How fast and how exact the synthetic camera is, at 1280x720 (seed 002's camera, aruco-8).

    python bench/render.py [--frames 6] [--repeat 3]

Speed: milliseconds per frame (best of ``--repeat``, median over frames) and the ratio to a
baseline measured in the same run: ``cv2.warpPerspective`` of the pad pre-rasterised at
1 mm per pixel into the same frame (no lens distortion, no anti-aliasing, one sample per
pixel: the least a renderer can do). Rows:
- brute force: the renderer before this work (every sub-pixel ray undistorted by OpenCV's
  default five iterations and traced);
- exact / fast at oversample k (:func:`vlcli.synth.render.render`);
- floor: the asphalt floor texture alone; capture: ``SyntheticCamera.capture`` with the
  default ``Effects()`` (fast mode, floor, blur, vignetting, noise).

Accuracy:
- exact against the brute force at 320x180: largest pixel difference (grey levels);
- fast against exact (the same k): mean and largest difference, pixels that differ;
- edge position from coverage (an undistorted 320x180 camera straight down at a black
  square, its edge along a pixel column, 21 sub-pixel phases): largest error, px, against
  the 1/(2k) a k x k grid of samples allows;
- marker corners of the clean frames found by ``detect_pad_markers`` against ``project``:
  median and largest error, px (detector error included).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))  # support: test-only helpers


def setup(frames: int):
    from vlcli.camera.file import load_camera
    from vlcli.pad.resolve import resolve_pad
    from vlcli.synth import PlanarTarget, sample_pose

    camera = load_camera("seed-002")
    pad = resolve_pad("aruco-8")
    target = PlanarTarget.from_pad(pad)
    rng = np.random.default_rng(2026)
    views = ["full", "partial"] * frames
    poses = [sample_pose(rng, target, camera, views[i], height_m=(0.4, 4.0), tilt_deg=25)
             for i in range(frames)]
    return camera, pad, target, poses


def best_ms(fn, repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return 1000 * best


def warp_baseline(pad, camera):
    """A pad raster at 1 mm/px, warped by the pinhole homography of each pose."""
    import cv2

    from vlcli.pad.drawing import rasterize

    raster = rasterize(pad, 1000.0)
    xmin, ymax = pad.bounds_m[0], pad.bounds_m[3]

    def warp(pose):
        # raster pixel (c, r) is pad point (xmin + (c + 0.5) / 1000, ymax - (r + 0.5) / 1000)
        to_pad = np.array([[1e-3, 0, xmin + 0.5e-3], [0, -1e-3, ymax - 0.5e-3], [0, 0, 1]])
        Rt = pose.R_pad_cam.T
        plane = np.column_stack([Rt[:, 0], Rt[:, 1], -Rt @ pose.t_pad_cam_m])
        H = camera.K @ plane @ to_pad
        return cv2.warpPerspective(raster, H, (camera.width_px, camera.height_px),
                                   flags=cv2.INTER_LINEAR, borderValue=96)

    return warp


def speed(camera, pad, target, poses, repeat: int) -> None:
    from vlcli.synth import Effects, SyntheticCamera
    from support.reference import trace_every_sample
    from vlcli.synth.render import render, sample_offsets
    from vlcli.synth.texture import Floor, floor_image

    warp = warp_baseline(pad, camera)
    render(target, camera, poses[0])  # warm the per-camera caches
    floor_image(Floor(), camera, poses[0])
    synthetic = SyntheticCamera(camera, target)
    rng = np.random.default_rng(0)
    rows = [("warpPerspective (baseline)", lambda p: warp(p))]
    rows += [(f"exact k={k}", lambda p, k=k: render(target, camera, p, oversample=k))
             for k in (3, 6)]
    rows += [(f"fast k={k}", lambda p, k=k: render(target, camera, p, oversample=k, mode="fast"))
             for k in (2, 3, 4)]
    rows += [("floor (asphalt)", lambda p: floor_image(Floor(), camera, p)),
             ("capture, default Effects", lambda p: synthetic.capture(p, Effects(), rng))]
    results = []
    for name, fn in rows:
        times = [best_ms(lambda fn=fn, p=p: fn(p), repeat) for p in poses]
        results.append((name, statistics.median(times)))
    brute = best_ms(lambda: trace_every_sample(target, camera, poses[0], sample_offsets(3),
                                        converged=False), 1)
    base = results[0][1]
    print(f"\n### Speed, 1280x720 ({len(poses)} poses, best of {repeat})\n")
    print("| renderer | ms per frame | ratio to baseline |\n|---|---:|---:|")
    print(f"| brute force k=3 (1 frame) | {brute:.0f} | {brute / base:.1f} |")
    for name, ms in results:
        print(f"| {name} | {ms:.1f} | {ms / base:.2f} |")


def accuracy(camera, pad, target, poses) -> None:
    from vlcli.camera.file import load_camera
    from vlcli.geometry import look_down_pose
    from vlcli.detection.aruco import detect_pad_markers
    from vlcli.pad.drawing import BLACK, Polygon
    from vlcli.synth import PlanarTarget, project
    from vlcli.synth.effects import quantize
    from support.reference import trace_every_sample
    from vlcli.synth.render import render, sample_offsets

    small = camera.scaled(320, 180)
    worst = max(np.abs(render(target, small, p)
                       - trace_every_sample(target, small, p, sample_offsets(3)))
                .max() for p in poses)
    print("\n### Exact mode against the brute force (320x180, k=3)\n")
    print(f"largest difference over {len(poses)} poses: {worst:.2g} grey levels")

    print("\n### Fast against exact, 1280x720\n")
    print("| k | mean abs diff (grey) | largest diff | pixels > 0.01 grey (per million) |")
    print("|---|---:|---:|---:|")
    for k in (3, 4):
        diffs = [np.abs(render(target, camera, p, oversample=k, mode="fast")
                        - render(target, camera, p, oversample=k)) for p in poses]
        d = np.concatenate([x.ravel() for x in diffs])
        print(f"| {k} | {d.mean():.5f} | {d.max():.1f} | {1e6 * (d > 0.01).mean():.0f} |")

    square = np.array([[-0.1, 0.1], [0.1, 0.1], [0.1, -0.1], [-0.1, -0.1]])
    block = PlanarTarget((Polygon(square, BLACK),), (-1.0, -1.0, 1.0, 1.0))
    pinhole = load_camera("generic-720p").scaled(320, 180)
    print("\n### Edge position from coverage (edge along a pixel column)\n")
    print("| mode | k | largest error, px | sampling limit |\n|---|---|---:|---:|")
    for mode, k in (("exact", 3), ("fast", 3), ("exact", 8), ("fast", 8)):
        errors = []
        for x_m in np.linspace(0.0, 0.002, 21):
            pose = look_down_pose(x_m, 0.0, 0.5)
            row = render(block, pinhole, pose, oversample=k, mode=mode)[90]
            dark = int(np.argmax(row < 128)) + 3
            truth = project(np.array([[-0.1, 0.0, 0.0]]), pinhole, pose)[0, 0]
            errors.append(abs(-0.5 + row[:dark].sum() / 255 - truth))
        limit = 1 / (2 * k)
        print(f"| {mode} | {k} | {max(errors):.4f} | {limit:.4f} |")

    print("\n### Marker corners found by detect_pad_markers on clean frames, 1280x720\n")
    print("| mode | k | markers | median error, px | largest, px |\n|---|---|---:|---:|---:|")
    for mode, k in (("exact", 3), ("exact", 6), ("fast", 3), ("fast", 4)):
        errors = []
        for p in poses:
            for hit in detect_pad_markers(quantize(render(target, camera, p, oversample=k,
                                                          mode=mode)), pad):
                truth = project(hit.marker.corners_pad_m(), camera, p)
                errors.append(np.abs(hit.corners_px - truth).max())
        print(f"| {mode} | {k} | {len(errors)} | {np.median(errors):.3f} | {max(errors):.3f} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=6)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    camera, pad, target, poses = setup(args.frames)
    speed(camera, pad, target, poses, args.repeat)
    accuracy(camera, pad, target, poses)


if __name__ == "__main__":
    main()
