"""``vl land --sim``: the built-in simulator in this process, in lockstep with the landing loop.

The simulator serves MAVLink on a local TCP port exactly as it does for any client; the run
connects to it with the same Link, camera source (``sim``, rendering from SIM_STATE), pipeline,
controller and runner as a real flight. Only the clock differs: the loop lets simulated time
pass (vlcli.sim.lockstep), frames come at the scenario's camera rate in simulated time and each
frame's processing is charged to the simulated clock as a fixed modelled time, so a seed lands
in the same place at any ``--speedup``. vl arms and takes off here because ``--sim`` says so.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from vlcli import plugins
from vlcli.errors import InputError
from vlcli.frames import CameraMount
from vlcli.land.camera_faults import CameraFaults, FaultyCamera
from vlcli.land.clock import LockstepClock
from vlcli.land.events import Event
from vlcli.pipeline.pipeline import Pipeline
from vlcli.land.runner import LandOptions, Runner
from vlcli.land.sources import polling
from vlcli.mavlink.link import Link
from vlcli.sim.camera_source import sim_camera_from_scenario
from vlcli.sim.lockstep import Lockstep
from vlcli.sim.scenario import Scenario
from vlcli.sim.server import SimServer


def controller_from(strategy: str, registry=None, config: dict | None = None):
    registry = registry or plugins.registry()
    try:
        found = registry.get("controllers", strategy)
    except InputError as exc:
        raise InputError(str(exc), field="--strategy") from None
    return found.factory(config or {})


def land_sim(scenario: Scenario, sinks, *, speedup: float = math.inf, start_height_m: float = 5.0,
             options: LandOptions | None = None, camera_faults: CameraFaults = CameraFaults(),
             detector: str = "aruco", estimator: str = "joint", filter: str = "none",
             strategy: str = "precland", camera=None, truth_fed: bool = False,
             controller_config: dict | None = None, pad=None,
             tracking: bool = False) -> dict:
    """Fly one landing; returns the summary (``event: summary``) with the simulator's truth.
    ``truth_fed``: LANDING_TARGET from the simulator's true pose instead of the camera pipeline
    (the benchmark's baseline). ``camera`` and ``pad`` replace the camera model and the pad
    the pipeline is told (default: the scenario's; the simulator still renders its own)."""
    options = options or LandOptions()
    options = replace(options, arm=True, takeoff_m=start_height_m,
                      stream_after_release_s=min(options.stream_after_release_s, 2.0))
    # The client waits (wall time) for every byte the paused simulator wrote: on a loaded
    # machine 0.2 s was not always enough, and a frame then met older telemetry (a campaign's
    # rows differed between runs). Only garbage bytes (a fault) may never complete a packet.
    lockstep = Lockstep(settle_timeout_s=0.2 if scenario.faults.garbage_hz > 0 else 10.0)
    server = SimServer(scenario, ["tcpin:127.0.0.1:0"], speedup=speedup, lockstep=lockstep)
    link = None
    source = None
    try:
        server.start()
        link = Link.open(server.endpoints[0].address, heartbeat_timeout_s=10.0)
        clock = LockstepClock(lockstep, link)
        # renders the scenario's camera; the truth-fed baseline never looks at the pixels
        cam = sim_camera_from_scenario(link, scenario, draw=not truth_fed)
        source = polling(cam, lockstep=True)
        if camera_faults.any:
            source = FaultyCamera(source, camera_faults)
        c = scenario.camera
        mount = CameraMount(c.roll_deg, c.pitch_deg, c.yaw_deg, c.forward_m, c.right_m, c.down_m)
        pipeline = Pipeline.from_plugins(pad or cam.pad, camera or cam.camera, mount,
                                         detector=detector, estimator=estimator,
                                         filter=filter, tracking=tracking)
        if truth_fed:
            from vlcli.land.truth import TruthPipeline

            pipeline = TruthPipeline(pipeline, cam.view.placement)
        config = dict(controller_config or {})
        if strategy == "servo":
            config.setdefault("gear_height_m", scenario.vehicle.gear_height_m)
        controller = controller_from(strategy, config=config)
        runner = Runner(link, source, pipeline, controller, clock, sinks, options,
                        device="vl sim (built in)", source="sim", strategy=strategy)
        try:
            result = runner.run()
        except BaseException as exc:
            if runner.result.stop is not None:  # stopped in flight: the truth after the stop
                exc.summary = _summary(scenario, runner.result, runner, server.summary(), sinks)
            raise
        runner.finish()
        # let the autopilot finish what it is doing (disarm after touchdown) on the record
        end = clock.now_s() + 0.5
        while clock.now_s() < end:
            clock.sleep(0.0)
        truth = server.summary()
    finally:
        lockstep.close()
        if source is not None:
            source.close()
        if link is not None:
            link.close()
        server.close()
    return _summary(scenario, result, runner, truth, sinks)


BOUNCE_S = 0.5  # a contact this soon after the one before is that touchdown's bounce


def _last_touchdown(touchdowns: list[dict]) -> int:
    """The index of the last touchdown's first contact. The contacts that follow a contact
    within BOUNCE_S are its bounces: the vehicle lifted off its surface by the thrust still
    spinning down (a hop of a simulator step or a few) and met it again at about 0 m/s, which
    is no touchdown's contact speed."""
    i = len(touchdowns) - 1
    while i > 0 and "t_s" in touchdowns[i] and "t_s" in touchdowns[i - 1] and \
            touchdowns[i]["t_s"] - touchdowns[i - 1]["t_s"] < BOUNCE_S:
        i -= 1
    return i


def _summary(scenario: Scenario, result, runner, truth: dict, sinks) -> dict:
    """The run's summary against the simulator's truth, reported as the last event; with the
    simulator's own events."""
    touchdowns = truth["touchdowns"]
    error = offset = None
    on_pad = contact_mps = None
    if touchdowns:  # the last touchdown: a gust during take-off may have touched down first
        last = touchdowns[_last_touchdown(touchdowns)]
        if "offset_ne_m" in last:  # against the pad where it was at that first contact
            offset = np.array(last["offset_ne_m"])
            on_pad, contact_mps = last["on_pad"], last["contact_speed_mps"]
        else:
            offset = np.array(last["position_ned_m"][:2]) - np.array(
                [scenario.pad.north_m, scenario.pad.east_m])
        error = float(np.hypot(*offset))
    summary = {
        "event": "summary", "landed": bool(result.landed and truth["landed"]),
        "touchdown_error_m": None if error is None else round(error, 4),
        # where it touched down from the pad centre, local north and east (campaign maps)
        "touchdown_north_m": None if offset is None else round(float(offset[0]), 4),
        "touchdown_east_m": None if offset is None else round(float(offset[1]), 4),
        # came down on the pad's surface; the vertical speed relative to it then (down +)
        "on_pad": on_pad, "contact_speed_mps": contact_mps,
        "duration_s": round(result.end_t_s - result.start_t_s, 3),
        "frames": result.frames,
        "latency_ms_median": None if result.latency_ms_median is None
        else round(result.latency_ms_median, 2),
        "pipeline_ms_median": None if result.compute_ms_median is None
        else round(result.compute_ms_median, 2),
        "latency_budget_ms": result.latency_budget_ms or None,
        "outcome": result.outcome,
        "state": result.state, "fixes": result.fixes, "targets_sent": result.targets_sent,
        "landing_targets_received": truth["landing_targets"],
        "vision_sent": runner.vision_sent, "vision_received": truth["vision_estimates"],
        "seed": scenario.seed, "mode": truth["mode"],
    }
    sinks.event(Event(result.end_t_s, "summary", "landed" if summary["landed"] else "not landed",
                      data=summary))
    return {**summary, "sim_events": truth["events"]}
