"""``vl land --device ...``: a real autopilot (or ArduPilot's SITL, or a separate ``vl sim``)."""

from __future__ import annotations

from vlcli.errors import InputError
from vlcli.frames import CameraMount
from vlcli.land.clock import WallClock
from vlcli.pipeline.pipeline import Pipeline
from vlcli.land.runner import LandOptions, Runner
from vlcli.land.sim_run import controller_from
from vlcli.land.sources import host_to_vehicle_clock, polling
from vlcli.mavlink.link import Link


def open_source(spec: str, camera, *, link, scenario=None):
    """The camera source for ``--source SPEC`` (vlcli.camera.sources); ``sim`` renders from the
    vehicle's SIM_STATE over ``link`` (ArduPilot SITL, vl sim) with the scenario's placement."""
    from vlcli.camera.sources import open_source as open_camera

    if spec == "sim":
        return open_camera("sim", camera, link=link, scenario=scenario)
    return open_camera(spec, camera)


def land_device(device: str, source: str, *, pad, camera, mount: CameraMount, sinks,
                options: LandOptions, baud: int = 115200, signing_key=None, scenario=None,
                detector: str = "aruco", estimator: str = "joint", filter: str = "none",
                strategy: str = "precland", heartbeat_timeout_s: float = 10.0,
                controller_config: dict | None = None, tracking: bool = True) -> dict:
    controller = controller_from(strategy, config=controller_config)
    link = Link.open(device, baud=baud, signing_key=signing_key,
                     heartbeat_timeout_s=heartbeat_timeout_s)
    cam = None
    try:
        raw = open_source(source, camera, link=link, scenario=scenario)
        cam = polling(raw, host_to_vehicle_clock(link))
        camera_model = camera if camera is not None else getattr(raw, "camera", None)
        if camera_model is None:
            raise InputError("give the camera model (--camera FILE|PRESET)", field="--camera")
        pipeline = Pipeline.from_plugins(pad, camera_model, mount, detector=detector,
                                         estimator=estimator, filter=filter,
                                         tracking=tracking)
        runner = Runner(link, cam, pipeline, controller, WallClock(), sinks, options,
                        device=device, source=source, strategy=strategy)
        result = runner.run()
        runner.finish()
    finally:
        if cam is not None:
            cam.close()
        link.close()
    return {"event": "summary", "landed": result.landed, "state": result.state,
            "duration_s": round(result.end_t_s - result.start_t_s, 3), "frames": result.frames,
            "latency_ms_median": None if result.latency_ms_median is None
            else round(result.latency_ms_median, 2),
            "latency_budget_ms": result.latency_budget_ms or None, "outcome": result.outcome}
