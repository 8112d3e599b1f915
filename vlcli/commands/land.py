"""``vl land``: land on the pad, against a Pixhawk, ArduPilot's SITL or the built-in simulator
(docs/land.md)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from vlcli.commands import scenario_options as opts
from vlcli.land import MAX_HEIGHT_M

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
    ready_timeout_s: Annotated[float, typer.Option(
        help="How long the preflight waits for the vehicle: the EKF origin the sim camera "
        "needs (a cold ArduPilot SITL: ~20 s), the EKF's position, the pre-arm checks before "
        "--arm (PX4: ~35 s after boot), s.")] = 60.0,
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
    tracking: Annotated[bool, typer.Option(
        "--tracking/--no-tracking", help="Search each frame where the frames before put the "
        "pad, the whole image every few frames and whenever it is lost (docs/land.md). Off "
        "by default: its corners from half-size regions differ from the whole-frame "
        "search's by up to 0.3 px, so a replay is close to the flight, not exact.")] = False,
    estimator: Annotated[str, typer.Option(help="Estimator plugin.")] = "joint",
    filter_: Annotated[str, typer.Option("--filter", help="Filter plugin.")] = "none",
    strategy: Annotated[str, typer.Option(
        help="Controller plugin: precland (the autopilot lands on vl's LANDING_TARGET) or "
        "servo (vl flies the landing with velocity setpoints in GUIDED).")] = "precland",
    law: Annotated[Optional[str], typer.Option(
        help="--strategy servo: p (seed 001's proportional servo) or pid (seed 002's "
        "cascade, the default).", **OPT)] = None,
    servo: Annotated[Optional[list[str]], typer.Option(
        "--servo", help="--strategy servo: a gain, limit or option, NAME=VALUE (docs/land.md), "
        "e.g. kp_pos=0.9, max_descent_mps=0.8, gear_height_m=0.12.", **OPT)] = None,
    engage: Annotated[str, typer.Option(
        help="land: vl switches to LAND once the target is locked; auto: vl never changes "
        "mode, the pilot (or a mission) lands.")] = "land",
    autopilot: Annotated[str, typer.Option(
        help="auto (from the heartbeat), ardupilot or px4; with --sim the simulator's "
        "flavour (auto: ardupilot).")] = "auto",
    no_gps: opts.NoGps = False,
    vision_position: Annotated[bool, typer.Option(
        "--vision-position", help="Stream the vehicle's position from the pad "
        "(VISION_POSITION_ESTIMATE) at the camera rate, for an autopilot without GPS "
        "(docs/land.md: EK3_SRC1_POSXY=6, VISO_TYPE=1; PX4 EKF2_EV_CTRL).")] = False,
    hold_s: Annotated[float, typer.Option(
        help="Hold where the vehicle is this long before landing, s (with --vision-position: "
        "on vl's position over the pad).")] = 0.0,
    moving_pad: Annotated[bool, typer.Option(
        "--moving-pad", help="The pad moves (a truck, a boat; docs/land.md, \"moving pad\"): "
        "preflight checks the autopilot lets a target move (precland: ArduPilot's "
        "PLND_OPTIONS bit 0, PX4's LTEST_MODE=0) and reads the vehicle's maximum speed "
        "(WPNAV_SPEED, MPC_XY_VEL_MAX); --strategy servo needs --filter kf.")] = False,
    max_speed_mps: Annotated[Optional[float], typer.Option(
        help="The vehicle's maximum horizontal speed, m/s (default: the autopilot's "
        "parameter with --moving-pad); a pad faster than this less --speed-margin-mps "
        "ends the landing.", **OPT)] = None,
    speed_margin_mps: Annotated[float, typer.Option(
        help="Kept in hand for the wind and for catching up with a moving pad, m/s.")] = 1.0,
    arm: Annotated[bool, typer.Option("--arm", help="Arm in GUIDED and take off (with "
                                      "--takeoff); never without it.")] = False,
    takeoff: Annotated[Optional[float], typer.Option(
        help="Take-off height, m (with --arm), up to --max-height-m.", **OPT)] = None,
    max_height_m: Annotated[float, typer.Option(
        help="The highest a height option (--takeoff, --start-height-m, --target-lost-at-m) "
        "may ask for, m; raise it to fly higher.")] = MAX_HEIGHT_M,
    as_json: Annotated[bool, typer.Option("--json", help="One JSON object per event on "
                                          "stdout; with --sim the last is the summary.")] = False,
    log_dir: Annotated[Optional[Path], typer.Option(
        help="Record the run here (default runs/<UTC time>/): frames, telemetry, estimates, "
        "commands, events (docs/logs.md).", **OPT)] = None,
    pad_north_m: opts.PadNorthM = None,
    pad_east_m: opts.PadEastM = None,
    pad_yaw_deg: opts.PadYawDeg = None,
    pad_motion: opts.PadMotion = None,
    pad_speed_mps: opts.PadSpeedMps = None,
    pad_course_deg: opts.PadCourseDeg = None,
    pad_radius_m: opts.PadRadiusM = None,
    deck_heave_m: opts.DeckHeaveM = None,
    scenario: Annotated[Optional[Path], typer.Option(help="--sim: scenario YAML (docs/sim.md).",
                                                     **OPT)] = None,
    seed: opts.Seed = None,
    speedup: Annotated[str, typer.Option(help="--sim: simulated seconds per second, or max. "
                                         "The result does not depend on it.")] = "max",
    start_height_m: Annotated[float, typer.Option(help="--sim: take-off height, m.")] = 5.0,
    start_north_m: opts.StartNorthM = None,
    start_east_m: opts.StartEastM = None,
    start_yaw_deg: opts.StartYawDeg = None,
    wind_mps: opts.WindMps = None,
    wind_from_deg: opts.WindFromDeg = None,
    gust_mps: opts.GustMps = None,
    latency_ms: opts.LatencyMs = None,
    packet_loss_percent: opts.PacketLossPercent = None,
    dropout_at_s: opts.DropoutAtS = None,
    dropout_s: opts.DropoutS = None,
    garbage_hz: opts.GarbageHz = None,
    mode_change_at_s: opts.ModeChangeAtS = None,
    mode_change_to: opts.ModeChangeTo = None,
    target_lost_at_m: Annotated[Optional[float], typer.Option(
        help="--sim fault: the pad vanishes from the camera at this height...", **OPT)] = None,
    target_lost_s: Annotated[float, typer.Option(help="...for this long, s.")] = 5.0,
    camera_freeze_at_s: Annotated[Optional[float], typer.Option(
        help="--sim fault: the camera delivers nothing from this time...", **OPT)] = None,
    camera_freeze_s: Annotated[float, typer.Option(help="...for this long, s.")] = 3.0,
    set_: opts.Set = None,
    web: Annotated[Optional[str], typer.Option(
        help="Serve a live view of the flight at [HOST:]PORT (a port alone: 127.0.0.1; "
        "0.0.0.0:8080 for every network): the annotated camera, the state, the path over "
        "the pad (docs/land.md).", **OPT)] = None,
    web_control: Annotated[bool, typer.Option(
        "--web-control", help="The live view gets an ABORT button (vl stops commanding and "
        "the vehicle holds), taken only with the token printed at start-up.")] = False,
) -> None:
    """Land on the pad: vl finds it in the camera and tells the autopilot where it is
    (ArduPilot precision landing: LANDING_TARGET), from hand-over to disarm."""
    from vlcli.commands.land_display import output_sink
    from vlcli.land.request import LandRequest, land as fly

    request = LandRequest.of(locals(), world=opts.scenario_given(locals()))
    summary = fly(request, lambda recorder: output_sink(as_json, recorder=recorder),
                  notice=lambda line: typer.echo(line, err=True))
    if not summary["landed"]:
        raise typer.Exit(1)


def register(app: typer.Typer) -> None:
    app.command("land")(land)
