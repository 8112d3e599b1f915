"""Landing accuracy and pipeline speed: N seeded trials flown twice on the same seed.

Each trial starts 3-8 m high, up to 2 m off the pad, in wind up to 5 m/s with gusts (seeded).
It is flown once with LANDING_TARGET from the simulator's truth (the best the autopilot can do
with a perfect sensor: the baseline) and once through the camera pipeline (seed 002's camera,
1280x720). Prints both touchdown error distributions, their ratio, and the pipeline's median
time per frame and rate. Run: ``python bench/land.py --trials 20``.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import numpy as np

from vlcli.land.events import Sinks
from vlcli.land.sim_run import land_sim
from vlcli.sim.scenario import load_scenario


def trial(seed: int) -> tuple[dict, float]:
    rng = np.random.default_rng([seed, 2026])
    r, a = 2.0 * math.sqrt(rng.random()), rng.uniform(0, 2 * math.pi)
    overrides = {"seed": seed, "pad.north_m": r * math.cos(a), "pad.east_m": r * math.sin(a),
                 "wind.speed_mps": float(rng.uniform(0, 5)), "wind.from_deg": float(rng.uniform(0, 360)),
                 "wind.gust_mps": float(rng.uniform(0, 1.5))}
    return overrides, float(rng.uniform(3, 8))


def stats(errors: list[float]) -> str:
    e = np.array(errors) * 100
    return (f"mean {e.mean():.1f} cm, median {np.median(e):.1f}, p95 {np.percentile(e, 95):.1f}, "
            f"max {e.max():.1f}")


def main() -> None:
    import cv2

    cv2.setNumThreads(1)  # the pipeline's figures are for one core
    ap = argparse.ArgumentParser()
    ap.add_argument("--trials", type=int, default=20)
    ap.add_argument("--first-seed", type=int, default=100)
    args = ap.parse_args()
    truth_err, vl_err, compute_ms, landed = [], [], [], [0, 0]
    wall = time.perf_counter()
    for seed in range(args.first_seed, args.first_seed + args.trials):
        overrides, height = trial(seed)
        row = []
        for k, truth_fed in enumerate((True, False)):
            s = land_sim(load_scenario(None, overrides), Sinks(), start_height_m=height,
                         truth_fed=truth_fed)
            err = s["touchdown_error_m"] if s["touchdown_error_m"] is not None else math.inf
            (truth_err if truth_fed else vl_err).append(err)
            landed[k] += bool(s["landed"])
            if not truth_fed and s["pipeline_ms_median"] is not None:
                compute_ms.append(s["pipeline_ms_median"])
            row.append(f"{err * 100:6.1f} cm")
        print(f"seed {seed}: start {height:.1f} m, pad {math.hypot(overrides['pad.north_m'], overrides['pad.east_m']):.2f} m off, "
              f"wind {overrides['wind.speed_mps']:.1f} m/s: truth-fed {row[0]}, vl {row[1]}",
              flush=True)
    n = args.trials
    within = sum(e <= 0.10 for e in vl_err)
    print(f"\n{n} trials ({time.perf_counter() - wall:.0f} s)")
    print(f"truth-fed: landed {landed[0]}/{n}; {stats(truth_err)}")
    print(f"vl camera: landed {landed[1]}/{n}; {stats(vl_err)}; within 10 cm {within}/{n} "
          f"({100 * within / n:.0f} %)")
    print(f"ratio of means vl / truth-fed: {np.mean(vl_err) / max(1e-9, np.mean(truth_err)):.2f}")
    med = statistics.median(compute_ms)
    print(f"pipeline at 1280x720 (detect + estimate + filter, one thread): median {med:.1f} ms "
          f"a frame, {1000 / med:.0f} Hz")


if __name__ == "__main__":
    main()
