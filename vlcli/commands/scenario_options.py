"""The scenario options ``vl sim`` and ``vl land`` (with ``--sim``) share, declared once; their
meaning is :mod:`vlcli.sim.options`'s."""

from __future__ import annotations

from typing import Annotated, Any, Optional

import typer

from vlcli.sim.options import PLAIN_OPTIONS, SCENARIO_OPTIONS

PANEL = "Simulated world (vl sim, vl land --sim)"


def _option(help: str | None = None):
    return typer.Option(help=help, show_default=False, rich_help_panel=PANEL)


Seed = Annotated[Optional[int], _option("Random seed (wind gusts, noise, faults).")]
PadNorthM = Annotated[Optional[float], _option("Pad centre in the local NED frame, m.")]
PadEastM = Annotated[Optional[float], _option()]
PadYawDeg = Annotated[Optional[float], _option("Compass heading of the pad's top edge, degrees.")]
PadMotion = Annotated[Optional[str], typer.Option(
    "--pad-motion", show_default=False, rich_help_panel=PANEL, metavar="KIND",
    help="The pad moves: straight, circle, stop-go or deck (a boat: heave, roll, pitch); "
    "more in pad.motion.* (--set).")]
PadSpeedMps = Annotated[Optional[float], _option("The moving pad's speed, m/s.")]
PadCourseDeg = Annotated[Optional[float], _option("The compass course it sets off on, degrees.")]
PadRadiusM = Annotated[Optional[float], _option("--pad-motion circle: the circle's radius, m.")]
DeckHeaveM = Annotated[Optional[float], _option(
    "--pad-motion deck: the heave's amplitude, m (about its mean).")]
StartNorthM = Annotated[Optional[float], _option(
    "Where the vehicle sits at start, local NED, m (default: the origin).")]
StartEastM = Annotated[Optional[float], _option()]
StartYawDeg = Annotated[Optional[float], _option("Its heading at start, compass degrees.")]
WindMps = Annotated[Optional[float], _option("Steady wind speed, m/s.")]
WindFromDeg = Annotated[Optional[float], _option("Where the wind blows from, compass degrees.")]
GustMps = Annotated[Optional[float], _option("Gust standard deviation, m/s.")]
LatencyMs = Annotated[Optional[float], _option("Fault: link latency each way, milliseconds.")]
PacketLossPercent = Annotated[Optional[float], _option("Fault: packets lost each way, percent.")]
DropoutAtS = Annotated[Optional[float], _option(
    "Fault: the link goes dead at this simulated time...")]
DropoutS = Annotated[Optional[float], _option("...for this many seconds.")]
GarbageHz = Annotated[Optional[float], _option(
    "Fault: bursts of random bytes per second on the link.")]
ModeChangeAtS = Annotated[Optional[float], _option(
    "Fault: the pilot flips the mode switch at this simulated time...")]
ModeChangeTo = Annotated[Optional[str], _option("...to this mode (default LOITER).")]
NoGps = Annotated[bool, typer.Option(
    "--no-gps", rich_help_panel=PANEL,
    help="No GPS: the simulated EKF takes its position only from VISION_POSITION_ESTIMATE / "
    "ODOMETRY (vl land: with --vision-position); position modes and arming in them are "
    "refused without it.")]
Set = Annotated[Optional[list[str]], typer.Option(
    "--set", show_default=False, rich_help_panel=PANEL,
    help="Any scenario field, SECTION.FIELD=VALUE (e.g. camera.rate_hz=30); repeatable.")]


def scenario_given(values: dict[str, Any]) -> dict[str, Any]:
    """The shared scenario options out of a command's parameters (its ``locals()``)."""
    return {name: values[name] for name in (*SCENARIO_OPTIONS, *PLAIN_OPTIONS)}
