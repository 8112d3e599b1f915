"""Seed 000's reverse self-positioning: the camera's position error in each mode, against
height and tilt (docs/performance.md, "Reverse self-positioning").

    python bench/points.py [--trials 20] [--seed 1]

Each trial: the synthetic pinhole camera (1280x720, f 900 px, principal point at the centre)
at a seeded random ground point, yaw random, tilted by the stated angle in a random direction;
16 ground references where random image points' rays meet the ground, their projections with
0.3 px Gaussian noise. Modes: constant altitude (the true height given), variable altitude
(focal length from the view, refused where not observable), variable altitude with the focal
length given, calibrated PnP (the camera file). Errors: RMSE of the camera centre over the
trials a mode answered (constant altitude: of its ground projection; its height is given).
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from vlcli.camera import CameraModel
from vlcli.estimation import reverse
from vlcli.estimation.focal import FocalUnobservable
from vlcli.estimation.planar import fit_ground_homography
from vlcli.geometry import look_down_pose
from vlcli.synth.ground_points import ground_references

CAMERA = CameraModel(1280, 720, 900.0, 900.0, 639.5, 359.5)
HEIGHTS_M = (1.0, 2.0, 3.0)
TILTS_DEG = (0.0, 1.0, 2.0, 5.0, 10.0, 20.0, 30.0)
MODES = ("constant", "variable", "focal given", "calibrated")


def trial(height_m, tilt_deg, rng):
    a = rng.uniform(0, 2 * math.pi)
    pose = look_down_pose(*rng.uniform(-1, 1, 2), height_m, rng.uniform(0, 360),
                          tilt_x_deg=tilt_deg * math.cos(a), tilt_y_deg=tilt_deg * math.sin(a))
    refs = ground_references(CAMERA, pose, 16, 0.3, rng)
    fit = fit_ground_homography(refs.world_xy_m, refs.observed_px)
    truth = pose.t_pad_cam_m
    out = {}
    c = reverse.constant_altitude(fit, refs.world_xy_m, CAMERA.size, height_m)
    out["constant"] = np.linalg.norm(c.position_m[:2] - truth[:2])
    try:
        v = reverse.variable_altitude(fit, refs.world_xy_m, CAMERA.size)
        out["variable"] = np.linalg.norm(v.position_m - truth)
    except FocalUnobservable:
        out["variable"] = None
    g = reverse.variable_altitude(fit, refs.world_xy_m, CAMERA.size, focal_px=CAMERA.fx)
    out["focal given"] = np.linalg.norm(g.position_m - truth)
    k = reverse.calibrated(refs.world_xy_m, refs.observed_px, CAMERA)
    out["calibrated"] = np.linalg.norm(k.position_m - truth)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=20)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    print("| height m | tilt deg | constant altitude mm (xy) | variable altitude mm "
          "(answered) | focal given mm | calibrated mm | constant / height % |")
    print("|---|---|---|---|---|---|---|")
    for h in HEIGHTS_M:
        for t in TILTS_DEG:
            errs = {m: [] for m in MODES}
            refused = 0
            for _ in range(args.trials):
                for m, e in trial(h, t, rng).items():
                    if e is None:
                        refused += 1
                    else:
                        errs[m].append(e)
            rmse = {m: 1000 * math.sqrt(np.mean(np.square(e))) if e else None
                    for m, e in errs.items()}
            var = "refused" if rmse["variable"] is None else \
                f"{rmse['variable']:.1f} ({len(errs['variable'])}/{args.trials})"
            worst = 100 * max(errs["constant"]) / h
            print(f"| {h:g} | {t:g} | {rmse['constant']:.1f} | {var} | {rmse['focal given']:.1f} "
                  f"| {rmse['calibrated']:.1f} | {worst:.2f} (worst) |")


if __name__ == "__main__":
    main()
