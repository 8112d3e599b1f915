"""How well `vl sim`'s vehicle holds over the pad on vision alone (`--no-gps`), against the same
hold with GPS, in the same run: the truth-fed baseline for issue 11's GPS-denied figures.

    python bench/sim_hold.py [--seconds 60] [--wind-mps 5] [--gust-mps 2] [--seeds 3]

Each trial: take off to 4 m over the pad (the companion's setpoint is the pad's centre in the
pad's frame), hold for ``--seconds`` in wind and turbulence, land. Vision: the true pose relative
to the pad at 30 Hz, stamped 50 ms before it is sent (as a camera pipeline's latency), with
1 cm of Gaussian noise and that variance in its covariance. Rows: horizontal RMS and max error
over the hold, and the touchdown error, for ArduPilot and PX4 flavours, GPS on and off.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections import deque
from pathlib import Path

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mav

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from support.sim_client import Driver, horizontal_m  # noqa: E402

LATENCY_S, NOISE_M, RATE_HZ, HEIGHT_M = 0.05, 0.01, 30.0, 4.0


def trial(autopilot: str, gps: bool, seed: int, seconds: float, wind: float, gust: float):
    d = Driver({"seed": seed, "vehicle.autopilot": autopilot, "vehicle.gps": gps,
                "vehicle.ekf_ready_s": 1.0, "wind.speed_mps": wind, "wind.gust_mps": gust,
                "wind.from_deg": 270.0, "start.north_m": -1.0})
    rng = np.random.default_rng(seed)
    pad = d.pad_ned_m()
    pending: deque = deque()  # (send at, capture time, relative position)

    def camera():
        pending.append((d.t_s + LATENCY_S, d.t_s, d.true_ned_m() - pad
                        + rng.normal(0, NOISE_M, 3)))

    capture = d.every(1 / RATE_HZ, camera)
    # with GPS the local frame is the world's: the pad's centre is at the pad's position
    target = np.zeros(3) if not gps else pad.copy()
    target[2] = (0.0 if not gps else pad[2]) - HEIGHT_M

    def companion():
        capture()
        while pending and pending[0][0] <= d.t_s + 1e-9:
            _, t_cap, rel = pending.popleft()
            cov = [0.0] * 21
            cov[0] = cov[6] = cov[11] = NOISE_M ** 2
            d.m.mav.vision_position_estimate_send(int(t_cap * 1e6), *rel, 0, 0, 0, cov, 0)
        if round(d.t_s * 100) % 10 == 0:
            d.m.mav.set_position_target_local_ned_send(0, 1, 1, mav.MAV_FRAME_LOCAL_NED,
                                                       0b110111111000, *target, 0, 0, 0, 0,
                                                       0, 0, 0, 0)
    try:
        d.pump(4.0, each=companion)
        if autopilot == "px4":
            assert d.set_mode(6) == 0 and d.arm() == 0
        else:
            assert d.set_mode(4) == 0 and d.arm() == 0
            assert d.command(mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, 0, 0, HEIGHT_M) == 0
        d.pump(15.0, each=companion)
        errors = []
        d.pump(seconds, each=lambda: (companion(),
                                      errors.append(horizontal_m(d.true_ned_m(), pad))))
        assert d.set_mode(4, 6) == 0 if autopilot == "px4" else d.set_mode(9) == 0
        d.pump(60.0, each=companion, until=lambda: not d.vehicle.armed)
        # the landing (turbulence can hop the vehicle on the ground before takeoff)
        touchdown = horizontal_m(d.vehicle.body.touchdowns[-1]["p_ned_m"], pad)
        e = np.array(errors)
        return float(np.sqrt(np.mean(e * e))), float(e.max()), touchdown
    finally:
        d.close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--wind-mps", type=float, default=5.0)
    ap.add_argument("--gust-mps", type=float, default=2.0)
    ap.add_argument("--seeds", type=int, default=3)
    args = ap.parse_args()
    print(f"# hold over the pad, {args.seconds:g} s in {args.wind_mps:g} m/s wind, "
          f"{args.gust_mps:g} m/s turbulence, {args.seeds} seeds (means)\n")
    print("| autopilot | GPS | hold RMS (m) | hold max (m) | touchdown (m) | RMS / GPS RMS |")
    print("|---|---|---|---|---|---|")
    for autopilot in ("ardupilot", "px4"):
        rows = {}
        for gps in (True, False):
            runs = [trial(autopilot, gps, seed, args.seconds, args.wind_mps, args.gust_mps)
                    for seed in range(1, args.seeds + 1)]
            rows[gps] = np.mean(np.array(runs), axis=0)
        for gps in (True, False):
            rms, mx, td = rows[gps]
            print(f"| {autopilot} | {'on' if gps else 'off (vision)'} | {rms:.3f} | {mx:.3f} | "
                  f"{td:.3f} | {rms / rows[True][0]:.2f} |")


if __name__ == "__main__":
    main()
