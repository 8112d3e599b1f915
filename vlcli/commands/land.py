"""``vl land``: land on the pad, against a Pixhawk, ArduPilot's SITL or the built-in simulator
(docs/land.md)."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Annotated, Optional

import typer

OPT = dict(show_default=False)


def land(
    sim: Annotated[bool, typer.Option("--sim", help="Start the built-in simulator here and "
                                      "land in it; arms and takes off because --sim says so.")
                   ] = False,
    device: Annotated[Optional[str], typer.Option(
        help="The autopilot: /dev/ttyACM0 (with --baud), udpin:0.0.0.0:14550, "
        "tcp:127.0.0.1:5760 (ArduPilot SITL)", **OPT)] = None,
    baud: Annotated[int, typer.Option(help="Serial baud rate.")] = 115200,
    heartbeat_timeout_s: Annotated[float, typer.Option(
        help="Give up when no vehicle heartbeat comes within this long.")] = 10.0,
    signing_key: Annotated[Optional[Path], typer.Option(help="MAVLink 2 signing key file.",
                                                        **OPT)] = None,
    source: Annotated[str, typer.Option(help="Where frames come from: a camera source "
                                        "(sim, an OpenCV index, a device, URL or video file).")
                      ] = "sim",
    camera: Annotated[Optional[str], typer.Option(
        help="Camera model: a calibration file or preset (default: the sim camera's).",
        **OPT)] = None,
    pad: Annotated[str, typer.Option(help="Pad name or pad YAML file.")] = "aruco-8",
    mount: Annotated[Optional[str], typer.Option(
        help="Camera mount from straight down (image top forward): ROLL,PITCH,YAW degrees "
        "[,FORWARD,RIGHT,DOWN metres].", **OPT)] = None,
    detector: Annotated[str, typer.Option(help="Detector plugin.")] = "aruco",
    estimator: Annotated[str, typer.Option(help="Estimator plugin.")] = "joint",
    filter_: Annotated[str, typer.Option("--filter", help="Filter plugin.")] = "none",
    strategy: Annotated[str, typer.Option(help="Controller plugin.")] = "precland",
    engage: Annotated[str, typer.Option(
        help="land: vl switches to LAND once the target is locked; auto: vl never changes "
        "mode, the pilot (or a mission) lands.")] = "land",
    arm: Annotated[bool, typer.Option("--arm", help="Arm in GUIDED and take off (with "
                                      "--takeoff); never without it.")] = False,
    takeoff: Annotated[Optional[float], typer.Option(help="Take-off height, m (with --arm).",
                                                     **OPT)] = None,
    as_json: Annotated[bool, typer.Option("--json", help="One JSON object per event on "
                                          "stdout; with --sim the last is the summary.")] = False,
    log_dir: Annotated[Optional[Path], typer.Option(
        help="Record the run here (default runs/<UTC time>/): frames, telemetry, estimates, "
        "commands, events (docs/logs.md).", **OPT)] = None,
    pad_north_m: Annotated[Optional[float], typer.Option(
        help="Where the pad lies in the local frame (sim camera, or --sim), m.", **OPT)] = None,
    pad_east_m: Annotated[Optional[float], typer.Option(**OPT)] = None,
    pad_yaw_deg: Annotated[Optional[float], typer.Option(
        help="Compass heading of the pad's top edge, degrees.", **OPT)] = None,
    scenario: Annotated[Optional[Path], typer.Option(help="--sim: scenario YAML (docs/sim.md).",
                                                     **OPT)] = None,
    seed: Annotated[Optional[int], typer.Option(help="--sim: random seed.", **OPT)] = None,
    speedup: Annotated[str, typer.Option(help="--sim: simulated seconds per second, or max. "
                                         "The result does not depend on it.")] = "max",
    start_height_m: Annotated[float, typer.Option(help="--sim: take-off height, m.")] = 5.0,
    start_north_m: Annotated[Optional[float], typer.Option(
        help="--sim: where the vehicle starts, local NED, m.", **OPT)] = None,
    start_east_m: Annotated[Optional[float], typer.Option(**OPT)] = None,
    start_yaw_deg: Annotated[Optional[float], typer.Option(**OPT)] = None,
    wind_mps: Annotated[Optional[float], typer.Option(help="--sim: steady wind, m/s.", **OPT)
                        ] = None,
    wind_from_deg: Annotated[Optional[float], typer.Option(**OPT)] = None,
    gust_mps: Annotated[Optional[float], typer.Option(help="--sim: gust sigma, m/s.", **OPT)
                        ] = None,
    latency_ms: Annotated[Optional[float], typer.Option(help="--sim fault: link latency each "
                                                        "way, ms.", **OPT)] = None,
    packet_loss_percent: Annotated[Optional[float], typer.Option(**OPT)] = None,
    dropout_at_s: Annotated[Optional[float], typer.Option(help="--sim fault: link dead at "
                                                          "this time...", **OPT)] = None,
    dropout_s: Annotated[Optional[float], typer.Option(help="...for this long.", **OPT)] = None,
    garbage_hz: Annotated[Optional[float], typer.Option(**OPT)] = None,
    mode_change_at_s: Annotated[Optional[float], typer.Option(
        help="--sim fault: the pilot flips the mode switch at this time...", **OPT)] = None,
    mode_change_to: Annotated[Optional[str], typer.Option(help="...to this mode.", **OPT)
                              ] = None,
    target_lost_at_m: Annotated[Optional[float], typer.Option(
        help="--sim fault: the pad vanishes from the camera at this height...", **OPT)] = None,
    target_lost_s: Annotated[float, typer.Option(help="...for this long, s.")] = 5.0,
    camera_freeze_at_s: Annotated[Optional[float], typer.Option(
        help="--sim fault: the camera delivers nothing from this time...", **OPT)] = None,
    camera_freeze_s: Annotated[float, typer.Option(help="...for this long, s.")] = 3.0,
    set_: Annotated[Optional[list[str]], typer.Option(
        "--set", help="--sim: any scenario field, SECTION.FIELD=VALUE.", **OPT)] = None,
) -> None:
    """Land on the pad: vl finds it in the camera and tells the autopilot where it is
    (ArduPilot precision landing: LANDING_TARGET), from hand-over to disarm."""
    from vlcli.errors import InputError
    from vlcli.land.camera_faults import CameraFaults
    from vlcli.land.events import Sinks
    from vlcli.land.runner import LandOptions
    from vlcli.commands.land_display import output_sink
    from vlcli.land.recorder import Recorder, default_log_dir
    from vlcli.pad.resolve import resolve_pad
    from vlcli.sim.scenario import load_scenario, parse_set_option

    if engage not in ("land", "auto"):
        raise InputError(f"{engage!r} is not land or auto", field="--engage")
    if sim == (device is not None):
        raise InputError("give --device DEV for a vehicle, or --sim for the built-in simulator"
                         if not sim else "--sim and --device exclude each other",
                         field="--device")
    if takeoff is not None and not arm:
        raise InputError("--takeoff flies only with --arm as well", field="--takeoff")
    flags = {"seed": seed, "pad.name": pad, "pad.north_m": pad_north_m,
             "pad.east_m": pad_east_m, "pad.yaw_deg": pad_yaw_deg,
             "start.north_m": start_north_m, "start.east_m": start_east_m,
             "start.yaw_deg": start_yaw_deg, "wind.speed_mps": wind_mps,
             "wind.from_deg": wind_from_deg, "wind.gust_mps": gust_mps,
             "faults.latency_s": None if latency_ms is None else latency_ms / 1000,
             "faults.packet_loss": None if packet_loss_percent is None
             else packet_loss_percent / 100,
             "faults.dropout_at_s": dropout_at_s, "faults.dropout_s": dropout_s,
             "faults.garbage_hz": garbage_hz, "faults.mode_change_at_s": mode_change_at_s,
             "faults.mode_change_to": mode_change_to}
    overrides = dict(parse_set_option(text) for text in set_ or [])
    overrides.update({k: v for k, v in flags.items() if v is not None})
    world = load_scenario(scenario, overrides)
    cam_model = _camera(camera)
    the_pad = resolve_pad(world.pad.name if sim else pad)
    recorder = Recorder(log_dir if log_dir is not None else default_log_dir(), sim=sim,
                        pad=the_pad, camera=cam_model, config={
                            "sim": sim, "device": device, "source": "sim" if sim else source,
                            "camera": camera, "pad": pad, "mount": mount, "detector": detector,
                            "estimator": estimator, "filter": filter_, "strategy": strategy,
                            "engage": engage, "arm": arm, "takeoff_m": takeoff,
                            "scenario": dataclasses.asdict(world) if sim else None})
    sinks = Sinks(output_sink(as_json, recorder=recorder), recorder)
    opts = LandOptions(engage=engage, arm=arm, takeoff_m=takeoff)
    try:
        if sim:
            from vlcli.land.sim_run import land_sim

            faults = CameraFaults(
                math.nan if target_lost_at_m is None else target_lost_at_m, target_lost_s,
                math.nan if camera_freeze_at_s is None else camera_freeze_at_s, camera_freeze_s)
            summary = land_sim(world, sinks, speedup=_speedup(speedup),
                               start_height_m=start_height_m, options=opts,
                               camera_faults=faults, detector=detector, estimator=estimator,
                               filter=filter_, strategy=strategy, camera=cam_model)
        else:
            from vlcli.land.device_run import land_device

            summary = land_device(device, source, pad=the_pad, camera=cam_model,
                                  mount=_mount(mount), sinks=sinks, options=opts, baud=baud,
                                  signing_key=None if signing_key is None else str(signing_key),
                                  scenario=world, detector=detector, estimator=estimator,
                                  filter=filter_, strategy=strategy,
                                  heartbeat_timeout_s=heartbeat_timeout_s)
            sinks.event(_summary_event(summary))
    finally:
        sinks.close()
    if not summary["landed"]:
        raise typer.Exit(1)


def _summary_event(summary: dict):
    from vlcli.land.events import Event

    return Event(0.0, "summary", "landed" if summary["landed"] else "not landed", data=summary)


def _camera(spec: str | None):
    if spec is None:
        return None
    from vlcli.camera.file import load_camera
    from vlcli.errors import InputError

    try:
        return load_camera(spec)
    except InputError as exc:
        raise InputError(str(exc), field="--camera") from None


def _speedup(text: str) -> float:
    from vlcli.errors import InputError

    if text.strip().lower() == "max":
        return math.inf
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not 0 < value <= 1000:
        raise InputError(f"{text!r} is not a number in (0, 1000] or max", field="--speedup")
    return value


def _mount(text: str | None):
    from vlcli.errors import InputError
    from vlcli.frames import CameraMount

    if text is None:
        return CameraMount()
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) not in (3, 6):
        raise InputError(f"{text!r}: expected ROLL,PITCH,YAW degrees [,FORWARD,RIGHT,DOWN "
                         "metres]", field="--mount")
    return CameraMount(*values)


def register(app: typer.Typer) -> None:
    app.command("land")(land)
