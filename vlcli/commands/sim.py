"""``vl sim``: a simulated ArduPilot Copter with a downward camera, for any MAVLink client."""

from __future__ import annotations

import json
import math
import signal
import threading
from pathlib import Path
from typing import Annotated, Optional

import typer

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
    seed: Annotated[Optional[int], typer.Option(help="Random seed (wind gusts, noise, faults).",
                                                 show_default=False)] = None,
    signing_key: Annotated[Optional[Path], typer.Option(
        help="MAVLink 2 signing key file: sign everything, refuse unsigned messages.",
        show_default=False)] = None,
    pad: Annotated[Optional[str], typer.Option(help="Pad name or YAML file.",
                                               show_default=False)] = None,
    pad_north_m: Annotated[Optional[float], typer.Option(
        help="Pad centre in the local NED frame, m.",
        show_default=False)] = None,
    pad_east_m: Annotated[Optional[float], typer.Option(show_default=False)] = None,
    pad_yaw_deg: Annotated[Optional[float], typer.Option(
        help="Compass heading of the pad's top edge, degrees.", show_default=False)] = None,
    start_north_m: Annotated[Optional[float], typer.Option(
        help="Where the vehicle sits at start, local NED, m (default: the origin).",
        show_default=False)] = None,
    start_east_m: Annotated[Optional[float], typer.Option(show_default=False)] = None,
    start_yaw_deg: Annotated[Optional[float], typer.Option(
        help="Its heading at start, compass degrees.", show_default=False)] = None,
    wind_mps: Annotated[Optional[float], typer.Option(help="Steady wind speed, m/s.",
                                                      show_default=False)] = None,
    wind_from_deg: Annotated[Optional[float], typer.Option(
        help="Where the wind blows from, compass degrees.", show_default=False)] = None,
    gust_mps: Annotated[Optional[float], typer.Option(help="Gust standard deviation, m/s.",
                                                      show_default=False)] = None,
    latency_ms: Annotated[Optional[float], typer.Option(
        help="Fault: link latency each way, milliseconds.", show_default=False)] = None,
    packet_loss_percent: Annotated[Optional[float], typer.Option(
        help="Fault: packets lost each way, percent.", show_default=False)] = None,
    dropout_at_s: Annotated[Optional[float], typer.Option(
        help="Fault: the link goes dead at this simulated time...", show_default=False)] = None,
    dropout_s: Annotated[Optional[float], typer.Option(
        help="...for this many seconds.", show_default=False)] = None,
    garbage_hz: Annotated[Optional[float], typer.Option(
        help="Fault: bursts of random bytes per second on the link.", show_default=False)] = None,
    mode_change_at_s: Annotated[Optional[float], typer.Option(
        help="Fault: the pilot flips the mode switch at this simulated time...",
        show_default=False)] = None,
    mode_change_to: Annotated[Optional[str], typer.Option(
        help="...to this mode (default LOITER).", show_default=False)] = None,
    autopilot: Annotated[Optional[str], typer.Option(
        help="The autopilot to speak as: ardupilot (default) or px4 (its heartbeat, modes, "
        "parameters, streams and precision landing).", show_default=False)] = None,
    no_gps: Annotated[bool, typer.Option(
        "--no-gps", help="No GPS: the EKF's position only from VISION_POSITION_ESTIMATE / "
        "ODOMETRY; position modes and arming in them are refused without it.")] = False,
    default_streams: Annotated[bool, typer.Option(
        "--default-streams", help="Stream telemetry without being asked (vl sim's old "
        "defaults). Like ArduPilot SITL, vl sim otherwise sends only HEARTBEAT and STATUSTEXT "
        "until a client asks (REQUEST_DATA_STREAM, SET_MESSAGE_INTERVAL).")] = False,
    set_: Annotated[Optional[list[str]], typer.Option(
        "--set", help="Any scenario field, SECTION.FIELD=VALUE (e.g. camera.rate_hz=30); "
        "repeatable.", show_default=False)] = None,
    as_json: Annotated[bool, typer.Option(
        "--json", help="Print the final summary as JSON.")] = False,
) -> None:
    """Fly a simulated quadrotor that speaks MAVLink like ArduPilot Copter (GUIDED = 4,
    LAND = 9, arming, takeoff, precision landing on LANDING_TARGET), or like PX4 with
    --autopilot px4 (AUTO.PRECLAND, OFFBOARD). Connect MAVProxy, a ground station or
    `vl land`; stop with Ctrl-C. Its camera is the `sim` camera source."""
    from vlcli.errors import InputError
    from vlcli.mavlink.signing import load_key
    from vlcli.sim.scenario import load_scenario, parse_set_option
    from vlcli.sim.server import serve

    given = {"--pad-north-m": pad_north_m, "--pad-east-m": pad_east_m,
             "--pad-yaw-deg": pad_yaw_deg, "--start-north-m": start_north_m,
             "--start-east-m": start_east_m, "--start-yaw-deg": start_yaw_deg,
             "--wind-mps": wind_mps, "--wind-from-deg": wind_from_deg, "--gust-mps": gust_mps,
             "--latency-ms": latency_ms, "--packet-loss-percent": packet_loss_percent,
             "--dropout-at-s": dropout_at_s, "--dropout-s": dropout_s,
             "--garbage-hz": garbage_hz, "--mode-change-at-s": mode_change_at_s}
    flags = {"seed": seed, "pad.name": pad, "faults.mode_change_to": mode_change_to}
    for option, value in given.items():
        if value is not None:
            key, to_field = SCENARIO_OPTIONS[option]
            check_option(option, value, key, to_field)
            flags[key] = value * to_field
    if duration_s is not None and not duration_s > 0:
        raise InputError(f"{duration_s:g} must be greater than 0", field="--duration-s")
    overrides = dict(parse_set_option(text) for text in set_ or [])
    overrides.update({k: v for k, v in flags.items() if v is not None})
    if default_streams:
        overrides["telemetry.default_streams"] = True
    if autopilot is not None:
        if autopilot.strip().lower() not in ("ardupilot", "px4"):
            raise InputError(f"{autopilot!r} is not ardupilot or px4", field="--autopilot")
        overrides["vehicle.autopilot"] = autopilot.strip().lower()
    if no_gps:
        overrides["vehicle.gps"] = False
    world = load_scenario(scenario, overrides)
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
        typer.echo(f"vl sim: simulated {who} Copter{gps}, pad {world.pad.name} at "
                   f"N {world.pad.north_m:g} m E {world.pad.east_m:g} m{pace}; Ctrl-C to stop",
                   err=True)

    summary = serve(world, endpoints, speedup=speedup, duration_s=duration_s, signing_key=key,
                    on_ready=ready)
    if as_json:
        typer.echo(json.dumps(summary, indent=2))
        return
    _print_summary(summary)


