"""The scenario as ``vl sim`` and ``vl land --sim`` take it from the command line: a scenario
file, the options that override single fields (in the unit the option is named in), and
``--set SECTION.FIELD=VALUE`` for any other field."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from vlcli.errors import InputError, check_number
from vlcli.sim.scenario import Scenario, load_scenario, parse_set_option

# Each numeric option (by its parameter name): the option as typed, its scenario field, and the
# factor from the option's unit to the field's.
SCENARIO_OPTIONS: dict[str, tuple[str, str, float]] = {
    "pad_north_m": ("--pad-north-m", "pad.north_m", 1.0),
    "pad_east_m": ("--pad-east-m", "pad.east_m", 1.0),
    "pad_yaw_deg": ("--pad-yaw-deg", "pad.yaw_deg", 1.0),
    "pad_speed_mps": ("--pad-speed-mps", "pad.motion.speed_mps", 1.0),
    "pad_course_deg": ("--pad-course-deg", "pad.motion.course_deg", 1.0),
    "pad_radius_m": ("--pad-radius-m", "pad.motion.radius_m", 1.0),
    "deck_heave_m": ("--deck-heave-m", "pad.motion.heave_m", 1.0),
    "start_north_m": ("--start-north-m", "start.north_m", 1.0),
    "start_east_m": ("--start-east-m", "start.east_m", 1.0),
    "start_yaw_deg": ("--start-yaw-deg", "start.yaw_deg", 1.0),
    "wind_mps": ("--wind-mps", "wind.speed_mps", 1.0),
    "wind_from_deg": ("--wind-from-deg", "wind.from_deg", 1.0),
    "gust_mps": ("--gust-mps", "wind.gust_mps", 1.0),
    "latency_ms": ("--latency-ms", "faults.latency_s", 1e-3),
    "packet_loss_percent": ("--packet-loss-percent", "faults.packet_loss", 1e-2),
    "dropout_at_s": ("--dropout-at-s", "faults.dropout_at_s", 1.0),
    "dropout_s": ("--dropout-s", "faults.dropout_s", 1.0),
    "garbage_hz": ("--garbage-hz", "faults.garbage_hz", 1.0),
    "mode_change_at_s": ("--mode-change-at-s", "faults.mode_change_at_s", 1.0),
}
# Options that set a field as they are.
PLAIN_OPTIONS: dict[str, str] = {"seed": "seed", "mode_change_to": "faults.mode_change_to",
                                 "pad_motion": "pad.motion.kind"}
AUTOPILOTS = ("ardupilot", "px4")


def scenario_from_options(path: str | Path | None, given: Mapping[str, Any],
                          sets: Sequence[str] = (), *, pad: str | None = None,
                          autopilot: str | None = None, no_gps: bool = False,
                          default_streams: bool = False) -> Scenario:
    """The scenario in ``path`` (or the default), then ``--set`` fields, then the options in
    ``given`` (parameter name -> value, ``None`` for not given; :data:`SCENARIO_OPTIONS` and
    :data:`PLAIN_OPTIONS`), each numeric one refused outside its field's range in its own unit.
    """
    overrides = dict(parse_set_option(text) for text in sets)
    for name, value in given.items():
        if value is None:
            continue
        if name in PLAIN_OPTIONS:
            overrides[PLAIN_OPTIONS[name]] = value
            continue
        option, key, to_field = SCENARIO_OPTIONS[name]
        check_option(option, value, key, to_field)
        overrides[key] = value * to_field
    if pad is not None:
        overrides["pad.name"] = pad
    if autopilot is not None:
        if autopilot.strip().lower() not in AUTOPILOTS:
            raise InputError(f"{autopilot!r} is not ardupilot or px4", field="--autopilot")
        overrides["vehicle.autopilot"] = autopilot.strip().lower()
    if no_gps:
        overrides["vehicle.gps"] = False
    if default_streams:
        overrides["telemetry.default_streams"] = True
    return load_scenario(path, overrides)


def check_option(option: str, value: float, key: str, to_field: float) -> None:
    """Refuse ``value`` outside its scenario field's range, in the unit the option takes."""
    cls, lo, hi = Scenario, None, None
    for part in key.split("."):
        spec = {f.name: f for f in dataclasses.fields(cls)}[part]
        lo, hi = spec.metadata.get("range", (None, None))
        cls = spec.default_factory if spec.default_factory is not dataclasses.MISSING else None
    check_number(value, field=option, lo=None if lo is None else lo / to_field,
                 hi=None if hi is None else hi / to_field)
