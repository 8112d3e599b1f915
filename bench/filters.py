"""Filter benchmark (issue 10, item 5): what ``kf`` buys over ``none`` (the raw measurement)
on the tests' synthetic flights, its consistency, and its time per update against ``none``'s
in the same run.

    python bench/filters.py            # 40 flights of 150 frames at 30 Hz
    python bench/filters.py --quick

Flights: tests/support/filter_flights.py (pad relative motion from the filter's own model, white
acceleration 1 (m/s^2)/sqrt(Hz), 5-8 m high at the start, vehicle rolling +-6 deg and pitching
+-4 deg, pose noise 0.3 % of the range across and 1 % along the line of sight, attitude noise
0.5 deg). Errors are taken after the first second (the filter's start-up).
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))
sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests"))  # support: test-only helpers


def run(name, flights, config):
    from vlcli import plugins

    factory = plugins.registry().get("filters", name).factory
    errors, nees, seconds, refused = [], [], 0.0, 0
    for steps in flights:
        f = factory(config)
        for k, step in enumerate(steps):
            t0 = time.perf_counter()
            refused += not f.update(step.measurement)
            s = f.state
            seconds += time.perf_counter() - t0
            if k >= 30:
                errors.append(s.position_ned_m - step.x_true[:3])
                e = np.concatenate([s.position_ned_m, s.velocity_ned_mps]) - step.x_true
                nees.append(float(e @ np.linalg.solve(s.covariance, e)))
    n = sum(len(s) for s in flights)
    errors = np.array(errors)
    return {"rms_m": np.sqrt(np.mean(errors**2, axis=0)), "nees": float(np.mean(nees)),
            "us_per_update": 1e6 * seconds / n, "refused": refused, "updates": n}


def main() -> None:
    from vlcli.filtering import FilterConfig
    from support.filter_flights import fly

    parser = argparse.ArgumentParser()
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    runs = 5 if args.quick else 40
    rng = np.random.default_rng(0)
    flights = [fly(seed=1000 + r, n=150, start=(rng.uniform(-1, 1), rng.uniform(-1, 1),
                                                 rng.uniform(5, 8)))
               for r in range(runs)]
    config = FilterConfig()
    base = run("none", flights, config)
    kf = run("kf", flights, config)
    print(f"{runs} flights x 150 frames (30 Hz); errors after the first second")
    print(f"{'filter':8} {'rms N/E/D mm':>18} {'NEES(6)':>8} {'us/update':>10} {'refused':>8}")
    for name, r in (("none", base), ("kf", kf)):
        rms = "/".join(f"{1000 * v:.1f}" for v in r["rms_m"])
        print(f"{name:8} {rms:>18} {r['nees']:8.2f} {r['us_per_update']:10.1f} "
              f"{r['refused']:>5}/{r['updates']}")
    ratio = np.linalg.norm(kf["rms_m"]) / np.linalg.norm(base["rms_m"])
    print(f"kf / none: 3D rms error x{ratio:.2f}, time per update x"
          f"{kf['us_per_update'] / base['us_per_update']:.1f}")
    print("(none's NEES counts its velocity as zero with a huge variance: only the position "
          "part is meaningful there)")


if __name__ == "__main__":
    main()