# Each option's scenario field, and the factor from the option's unit to the field's.
SCENARIO_OPTIONS = {
    "--pad-north-m": ("pad.north_m", 1.0), "--pad-east-m": ("pad.east_m", 1.0),
    "--pad-yaw-deg": ("pad.yaw_deg", 1.0), "--start-north-m": ("start.north_m", 1.0),
    "--start-east-m": ("start.east_m", 1.0), "--start-yaw-deg": ("start.yaw_deg", 1.0),
    "--wind-mps": ("wind.speed_mps", 1.0), "--wind-from-deg": ("wind.from_deg", 1.0),
    "--gust-mps": ("wind.gust_mps", 1.0), "--latency-ms": ("faults.latency_s", 1e-3),
    "--packet-loss-percent": ("faults.packet_loss", 1e-2),
    "--dropout-at-s": ("faults.dropout_at_s", 1.0), "--dropout-s": ("faults.dropout_s", 1.0),
    "--garbage-hz": ("faults.garbage_hz", 1.0),
    "--mode-change-at-s": ("faults.mode_change_at_s", 1.0),
}


def check_option(option: str, value: float, key: str, to_field: float) -> None:
    """Refuse ``value`` outside its scenario field's range, in the unit the option takes."""
    import dataclasses

    from vlcli.errors import InputError
    from vlcli.sim.scenario import Scenario

    cls, lo, hi = Scenario, None, None
    for part in key.split("."):
        spec = {f.name: f for f in dataclasses.fields(cls)}[part]
        lo, hi = spec.metadata.get("range", (None, None))
        cls = spec.default_factory if spec.default_factory is not dataclasses.MISSING else None
    if not math.isfinite(value):
        raise InputError(f"{value!r} is not a finite number", field=option)
    low = None if lo is None else lo / to_field
    high = None if hi is None else hi / to_field
    if (low is not None and value < low) or (high is not None and value > high):
        raise InputError(f"{value:g} is out of range [{low:g}, {high:g}]", field=option)


def _print_summary(s: dict) -> None:
    n, e, d = s["position_ned_m"]
    state = "armed" if s["armed"] else "disarmed"
    landed = "on the ground" if s["landed"] else f"{-d:.2f} m up"
    typer.echo(f"vl sim: stopped at t = {s['t_s']:.1f} s, {s['mode']}, {state}, {landed}, "
               f"N {n:.2f} m E {e:.2f} m, {s['distance_from_pad_m']:.3f} m from the pad centre")
    for td in s["touchdowns"]:
        tn, te, _ = td["position_ned_m"]
        typer.echo(f"  touchdown at N {tn:.3f} m E {te:.3f} m, {td['speed_mps']:.2f} m/s")
    if s["behind_s"] > 0 and not math.isclose(s["behind_s"], 0.0):
        typer.echo(f"  (the machine fell {s['behind_s']:.1f} s behind the requested speedup)")


def register(app: typer.Typer) -> None:
    app.command("sim")(sim)
