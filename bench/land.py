"""Landing accuracy and pipeline speed: N seeded trials, each flown with the truth-fed baseline
and through the camera pipeline, for each strategy (precland, servo) on each autopilot flavour
(ardupilot, px4); then the GPS-denied case.

Each trial starts 3-8 m high, up to 2 m off the pad, in wind up to 5 m/s with gusts (seeded).
The baseline takes the target from the simulator's truth instead of the camera (the best the
strategy can do with a perfect sensor); the camera run uses seed 002's camera at 1280x720.
Printed per strategy and flavour: both touchdown error distributions, the share within 10 cm
and the ratio of the means. GPS-denied (``--vision-position``, ``vehicle.gps: false``): the
vehicle takes off from the pad, holds 60 s in 5 m/s wind on vl's vision position (the RMS of
its true horizontal distance from the pad centre), then lands. PX4's estimator settle time is
cut to 5 s (``vehicle.ekf_ready_s``) to keep the run short; nothing else changes.
The truth-fed flights do not draw the camera's images (they never look at them).

By default every flight is in the imperfect world (the scenario's ``real_world`` section,
docs/synth.md): the pad as built from the trial's seed and told to vl as the pad file
``vl make-pad`` writes, vl given a seeded calibration of the rendered camera, a 25 ms rolling
shutter driven by the vehicle's motion, auto-exposure, and either sun (the vehicle's shadow,
glare on the pad, the sun 35-80 degrees high at a random bearing) or, one trial in three, dusk
(3-30 % of daylight). ``--world ideal`` flies the world exactly as the files say.
The trials are ``vl campaign``'s (vlcli.campaign: its default conditions, ``--baseline
truth``), flown on its local process pool; ``--out DIR`` keeps each campaign's directory, and
``--resume`` (with the same ``--out`` and options; ``--trials`` may grow) flies only the trials
missing there: a run stopped by Ctrl-C, or a longer one, goes on in a later session on the
same code. Run: ``python bench/land.py --trials 10`` (``--jobs 2`` flies two at once).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from vlcli.campaign.draw import real_world
from vlcli.campaign.engines import LocalPool
from vlcli.campaign.run import SPEC_FILE, read_spec, run_campaign
from vlcli.campaign.spec import CampaignSpec
from vlcli.land.events import NullSink, Sinks
from vlcli.land.runner import LandOptions
from vlcli.land.sim_run import land_sim
from vlcli.sim.scenario import load_scenario

STRATEGIES = ("precland", "servo")
FLAVOURS = ("ardupilot", "px4")


WORLD = "real"  # or "ideal" (--world)


def stats(errors: list[float]) -> str:
    e = np.array(errors) * 100
    return (f"mean {e.mean():.1f} cm, median {np.median(e):.1f}, p95 {np.percentile(e, 95):.1f}, "
            f"max {e.max():.1f}")


class HoldTruth(NullSink):
    """Keeps the truth's horizontal distance from the pad between the hold's two events."""

    def __init__(self):
        self.holding = False
        self.distances_m: list[float] = []

    def event(self, event):
        phase = (event.data or {}).get("phase")
        if phase == "hold_start":
            self.holding = True
        elif phase == "hold_end":
            self.holding = False

    def record(self, stream, t_s, item):
        if stream == "truth" and self.holding and "pad_ned_m" in item:
            p, pad = np.asarray(item["p_ned_m"]), np.asarray(item["pad_ned_m"])
            self.distances_m.append(float(np.hypot(*(p[:2] - pad[:2]))))


def gps_denied(args) -> None:
    print(f"\nGPS off, --vision-position: take off from the pad, hold {args.hold_s:g} s in "
          f"{args.hold_wind_mps:g} m/s wind (gusts 1 m/s), land")
    for strategy in STRATEGIES:
        for flavour in FLAVOURS:
            for seed in range(args.first_seed, args.first_seed + args.hold_trials):
                world = {"seed": seed, "vehicle.gps": False, "vehicle.autopilot": flavour,
                         "vehicle.ekf_ready_s": 5.0, "wind.speed_mps": args.hold_wind_mps,
                         "wind.from_deg": float(37 * seed % 360), "wind.gust_mps": 1.0}
                if WORLD == "real":
                    world.update(real_world(seed))
                sink = HoldTruth()
                s = land_sim(load_scenario(None, world), Sinks(sink), start_height_m=3.0,
                             strategy=strategy,
                             options=LandOptions(vision_position=True, hold_s=args.hold_s))
                d = np.array(sink.distances_m)
                rms = float(np.sqrt(np.mean(d ** 2))) if d.size else math.nan
                err = s["touchdown_error_m"]
                print(f"  {strategy:8s} {flavour:9s} seed {seed}: hold RMS {rms * 100:.1f} cm "
                      f"(max {d.max() * 100 if d.size else math.nan:.1f}, {d.size} frames), "
                      f"landed {s['landed']}, touchdown "
                      f"{'-' if err is None else f'{err * 100:.1f} cm'}", flush=True)


def _worker_init() -> None:
    import cv2

    cv2.setNumThreads(1)  # the pipeline's figures are for one core


def campaign(args, strategy: str, flavour: str, out: Path) -> list[dict]:
    """One strategy on one flavour: ``vl campaign``'s default conditions (3-8 m high, 0-2 m
    off the pad, 0-5 m/s wind with gusts), each trial truth-fed too; the rows by trial."""
    spec = CampaignSpec(trials=args.trials, seed=args.first_seed, baseline="truth",
                        world=WORLD, strategy=strategy, autopilot=flavour,
                        sets=("vehicle.ekf_ready_s=5.0",), keep_worst=0)
    resume = args.resume and (out / SPEC_FILE).exists()
    if resume:  # the directory's campaign must be this one (it may hold fewer trials)
        held = read_spec(out)
        same = dataclasses.replace(held, trials=spec.trials).to_json() == spec.to_json()
        if not same or held.trials > spec.trials:
            raise SystemExit(f"error: {out} holds another campaign ({held.trials} trials, "
                             f"seed {held.seed}, world {held.world}) than this run's "
                             f"({spec.trials} trials, seed {spec.seed}, world {spec.world})")
    run_campaign(spec, out, lambda: LocalPool(args.jobs), resume=resume, logs=False)
    from vlcli.campaign.store import read_rows

    return sorted(read_rows(out / "rows.csv"), key=lambda r: r["trial"])


def _error(row: dict, prefix: str) -> float:
    err = row[prefix + "touchdown_error_m"]
    return math.inf if err is None else err


def trials(args) -> None:
    compute_ms: list[float] = []
    with tempfile.TemporaryDirectory(prefix="vl-bench-land-") as tmp:
        for strategy in args.strategies.split(","):
            for flavour in args.flavours.split(","):
                row_start = time.perf_counter()
                out = Path(args.out or tmp) / f"{strategy}-{flavour}"
                rows = campaign(args, strategy, flavour, out)
                truth_err = [_error(r, "baseline_") for r in rows]
                vl_err = [_error(r, "") for r in rows]
                landed = [sum(bool(r["baseline_landed"]) for r in rows),
                          sum(bool(r["landed"]) for r in rows)]
                compute_ms += [r["pipeline_ms_median"] for r in rows
                               if r["pipeline_ms_median"] is not None]
                for r, t_err, v_err in zip(rows, truth_err, vl_err):
                    print(f"{strategy} {flavour} seed {r['seed']}: start "
                          f"{r['start_height_m']:.1f} m, pad {r['offset_m']:.2f} m off, wind "
                          f"{r['wind_mps']:.1f} m/s, {r['world']}: truth-fed "
                          f"{t_err * 100:6.1f} cm, vl {v_err * 100:6.1f} cm", flush=True)
                n = len(rows)
                within = sum(e <= 0.10 for e in vl_err)
                print(f"\n== {strategy} on {flavour}: {n} trials "
                      f"({time.perf_counter() - row_start:.0f} s; rows in {out})")
                print(f"truth-fed: landed {landed[0]}/{n}; {stats(truth_err)}")
                print(f"vl camera: landed {landed[1]}/{n}; {stats(vl_err)}; within 10 cm "
                      f"{within}/{n} ({100 * within / n:.0f} %)")
                print(f"ratio of means vl / truth-fed: "
                      f"{np.mean(vl_err) / max(1e-9, np.mean(truth_err)):.2f}\n", flush=True)
    med = statistics.median(compute_ms)
    print(f"pipeline at 1280x720 (detect + estimate + filter, one thread): median "
          f"{med:.1f} ms a frame, {1000 / med:.0f} Hz")


def main() -> None:
    _worker_init()
    ap = argparse.ArgumentParser()
    ap.add_argument("--trials", type=int, default=10)
    ap.add_argument("--first-seed", type=int, default=100)
    ap.add_argument("--jobs", type=int, default=1,
                    help="flights at once, each in its own process")
    ap.add_argument("--strategies", default=",".join(STRATEGIES))
    ap.add_argument("--flavours", default=",".join(FLAVOURS))
    ap.add_argument("--hold-s", type=float, default=60.0)
    ap.add_argument("--hold-wind-mps", type=float, default=5.0)
    ap.add_argument("--hold-trials", type=int, default=1)
    ap.add_argument("--skip-trials", action="store_true")
    ap.add_argument("--out", help="keep each strategy and flavour's campaign directory here "
                    "(rows, report.html); default: a temporary one")
    ap.add_argument("--resume", action="store_true",
                    help="with --out: fly only the trials its campaign directories are missing "
                    "(an interrupted run, or more --trials); the rows already there are kept")
    ap.add_argument("--world", choices=("real", "ideal"), default="real",
                    help="real: the imperfect world (default); ideal: exactly as the files say")
    args = ap.parse_args()
    if args.resume and not args.out:
        ap.error("--resume needs --out (the directory of the run to go on with)")
    global WORLD
    WORLD = args.world
    print(f"world: {WORLD}", flush=True)
    wall = time.perf_counter()
    if not args.skip_trials:
        trials(args)
    if args.hold_trials > 0:
        gps_denied(args)
    print(f"\n({time.perf_counter() - wall:.0f} s)")


if __name__ == "__main__":
    main()
