"""A recorded `vl land --sim` flight for the replay tests and bench (the land loop with the
recorder as its sink, as `vl land --sim` records)."""

from __future__ import annotations

from pathlib import Path


def record_sim_flight(log_dir: Path, *, filter: str = "kf", estimator: str = "joint",
                      seed: int = 3, width_px: int = 640, height_px: int = 360,
                      start_height_m: float = 3.0, overrides: dict | None = None) -> dict:
    """Flies one landing at maximum speedup into ``log_dir``; returns its summary."""
    from vlcli.camera.file import load_camera
    from vlcli.frames import CameraMount
    from vlcli.land.events import Sinks
    from vlcli.land.recorder import Recorder
    from vlcli.land.sim_run import land_sim
    from vlcli.pad.resolve import resolve_pad
    from vlcli.sim.scenario import load_scenario

    scenario = load_scenario(None, {"seed": seed, "camera.width_px": width_px,
                                    "camera.height_px": height_px, **(overrides or {})})
    c = scenario.camera
    camera = load_camera(c.model).scaled(c.width_px, c.height_px)
    mount = CameraMount(c.roll_deg, c.pitch_deg, c.yaw_deg, c.forward_m, c.right_m, c.down_m)
    config = {"detector": "aruco", "estimator": estimator, "filter": filter, "mount": mount,
              "seed": seed, "start_height_m": start_height_m}
    recorder = Recorder(log_dir, config=config, pad=resolve_pad(scenario.pad.name),
                        camera=camera, sim=True)
    try:
        return land_sim(scenario, Sinks(recorder), start_height_m=start_height_m,
                        estimator=estimator, filter=filter)
    finally:
        recorder.close()
