"""How fast `vl sim` runs: simulated seconds per wall-clock second, unpaced, and the sim
camera's frame time, each against a baseline measured in the same run.

    python bench/sim.py [--seconds 60]

Rows:
- physics: the vehicle alone (Vehicle.step at 200 Hz: rigid body, ArduCopter's position
  controller at 100 Hz, precision-landing estimator, hovering in 4 m/s wind with SITL's
  turbulence): the baseline;
- server: the whole tick (the `--default-streams` set plus SIM_STATE and ATTITUDE at 50 Hz,
  written to a loopback TCP client that only drains its socket), unpaced;
- server + link: the same with vl's own Link reading it in the same process (as `vl land
  --sim` runs), sending precision-landing targets at 25 Hz;
- camera: one sim-camera frame (aruco-8 at 1.5 m) without effects, with vlcli.synth's
  default effects, and with motion blur, against one bare vlcli.synth.render call with the
  same pose.
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def physics(seconds: float) -> float:
    from vlcli.sim.scenario import load_scenario
    from vlcli.sim.server import build_vehicle

    sc = load_scenario(overrides={"vehicle.ekf_ready_s": 0, "wind.speed_mps": 4,
                                  "wind.gust_mps": 1})
    v = build_vehicle(sc, np.random.default_rng(1))
    v.set_mode(4)
    v.arm()
    v.takeoff(5)
    t0 = time.perf_counter()
    for _ in range(int(seconds * 200)):
        v.step()
    return seconds / (time.perf_counter() - t0)


def server_alone(seconds: float) -> float:
    import socket
    import threading

    from vlcli.sim.scenario import load_scenario
    from vlcli.sim.server import DEFAULT_RATES_HZ, SimServer

    sc = load_scenario(overrides={"vehicle.ekf_ready_s": 0, "wind.speed_mps": 4,
                                  "wind.gust_mps": 1})
    with SimServer(sc, ["tcpin:127.0.0.1:0"]) as srv:
        ep = srv.endpoints[0]
        host, port = ep.address.split(":")[1:]
        sock = socket.create_connection((host, int(port)))

        def drain():
            while True:
                try:
                    if not sock.recv(1 << 16):
                        return
                except OSError:
                    return
        threading.Thread(target=drain, daemon=True).start()
        ep.rates_hz.update(DEFAULT_RATES_HZ)
        ep.rates_hz.update({"ATTITUDE": 50.0, "SIM_STATE": 50.0, "LOCAL_POSITION_NED": 20.0,
                            "DISTANCE_SENSOR": 20.0})
        srv.vehicle.set_mode(4)
        srv.vehicle.arm()
        srv.vehicle.takeoff(5)
        t0 = time.perf_counter()
        for _ in range(int(seconds * 100)):
            srv.tick()
        rate = seconds / (time.perf_counter() - t0)
        sock.close()
        return rate


def server_and_link(seconds: float) -> float:
    from vlcli.mavlink.link import Link
    from vlcli.sim.scenario import load_scenario
    from vlcli.sim.server import SimServer

    sc = load_scenario(overrides={"vehicle.ekf_ready_s": 0, "wind.speed_mps": 4,
                                  "wind.gust_mps": 1})
    with SimServer(sc, ["tcpin:127.0.0.1:0"], speedup=1000) as srv:
        srv.start(duration_s=2.0)
        with Link.open(srv.endpoints[0].address) as link:
            link.request_streams()
            link.request_message_interval("SIM_STATE", 50, wait_s=2)
            link.set_mode("GUIDED")
            link.arm()
            link.takeoff(5)
            srv._thread.join()
            t0 = time.perf_counter()
            ticks = int(seconds * 100)
            for i in range(ticks):
                if i % 4 == 0:
                    link.send_landing_target(position_m=(0.1, 0.2, 5.0), distance_m=5.0)
                srv.tick()
            return seconds / (time.perf_counter() - t0)


def camera() -> dict[str, float]:
    """Best-of-5 seconds per 1280x720 frame: bare render, then the sim camera's variants."""
    from vlcli.camera.file import load_camera
    from vlcli.pad.resolve import resolve_pad
    from vlcli.sim.camera_source import BodyCamera, TruePose
    from vlcli.frames import PadPlacement
    from vlcli.synth.effects import Effects
    from vlcli.synth.render import render
    from vlcli.synth.target import PlanarTarget

    cam, pad = load_camera("seed-002"), resolve_pad("aruco-8")
    placement = PadPlacement(0.3, -0.2, 0.1, 20.0)
    truth = TruePose(0.0, np.array([0.0, 0.0, -1.4]), np.eye(3), np.array([2.0, 0.0, 0.0]),
                     np.zeros(3))
    views = {
        "sim camera, no effects": BodyCamera(cam, pad, placement),
        "sim camera, effects on": BodyCamera(cam, pad, placement, effects=Effects(
            background=96.0)),
        "sim camera, effects + 10 ms motion blur (5 renders)": BodyCamera(
            cam, pad, placement, effects=Effects(background=96.0), exposure_s=0.01),
    }
    target = PlanarTarget.from_pad(pad)
    pose = views["sim camera, no effects"].pose_of(truth)
    runs = {"bare render (fast, oversample 2)": lambda: render(
        target, cam, pose, oversample=2, background=96.0, mode="fast")}
    runs.update({name: (lambda v=v: v.render(truth)) for name, v in views.items()})
    best = {}
    for name, run in runs.items():
        run()  # warm the caches
        times = []
        for _ in range(5):
            t0 = time.perf_counter()
            run()
            times.append(time.perf_counter() - t0)
        best[name] = min(times)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0, help="simulated seconds per row")
    args = ap.parse_args()
    base = physics(args.seconds)
    alone = server_alone(args.seconds)
    full = server_and_link(args.seconds)
    frames = camera()
    print(f"# vl sim benchmark: {args.seconds:g} simulated s per row\n")
    print("| run | x real time | ratio to physics |")
    print("|---|---|---|")
    print(f"| physics only (200 Hz) | {base:.1f} | 1.00 |")
    print(f"| server tick, 50 Hz SIM_STATE to a TCP client | {alone:.1f} | {alone / base:.2f} |")
    print(f"| server tick + vl's Link in the same process | {full:.1f} | {full / base:.2f} |")
    print("\n| 1280x720 frame, aruco-8 at 1.5 m | ms | ratio to bare render |")
    print("|---|---|---|")
    bare = next(iter(frames.values()))
    for name, seconds in frames.items():
        print(f"| {name} | {1000 * seconds:.1f} | {seconds / bare:.2f} |")


if __name__ == "__main__":
    main()
