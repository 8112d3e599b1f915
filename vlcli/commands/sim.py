"""``vl sim``: a simulated ArduPilot Copter with a downward camera, for any MAVLink client."""

from __future__ import annotations

import json
import math
import signal
import threading
from pathlib import Path
from typing import Annotated, Optional

import typer

from vlcli.commands import scenario_options as opts

DEFAULT_ENDPOINT = "tcpin:127.0.0.1:5760"


def sim(
    mavlink: Annotated[Optional[list[str]], typer.Option(
        "--mavlink", help="Serve on this pymavlink connection string; repeat for more (e.g. "
        "tcpin:127.0.0.1:5760, udpin:127.0.0.1:14550, udpout:127.0.0.1:14550). Default "
        f"{DEFAULT_ENDPOINT}, where ArduPilot SITL serves.", show_default=False)] = None,
    scenario: Annotated[Optional[Path], typer.Option(
        help="Scenario YAML (docs/sim.md); the options below override it.",
        show_default=False)] = None,
    speedup: Annotated[float, typer.Option(
        help="Simulated seconds per wall-clock second.")] = 1.0,
    duration_s: Annotated[Optional[float], typer.Option(
        help="Stop after this many simulated seconds (default: run until Ctrl-C).",
        show_default=False)] = None,
    seed: opts.Seed = None,
    signing_key: Annotated[Optional[Path], typer.Option(
        help="MAVLink 2 signing key file: sign everything, refuse unsigned messages.",
        show_default=False)] = None,
    pad: Annotated[Optional[str], typer.Option(help="Pad name or YAML file.",
                                               show_default=False)] = None,
    pad_north_m: opts.PadNorthM = None,
    pad_east_m: opts.PadEastM = None,
    pad_yaw_deg: opts.PadYawDeg = None,
    pad_motion: opts.PadMotion = None,
    pad_speed_mps: opts.PadSpeedMps = None,
    pad_course_deg: opts.PadCourseDeg = None,
    pad_radius_m: opts.PadRadiusM = None,
    deck_heave_m: opts.DeckHeaveM = None,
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
    autopilot: Annotated[Optional[str], typer.Option(
        help="The autopilot to speak as: ardupilot (default) or px4 (its heartbeat, modes, "
        "parameters, streams and precision landing).", show_default=False)] = None,
    no_gps: opts.NoGps = False,
    default_streams: Annotated[bool, typer.Option(
        "--default-streams", help="Stream telemetry without being asked (vl sim's old "
        "defaults). Like ArduPilot SITL, vl sim otherwise sends only HEARTBEAT and STATUSTEXT "
        "until a client asks (REQUEST_DATA_STREAM, SET_MESSAGE_INTERVAL).")] = False,
    set_: opts.Set = None,
    as_json: Annotated[bool, typer.Option(
        "--json", help="Print the final summary as JSON.")] = False,
) -> None:
    """Fly a simulated quadrotor that speaks MAVLink like ArduPilot Copter (GUIDED = 4,
    LAND = 9, arming, takeoff, precision landing on LANDING_TARGET), or like PX4 with
    --autopilot px4 (AUTO.PRECLAND, OFFBOARD, AUTO.TAKEOFF). Connect MAVProxy, MAVSDK, a
    ground station or `vl land`; stop with Ctrl-C. Its camera is the `sim` camera source."""
    from vlcli.errors import check_number
    from vlcli.mavlink.signing import load_key
    from vlcli.sim.options import scenario_from_options
    from vlcli.sim.server import serve

    check_number(speedup, field="--speedup", lo=0, hi=1000, above=True)
    if duration_s is not None:
        check_number(duration_s, field="--duration-s", lo=0, hi=1e6, above=True)
    world = scenario_from_options(scenario, opts.scenario_given(locals()), set_ or [], pad=pad,
                                  autopilot=autopilot, no_gps=no_gps,
                                  default_streams=default_streams)
    key = load_key(signing_key) if signing_key is not None else None
    endpoints = mavlink or [DEFAULT_ENDPOINT]

    def ready(server) -> None:
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGTERM, lambda *_: server.stop())
        for ep in server.endpoints:
            where = f" (clients: {ep.address})" if ep.address else ""
            typer.echo(f"vl sim: serving MAVLink on {ep.spec}{where}", err=True)
        pace = "" if speedup == 1 else f" at {speedup:g}x real time"
        who = "PX4" if world.vehicle.autopilot == "px4" else "ArduPilot"
        gps = "" if world.vehicle.gps else ", no GPS (vision position only)"
        m = world.pad.motion
        moving = "" if m.kind == "none" else f", moving {m.kind} at {m.speed_mps:g} m/s"
        typer.echo(f"vl sim: simulated {who} Copter{gps}, pad {world.pad.name} at "
                   f"N {world.pad.north_m:g} m E {world.pad.east_m:g} m{moving}{pace}; "
                   "Ctrl-C to stop", err=True)

    summary = serve(world, endpoints, speedup=speedup, duration_s=duration_s, signing_key=key,
                    on_ready=ready)
    if as_json:
        typer.echo(json.dumps(summary, indent=2))
        return
    _print_summary(summary)


def _print_summary(s: dict) -> None:
    n, e, d = s["position_ned_m"]
    state = "armed" if s["armed"] else "disarmed"
    landed = "on the ground" if s["landed"] else f"{-d:.2f} m up"
    typer.echo(f"vl sim: stopped at t = {s['t_s']:.1f} s, {s['mode']}, {state}, {landed}, "
               f"N {n:.2f} m E {e:.2f} m, {s['distance_from_pad_m']:.3f} m from the pad centre")
    for td in s["touchdowns"]:
        tn, te, _ = td["position_ned_m"]
        against = ""
        if "error_m" in td:  # against the pad where it was then
            where = "on the pad" if td["on_pad"] else "off the pad"
            against = (f"; {td['error_m']:.3f} m from the pad centre ({where}), "
                       f"{td['contact_speed_mps']:.2f} m/s down onto its surface")
        typer.echo(f"  touchdown at N {tn:.3f} m E {te:.3f} m, {td['speed_mps']:.2f} m/s"
                   f"{against}")
    if s["behind_s"] > 0 and not math.isclose(s["behind_s"], 0.0):
        typer.echo(f"  (the machine fell {s['behind_s']:.1f} s behind the requested speedup)")


def register(app: typer.Typer) -> None:
    app.command("sim")(sim)
