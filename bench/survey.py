"""Landing on a pad as built, told the pad file or the pad `vl survey-pad` made of it.

Each seed: vl sim renders aruco-8 as hand-taped A4 sheets (vlcli.synth.as_built: each taped
joint off by ``--joint-mm`` per axis and 0.05 deg, a 0.2 % print scale error, 2 mm curl) with
the rest of the real world on (the estimator's camera a seeded calibration of the true one,
rolling shutter, auto-exposure, shadow, glare: the scenario's ``real_world`` section). Six
photos of that same pad (curl included) from a 2 MP survey camera, surveyed with a seeded
calibration of it (not the truth), give the surveyed pad file. Then the same landing (bench/
land.py's start, wind and pad offset for the seed) is flown three times, the pipeline told:

- ``nominal``: the pad file as printed (what vl land uses without a survey),
- ``surveyed``: the file vl survey-pad wrote,
- ``as built``: the exact pad as built (flat): the floor, what a perfect survey would give.

Per flight: the touchdown error, the share of frames with markers whose pose the validity
gate accepted, and the median horizontal error of vl's camera position against the truth (all
frames, and below 1.5 m where the pad's errors weigh most); the summary averages the seeds. The gap the displacement opened
is nominal minus as built; the survey closes it when surveyed is as built.
Run: ``python bench/survey.py --seeds 3`` (one flight at a time).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))
sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests"))  # support: test-only helpers

from vlcli.land.events import NullSink, Sinks
from vlcli.land.sim_run import land_sim
from vlcli.sim.scenario import load_scenario

LOW_M = 1.5


class Errors(NullSink):
    """vl's camera position against the truth, frame by frame, and the gate's acceptances."""

    def __init__(self):
        self.seen = self.posed = 0
        self.truth: dict[float, dict] = {}
        self.estimates: dict[float, object] = {}

    def record(self, stream, t_s, item):
        if stream == "detections" and item:
            self.seen += 1
        elif stream == "estimates":
            self.posed += 1
            self.estimates[t_s] = item
        elif stream == "truth":
            self.truth[t_s] = item

    def median_mm(self, below_m: float = math.inf) -> float:
        d = [np.hypot(*(np.asarray(e.t_pad_cam_m)[:2] - np.asarray(self.truth[t]["t_pad_cam_m"])[:2]))
             for t, e in self.estimates.items()
             if t in self.truth and self.truth[t]["t_pad_cam_m"][2] < below_m]
        return float(np.median(d) * 1000) if d else math.nan


def survey(scenario, folder: Path):
    """The pad the simulator renders for ``scenario`` and the file vl survey-pad makes of it."""
    from support.survey_photos import SURVEY_CAMERA, render_photos

    from vlcli.camera.file import save_camera
    from vlcli.pad.resolve import resolve_pad
    from vlcli.sim.camera_source import real_world, scenario_camera
    from vlcli.survey.run import survey_pad
    from vlcli.synth.calibration_error import calibration_of

    world = real_world(scenario, scenario_camera(scenario), resolve_pad(scenario.pad.name))
    paths, _ = render_photos(world["pad"], folder, seed=scenario.seed, surface=world["surface"])
    camera = folder / "survey-camera.yaml"
    save_camera(calibration_of(SURVEY_CAMERA, scenario.seed + 1000), camera)
    result = survey_pad([str(p) for p in paths], pad=scenario.pad.name, camera=str(camera),
                        output=folder / "surveyed.yaml")
    return world["pad"], result


def main() -> None:
    from land import trial  # bench/land.py: the same start, wind and pad offset per seed

    from vlcli.pad.file import load_pad_file

    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--first-seed", type=int, default=100)
    ap.add_argument("--joint-mm", type=float, default=1.5,
                    help="each taped joint's misplacement per axis (1.5: markers 1-5 mm off)")
    ap.add_argument("--strategy", default="precland")
    args = ap.parse_args()
    wall = time.perf_counter()
    totals: dict[str, list] = {}
    for seed in range(args.first_seed, args.first_seed + args.seeds):
        overrides, height = trial(seed)
        overrides.update({"real_world.enabled": True, "real_world.pad_joint_mm": args.joint_mm,
                          "vehicle.ekf_ready_s": 5.0})
        scenario = load_scenario(None, overrides)
        with tempfile.TemporaryDirectory() as tmp:
            truth_pad, surveyed = survey(scenario, Path(tmp))
            surveyed_pad = load_pad_file(surveyed.output)
        off = max(m.offset_m for m in surveyed.markers) * 1000
        print(f"seed {seed}: markers up to {off:.1f} mm off (surveyed, {surveyed.adjustment.rms_px:.2f}"
              f" px RMS); {surveyed.verdict.text[:90]}...", flush=True)
        for arm, pad in (("nominal", None), ("surveyed", surveyed_pad), ("as built", truth_pad)):
            sink = Errors()
            s = land_sim(scenario, Sinks(sink), start_height_m=height, strategy=args.strategy,
                         pad=pad)
            err = s["touchdown_error_m"]
            row = (math.inf if err is None else err * 100, sink.posed / max(sink.seen, 1),
                   sink.median_mm(), sink.median_mm(LOW_M))
            totals.setdefault(arm, []).append(row)
            print(f"  {arm:9s} touchdown {row[0]:5.1f} cm, gate accepted {100 * row[1]:5.1f} % "
                  f"of {sink.seen} frames, position error median {row[2]:5.1f} mm "
                  f"(below {LOW_M:g} m: {row[3]:5.1f} mm)", flush=True)
    print(f"\n== {args.seeds} seeds, joints {args.joint_mm:g} mm, {args.strategy}: means")
    for arm, rows in totals.items():
        r = np.array(rows)
        print(f"  {arm:9s} touchdown {np.mean(r[:, 0]):5.1f} cm, gate accepted "
              f"{100 * np.mean(r[:, 1]):5.1f} %, position error median {np.nanmean(r[:, 2]):5.1f} "
              f"mm (below {LOW_M:g} m: {np.nanmean(r[:, 3]):5.1f} mm)")
    print(f"\n({time.perf_counter() - wall:.0f} s)")


if __name__ == "__main__":
    main()
