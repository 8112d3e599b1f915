"""Projection-uncertainty benchmark (issue 20): is `vl calibrate`'s reported uncertainty
calibrated, how close is it to mrcal's, and what does it cost next to the solve.

    python bench/calibrate_uncertainty.py            # 10 view sets per model, about a minute
    python bench/calibrate_uncertainty.py --quick    # 3 view sets per model
    python bench/calibrate_uncertainty.py --seeds 30

View sets: the synthetic camera (tests/support/uncertainty_truth.py) sees a 10x7-corner board
whole in 12 views (20 too for the rational model, whose 12 parameters 12 views barely pin down), tilted 20-45 degrees over the image, exact projections plus Gaussian corner
noise (0.3 px per axis). Each model is solved on a lens it can represent.

Calibration ratio (as NEES checks a filter): at every pixel of a grid over the image, the true
projection error e (where the solve puts the world point truly seen there, in the solve's
mean-frames reference) whitened by the predicted covariance C, sqrt(e' C^-1 e / 2); its RMS over
the image and all view sets should be 1 (0.7-1.4 passes).

mrcal: the same corners through mrcal-calibrate-cameras (LENSMODEL_OPENCV5, its defaults) and
mrcal.projection_uncertainty; vl / mrcal at the centre, the worst corner and the 95th percentile.
Skipped when mrcal is not installed.

Cost: the uncertainty (covariance + the maps at 1 m, 10 m and infinity) against the solve
itself, both timed in this run.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))
sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests"))


def ratios(camera, model: str, seeds: int, distance_m, views: int = 12):
    from support.uncertainty_truth import grid_set, true_error_px
    from vlcli.calibration.solve import solve
    from vlcli.calibration.uncertainty import image_grid, linearise, projection_covariance

    nees, per_set = [], []
    for seed in range(seeds):
        truth = grid_set(camera, views, 0.3, seed,
                         distance_m=0.25 if model == "fisheye" else 0.35)
        n = len(truth.corners_px)
        sol = solve([truth.points_board_m] * n, truth.corners_px, camera.size, model)
        bundle = linearise(sol.camera, [truth.points_board_m] * n, truth.corners_px, sol.rvecs,
                           sol.tvecs)
        xs, ys = image_grid(camera.width_px, camera.height_px, 40)
        gx, gy = np.meshgrid(xs, ys)
        q = np.column_stack([gx.ravel(), gy.ravel()])
        C = projection_covariance(bundle, q, distance_m)
        e = true_error_px(sol.camera, sol.rvecs, sol.tvecs, truth, q, distance_m)
        value = np.einsum("gi,gij,gj->g", e, np.linalg.inv(C), e) / 2
        nees.extend(value)
        per_set.append(np.sqrt(np.mean(value)))
    return float(np.sqrt(np.mean(nees))), float(np.min(per_set)), float(np.max(per_set))


def against_mrcal(seeds: int):
    from support import mrcal_reference
    from support.calibration_views import WIDE_CAMERA
    from support.uncertainty_truth import grid_set
    from vlcli.calibration.mrcal_io import corners_text
    from vlcli.calibration.robust import calibrate_views
    from vlcli.calibration.uncertainty import image_grid, of_calibration, summarise

    why = mrcal_reference.missing()
    if why:
        print(f"mrcal: skipped ({why})")
        return
    print("\nvl / mrcal, the same corners (wide lens, pinhole/OPENCV5, 12 views), at infinity "
          "and 1 m")
    print(f"{'set':>4} {'at':>5} {'centre':>16} {'worst corner':>18} {'p95':>16}")
    w, h = WIDE_CAMERA.size
    for seed in range(seeds):
        truth = grid_set(WIDE_CAMERA, 12, 0.3, seed, distance_m=0.35)
        views = truth.views()
        bundle = of_calibration(calibrate_views(views, "pinhole", rule=None))
        with tempfile.TemporaryDirectory() as tmp:
            corners = Path(tmp) / "corners.vnl"
            corners.write_text(corners_text(views, truth.board()))
            model = mrcal_reference.calibrate(
                corners, Path(tmp) / "m", lensmodel="LENSMODEL_OPENCV5", focal_px=500,
                spacing_m=truth.spacing_m, nx=truth.nx, ny=truth.ny, size=WIDE_CAMERA.size)
            xs, ys = image_grid(w, h, 20)
            gx, gy = np.meshgrid(xs, ys)
            q = np.vstack([[[(w - 1) / 2, (h - 1) / 2]],
                           [[x, y] for y in (ys[0], ys[-1]) for x in (xs[0], xs[-1])],
                           np.column_stack([gx.ravel(), gy.ravel()])])
            theirs = mrcal_reference.uncertainty(model, q, [None, 1.0])
        for d in (None, 1.0):
            ours = summarise(bundle, d)
            t = np.array(theirs[str(d)])
            cells = [(ours.center_px, t[0]), (ours.worst_corner_px, t[1:5].max()),
                     (ours.p95_px, np.percentile(t[5:], 95))]
            shown = "  ".join(f"{a:6.3f}/{b:6.3f}={a / b:4.2f}" for a, b in cells)
            print(f"{seed:>4} {'inf' if d is None else f'{d:g} m':>5}  {shown}")


def cost(repeats: int):
    from support.calibration_views import WIDE_CAMERA
    from support.uncertainty_truth import grid_set
    from vlcli.calibration.robust import calibrate_views
    from vlcli.calibration.run import uncertainty_metadata
    from vlcli.calibration.uncertainty import DEFAULT_AT_M, of_calibration, summaries

    print("\ncost, views of 70 corners, 800x600 (median of repeats)")
    for views_n in (12, 20, 40):
        views = grid_set(WIDE_CAMERA, views_n, 0.3, 0).views()
        solve_s, unc_s = [], []
        for _ in range(repeats):
            t0 = time.perf_counter()
            cal = calibrate_views(views, "pinhole", rule=None)
            t1 = time.perf_counter()
            bundle = of_calibration(cal)
            summaries(bundle, DEFAULT_AT_M)
            uncertainty_metadata(bundle, DEFAULT_AT_M)
            t2 = time.perf_counter()
            solve_s.append(t1 - t0)
            unc_s.append(t2 - t1)
        s, u = float(np.median(solve_s)), float(np.median(unc_s))
        print(f"  {views_n:>3} views: solve {s * 1000:7.1f} ms, uncertainty {u * 1000:7.1f} ms "
              f"= {u / s:4.2f} x the solve")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--seeds", type=int, default=None)
    args = parser.parse_args()
    seeds = args.seeds or (3 if args.quick else 10)
    from support.calibration_views import FISHEYE_CAMERA, WIDE_CAMERA

    print(f"calibration ratio, RMS over the image and {seeds} view sets (1 = calibrated; "
          "per-set min-max)")
    print(f"{'model':>9} {'lens':>8} {'views':>5} {'at':>5} {'RMS':>6} {'sets':>12}")
    for camera, model, views in ((WIDE_CAMERA, "pinhole", 12), (WIDE_CAMERA, "rational", 12),
                                 (WIDE_CAMERA, "rational", 20), (FISHEYE_CAMERA, "fisheye", 12)):
        for d in (None, 1.0):
            rms, lo, hi = ratios(camera, model, seeds, d, views)
            print(f"{model:>9} {camera.name:>8} {views:>5} {'inf' if d is None else f'{d:g} m':>5} "
                  f"{rms:6.2f} {lo:5.2f}-{hi:5.2f}")
    against_mrcal(2 if args.quick else 4)
    cost(3 if args.quick else 5)


if __name__ == "__main__":
    main()
