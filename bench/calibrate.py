"""Calibrate benchmark (issue 4): how well `vl calibrate` recovers a known camera against the
number of views and the image noise, what outlier rejection buys, and its time against bare
OpenCV calls on the same data.

    python bench/calibrate.py            # the default sweep, a few minutes on 2 cores
    python bench/calibrate.py --quick    # a smoke run
    python bench/calibrate.py --full     # more view sets per point (several times the default)

Views are those of support.calibration_views (the tests' scenarios): the board placed over
the whole image, tilted 20-45 degrees in turn about both axes, at a few distances; rendered
exactly, then blurred (Gaussian, sigma in px), noised (Gaussian, sigma in grey levels, seeded)
and rounded to 8 bits. Each point of a table is the mean over independent view sets.

Errors: f = max(|fx - fx_true| / fx_true, |fy - fy_true| / fy_true), likewise c for cx, cy
(relative to the true value, as the tests state their 0.3%); "distortion px" = the largest
shift, over every corner seen, between where the recovered and the true distortion put it with
the true fx, fy, cx, cy.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))
sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests"))  # support: test-only helpers

SCENARIOS = ("charuco-seed002", "chessboard-wide", "charuco-fisheye")


def degrade(image: np.ndarray, noise: float, blur_px: float, seed: int) -> np.ndarray:
    from vlcli.synth.effects import add_noise, gaussian_blur, quantize

    out = gaussian_blur(image.astype(np.float32), blur_px)
    if noise > 0:
        out = add_noise(out, np.random.default_rng(seed), noise)
    return quantize(out)


def renders(sc, seed: int, count: int) -> list[np.ndarray]:
    """Float renders (no noise) of the first ``count`` views of view set ``seed``."""
    from support.calibration_views import board_pose, scenario
    from vlcli.synth.render import render
    from vlcli.synth.target import PlanarTarget

    specs = scenario(sc.name, views=count, seed=seed).specs
    target = PlanarTarget.from_board(sc.board)
    return [render(target, sc.camera, board_pose(sc.camera, s), oversample=3) for s in specs]


def evaluate(sc, images, noise, blur_px, seed, rule=True, extra=()):
    """Detect, calibrate; the errors of the result. ``extra``: outlier images to add."""
    from vlcli.calibration.robust import RejectionRule, calibrate_views, usable_views
    from support.calibration_views import distortion_error_px
    from vlcli.calibration.views import detect_view

    views = [detect_view(degrade(im, noise, blur_px, seed * 1000 + i), sc.board, f"v{i}")
             for i, im in enumerate(list(images) + list(extra))]
    usable, _ = usable_views(views)
    cal = calibrate_views(usable, sc.model, rule=RejectionRule() if rule else None)
    cam, true = cal.solution.camera, sc.camera
    f = max(abs(cam.fx - true.fx) / true.fx, abs(cam.fy - true.fy) / true.fy)
    c = max(abs(cam.cx - true.cx) / true.cx, abs(cam.cy - true.cy) / true.cy)
    return {"used": len(cal.views), "rejected": len(cal.rejected), "f": f, "c": c,
            "dist": distortion_error_px(true, cam, cal.views), "rms": cal.solution.rms_px,
            "sigma_f": cal.solution.std["fx"] / cam.fx,
            "good": _verdict(cal) == "good"}


def _verdict(cal) -> str:
    from vlcli.calibration.quality import assess

    return assess(cal).verdict


def mean_rows(rows):
    keys = rows[0].keys()
    return {k: float(np.mean([r[k] for r in rows])) for k in keys}


def table(title, header, lines):
    print(f"\n### {title}\n")
    print("| " + " | ".join(header) + " |")
    print("|" + "|".join("---" for _ in header) + "|")
    for line in lines:
        print("| " + " | ".join(line) + " |")
    sys.stdout.flush()


def fmt(m):
    return [f"{m['used']:.1f}", f"{100 * m['f']:.3f}", f"{100 * m['c']:.3f}",
            f"{m['dist']:.3f}", f"{m['rms']:.3f}", f"{100 * m['sigma_f']:.3f}",
            f"{100 * m['good']:.0f}%"]


HEADER = ["views used", "f error %", "c error %", "distortion px", "RMS px", "reported σf %",
          "verdict good"]


def timing(sc, images):
    """Our detection and calibration against OpenCV's bare calls on the same images."""
    import cv2

    from vlcli.calibration.robust import RejectionRule, calibrate_views
    from vlcli.calibration.views import detect_view

    grey = [degrade(im, 2.0, 0.0, i) for i, im in enumerate(images)]
    bare = cv2.aruco.CharucoDetector(sc.board.to_cv2())

    def best(fn, repeats=3):
        times = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            fn()
            times.append(time.perf_counter() - t0)
        return min(times)

    t_bare_detect = best(lambda: [bare.detectBoard(g) for g in grey])
    t_detect = best(lambda: [detect_view(g, sc.board) for g in grey])
    views = [detect_view(g, sc.board) for g in grey]
    obj = [v.points_board_m.astype(np.float32) for v in views]
    img = [v.corners_px.astype(np.float32) for v in views]
    t_bare_cal = best(lambda: cv2.calibrateCamera(obj, img, sc.camera.size, None, None))
    t_cal = best(lambda: calibrate_views(views, "pinhole", rule=RejectionRule()))
    return t_bare_detect, t_detect, t_bare_cal, t_cal


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    size = parser.add_mutually_exclusive_group()
    size.add_argument("--quick", action="store_true")
    size.add_argument("--full", action="store_true")
    args = parser.parse_args()
    from support.calibration_views import scenario, wobble

    sets = 1 if args.quick else (6 if args.full else 3)
    counts = (5, 10, 20) if args.quick else (5, 8, 12, 20, 30)
    noises = ((0.0, 0.0), (2.0, 0.0), (5.0, 0.0), (10.0, 0.0), (2.0, 1.0), (5.0, 1.5))
    if args.quick:
        noises = ((0.0, 0.0), (5.0, 1.0))
    print(f"# bench/calibrate.py ({'quick' if args.quick else 'full' if args.full else 'default'}"
          f"): {sets} view set(s) per point, {os.cpu_count()} cores")

    started = time.perf_counter()
    timings = None
    for name in SCENARIOS:
        sc = scenario(name)
        by_count = {n: [] for n in counts}
        by_noise = {nb: [] for nb in noises}
        outliers = {"kept": [], "robust": []}
        for seed in range(sets):
            images = renders(sc, seed, max(counts))
            for n in counts:
                if n >= 4 + (2 if sc.model == "rational" else 0):
                    by_count[n].append(evaluate(sc, images[:n], 2.0, 0.0, seed))
            for noise, blur in noises:
                by_noise[(noise, blur)].append(evaluate(sc, images[:20], noise, blur, seed))
            bent = [wobble(images[i], 4.0) for i in (1, 6)]
            outliers["kept"].append(evaluate(sc, images[:20], 2.0, 0.0, seed, False, bent))
            outliers["robust"].append(evaluate(sc, images[:20], 2.0, 0.0, seed, True, bent))
            if name == "charuco-seed002" and seed == 0:
                timings = timing(sc, images[:20])
        cam = sc.camera
        print(f"\n## {name}: {sc.board.describe()}; {sc.model} {cam.width_px}x{cam.height_px}, "
              f"fx {cam.fx:.1f}, distortion {tuple(round(d, 4) for d in cam.distortion)}")
        table("against the number of views (noise 2 grey levels, no blur)", ["views"] + HEADER,
              [[str(n)] + fmt(mean_rows(rows)) for n, rows in by_count.items() if rows])
        table("against image noise and blur (20 views)", ["noise σ", "blur σ px"] + HEADER,
              [[f"{nb[0]:g}", f"{nb[1]:g}"] + fmt(mean_rows(rows))
               for nb, rows in by_noise.items()])
        table("two bent views (4 px sine wobble) added to 20", ["rejection", "rejected"] + HEADER,
              [[label, f"{mean_rows(rows)['rejected']:.1f}"] + fmt(mean_rows(rows))
               for label, rows in (("off (--keep-outliers)", outliers["kept"]),
                                   ("on (default)", outliers["robust"]))])
    if timings:
        t_bare_detect, t_detect, t_bare_cal, t_cal = timings
        table("time, charuco-seed002, 20 views of 800x450 (best of 3)",
              ["step", "OpenCV bare", "vl", "ratio"],
              [["detect 20 images", f"{t_bare_detect * 1000:.0f} ms", f"{t_detect * 1000:.0f} ms",
                f"{t_detect / t_bare_detect:.2f}"],
               ["calibrate (plumb bob)", f"{t_bare_cal * 1000:.0f} ms", f"{t_cal * 1000:.0f} ms",
                f"{t_cal / t_bare_cal:.2f}"]])
        print("\nOpenCV bare: CharucoDetector(board).detectBoard with default parameters; "
              "calibrateCamera with flags 0. vl: subpixel marker refinement on, "
              "calibrateCameraExtended (standard deviations) and the outlier-rejection loop.")
    print(f"\ntotal {time.perf_counter() - started:.0f} s")


if __name__ == "__main__":
    main()
