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
Run: ``python bench/land.py --trials 10`` (``--jobs 2`` flies two at once).
"""

from __future__ import annotations

import argparse
import math
import multiprocessing
import statistics
import time

import numpy as np

from vlcli.land.events import NullSink, Sinks
from vlcli.land.runner import LandOptions
from vlcli.land.sim_run import land_sim
from vlcli.sim.scenario import load_scenario

STRATEGIES = ("precland", "servo")
FLAVOURS = ("ardupilot", "px4")


WORLD = "real"  # or "ideal" (--world)


def trial(seed: int) -> tuple[dict, float]:
    rng = np.random.default_rng([seed, 2026])
    r, a = 2.0 * math.sqrt(rng.random()), rng.uniform(0, 2 * math.pi)
    overrides = {"seed": seed, "pad.north_m": r * math.cos(a), "pad.east_m": r * math.sin(a),
                 "wind.speed_mps": float(rng.uniform(0, 5)),
                 "wind.from_deg": float(rng.uniform(0, 360)),
                 "wind.gust_mps": float(rng.uniform(0, 1.5))}
    height = float(rng.uniform(3, 8))
    if WORLD == "real":
        overrides.update(real_world(seed))
    return overrides, height


def real_world(seed: int) -> dict:
    """The imperfect world of one trial: sun (shadow, glare) or, one trial in three, dusk."""
    rng = np.random.default_rng([seed, 17])
    world = {"real_world.enabled": True,
             "real_world.sun_elevation_deg": float(rng.uniform(35, 80)),
             "real_world.sun_azimuth_deg": float(rng.uniform(0, 360))}
    if rng.uniform() < 1 / 3:
        world.update({"real_world.light_level": float(rng.uniform(0.03, 0.3)),
                      "real_world.shadow_depth": 0.0, "real_world.glare_level": 0.0})
    else:
        world["real_world.glare_level"] = float(rng.uniform(30, 90))
    return world


def world_label(overrides: dict) -> str:
    if not overrides.get("real_world.enabled"):
        return "ideal"
    light = overrides.get("real_world.light_level")
    return f"dusk {light:.2f}" if light is not None else "sun"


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


def fly(job: tuple[str, str, int, bool, str]) -> tuple[float, bool, float | None]:
    """One flight: (touchdown error or inf, landed, pipeline median ms)."""
    global WORLD
    strategy, flavour, seed, truth_fed, WORLD = job
    overrides, height = trial(seed)
    overrides["vehicle.autopilot"] = flavour
    overrides["vehicle.ekf_ready_s"] = 5.0
    s = land_sim(load_scenario(None, overrides), Sinks(), start_height_m=height,
                 truth_fed=truth_fed, strategy=strategy)
    err = s["touchdown_error_m"]
    return (math.inf if err is None else err), bool(s["landed"]), s["pipeline_ms_median"]


def _worker_init() -> None:
    import cv2

    cv2.setNumThreads(1)  # the pipeline's figures are for one core


def trials(args) -> None:
    seeds = range(args.first_seed, args.first_seed + args.trials)
    compute_ms: list[float] = []
    pool = multiprocessing.get_context("spawn").Pool(args.jobs, _worker_init) \
        if args.jobs > 1 else None
    try:
        for strategy in args.strategies.split(","):
            for flavour in args.flavours.split(","):
                jobs = [(strategy, flavour, seed, tf, WORLD) for seed in seeds
                        for tf in (True, False)]
                flown = pool.imap(fly, jobs) if pool is not None else map(fly, jobs)
                truth_err, vl_err, landed = [], [], [0, 0]
                row_start = time.perf_counter()
                for seed in seeds:
                    (t_err, t_landed, _), (v_err, v_landed, ms) = next(flown), next(flown)
                    truth_err.append(t_err)
                    vl_err.append(v_err)
                    landed[0] += t_landed
                    landed[1] += v_landed
                    if ms is not None:
                        compute_ms.append(ms)
                    overrides, height = trial(seed)
                    print(f"{strategy} {flavour} seed {seed}: start {height:.1f} m, pad "
                          f"{math.hypot(overrides['pad.north_m'], overrides['pad.east_m']):.2f} "
                          f"m off, wind {overrides['wind.speed_mps']:.1f} m/s, "
                          f"{world_label(overrides)}: truth-fed "
                          f"{t_err * 100:6.1f} cm, vl {v_err * 100:6.1f} cm", flush=True)
                n = args.trials
                within = sum(e <= 0.10 for e in vl_err)
                print(f"\n== {strategy} on {flavour}: {n} trials "
                      f"({time.perf_counter() - row_start:.0f} s)")
                print(f"truth-fed: landed {landed[0]}/{n}; {stats(truth_err)}")
                print(f"vl camera: landed {landed[1]}/{n}; {stats(vl_err)}; within 10 cm "
                      f"{within}/{n} ({100 * within / n:.0f} %)")
                print(f"ratio of means vl / truth-fed: "
                      f"{np.mean(vl_err) / max(1e-9, np.mean(truth_err)):.2f}\n", flush=True)
    finally:
        if pool is not None:
            pool.close()
            pool.join()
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
    ap.add_argument("--world", choices=("real", "ideal"), default="real",
                    help="real: the imperfect world (default); ideal: exactly as the files say")
    args = ap.parse_args()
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
