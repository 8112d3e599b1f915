"""A simulation scenario: from a YAML file, flags, or both (flags win), validated completely.

Every section and field is below with its unit and range; a file with an unknown field or a
value out of range is refused with one line naming the file, the field and the value::

    seed: 7
    start: {north_m: 0, east_m: 0, yaw_deg: 0}           # on the ground
    pad: {name: aruco-8, north_m: 3, east_m: -2, yaw_deg: 30,
          motion: {kind: circle, speed_mps: 2, course_deg: 90, radius_m: 15, start_s: 12}}
    wind: {speed_mps: 3, from_deg: 270, gust_mps: 1}
    camera: {model: seed-002, width_px: 640, height_px: 360, rate_hz: 15, latency_s: 0.05}
    real_world: {enabled: true, pad_joint_mm: 0.5, rolling_shutter_ms: 25, light_level: 1}
    faults: {latency_s: 0.1, packet_loss: 0.05, dropout_at_s: 20, dropout_s: 3,
             garbage_hz: 2, mode_change_at_s: 30, mode_change_to: LOITER}
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from vlcli.errors import InputError, InputErrors
from vlcli.yaml_file import load_yaml_file, parse_yaml


def _f(default, lo=None, hi=None, *, doc: str = "", optional: bool = False):
    return field(default=default, metadata={"range": (lo, hi), "doc": doc, "optional": optional})


@dataclass(frozen=True)
class Start:
    north_m: float = _f(0.0, -1e4, 1e4)
    east_m: float = _f(0.0, -1e4, 1e4)
    yaw_deg: float = _f(0.0, -360, 360)


@dataclass(frozen=True)
class PadMotionSection:
    """How the pad moves (:mod:`vlcli.sim.pad_motion`): from where ``pad`` puts it."""

    kind: str = _f("none", doc="none, straight, circle, stop-go or deck (a boat in a small "
                   "sea: heave, roll, pitch, and straight at speed_mps)")
    speed_mps: float = _f(0.0, 0, 30, doc="its speed over the ground (MBZIRC's truck: 4.2)")
    course_deg: float = _f(0.0, -360, 360, doc="compass course it sets off on")
    radius_m: float = _f(10.0, 1, 1000, doc="circle: its radius")
    clockwise: bool = _f(True, doc="circle: turning right (false: left)")
    accel_mps2: float = _f(1.0, 0, 10, doc="speeding up and slowing down (0: at once)")
    start_s: float = _f(0.0, 0, 1e5, doc="it stands still until this time since boot")
    go_s: float = _f(8.0, 0.5, 600, doc="stop-go: each leg's time moving, ramps included")
    stop_s: float = _f(4.0, 0, 600, doc="stop-go: each stop's time")
    heave_m: float = _f(0.0, 0, 5, doc="deck: the heave's amplitude (it rises and falls this "
                        "much about its mean)")
    roll_deg: float = _f(0.0, 0, 30, doc="deck: the roll's amplitude")
    pitch_deg: float = _f(0.0, 0, 30, doc="deck: the pitch's amplitude")
    period_s: float = _f(6.0, 1, 60, doc="deck: the swell's period")
    surface_m: float = _f(0.0, 0, 100, doc="the moving surface (truck bed, deck) around the "
                          "pad, a square this wide; 0: the pad's own extent")


@dataclass(frozen=True)
class PadSection:
    name: str = _f("aruco-8", doc="a pad name (vl plugins) or pad YAML file")
    north_m: float = _f(0.0, -1e4, 1e4)
    east_m: float = _f(0.0, -1e4, 1e4)
    yaw_deg: float = _f(0.0, -360, 360, doc="compass heading of the pad's top edge")
    motion: PadMotionSection = field(default_factory=PadMotionSection)


@dataclass(frozen=True)
class WindSection:
    speed_mps: float = _f(0.0, 0, 25)
    from_deg: float = _f(0.0, -360, 360, doc="where the wind blows from, compass degrees")
    gust_mps: float = _f(0.0, 0, 15, doc="turbulence, as ArduPilot SITL's SIM_WIND_TURB")


@dataclass(frozen=True)
class VehicleSection:
    autopilot: str = _f("ardupilot", doc="the flavour of MAVLink spoken: ardupilot or px4")
    gps: bool = _f(True, doc="false: no GPS, the EKF's position only from vision messages")
    mass_kg: float = _f(1.6, 0.2, 30)
    gear_height_m: float = _f(0.1, 0.0, 1.0, doc="centre of mass above the ground when landed")
    ekf_ready_s: float = _f(math.nan, 0, 120, optional=True,
                            doc="arming refused this long after boot (default: ArduPilot 3 s, "
                            "PX4 35 s, its estimator settling)")
    origin_after_s: float = _f(math.nan, 0, 600, optional=True,
                               doc="the EKF's origin (GPS_GLOBAL_ORIGIN, and with it the "
                               "position and HOME_POSITION) held back this long after boot, as "
                               "ArduPilot SITL has it ~19 s after its first client connects "
                               "(default: with the EKF, ekf_ready_s)")
    land_speed_mps: float = _f(0.5, 0.1, 5, doc="LAND_SPEED")
    land_speed_high_mps: float = _f(0.0, 0, 5, doc="LAND_SPEED_HIGH above land_alt_low_m "
                                    "(0: WPNAV_SPEED_DN, 1.5 m/s)")
    land_alt_low_m: float = _f(10.0, 0, 100)
    rtl_alt_m: float = _f(15.0, 1, 300)
    disarm_delay_s: float = _f(10.0, 0, 127, doc="DISARM_DELAY, 0 to never auto-disarm")
    plnd_enabled: bool = _f(True)
    plnd_lag_s: float = _f(0.02, 0, 0.25)
    plnd_xy_dist_max_m: float = _f(2.5, 0, 10)
    plnd_est_type: int = _f(1, 0, 1, doc="PLND_EST_TYPE: 0 raw sensor, 1 Kalman filter")
    plnd_strict: int = _f(1, 0, 2, doc="PLND_STRICT: 0 land vertically, 1 retry, 2 hover")
    plnd_ret_max: int = _f(4, 0, 10, doc="PLND_RET_MAX")
    plnd_timeout_s: float = _f(4.0, 0, 20, doc="PLND_TIMEOUT")
    plnd_alt_min_m: float = _f(0.75, 0, 5, doc="PLND_ALT_MIN (needs a rangefinder)")
    plnd_alt_max_m: float = _f(8.0, 0, 50, doc="PLND_ALT_MAX (needs a rangefinder)")
    plnd_options: int = _f(0, 0, 7, doc="PLND_OPTIONS: bit 0 (1) a moving target, its "
                           "velocity fed forward to the position controller")
    ltest_mode: int = _f(0, 0, 1, doc="PX4's LTEST_MODE: 0 a moving target, 1 stationary")


@dataclass(frozen=True)
class NoiseSection:
    attitude_deg: float = _f(0.1, 0, 10, doc="standard deviation of reported roll/pitch/yaw")
    gyro_dps: float = _f(0.5, 0, 50)
    position_m: float = _f(0.02, 0, 10, doc="LOCAL_POSITION_NED noise")
    velocity_mps: float = _f(0.02, 0, 5)


@dataclass(frozen=True)
class RangefinderSection:
    enabled: bool = _f(False, doc="a downward rangefinder (ArduPilot SITL has none)")
    min_m: float = _f(0.05, 0, 10, doc="the ultrasonic sensor's minimum range")
    max_m: float = _f(4.0, 0.1, 50)
    noise_m: float = _f(0.01, 0, 1)
    rate_hz: float = _f(20.0, 0.1, 100)


@dataclass(frozen=True)
class CameraSection:
    model: str = _f("seed-002", doc="camera preset or calibration file")
    width_px: int = _f(0, 0, 8192, doc="render size; 0: the model's own")
    height_px: int = _f(0, 0, 8192)
    rate_hz: float = _f(15.0, 0.2, 120)
    latency_s: float = _f(0.05, 0, 2, doc="capture to delivery")
    exposure_s: float = _f(0.0, 0, 0.1, doc="motion blur: the shutter's open time")
    oversample: int = _f(2, 1, 5)
    roll_deg: float = _f(0.0, -180, 180, doc="mount rotation from straight down, image top forward")
    pitch_deg: float = _f(0.0, -180, 180)
    yaw_deg: float = _f(0.0, -180, 180)
    forward_m: float = _f(0.0, -5, 5, doc="mount offset from the centre of mass, body FRD")
    right_m: float = _f(0.0, -5, 5)
    down_m: float = _f(0.0, -5, 5)
    background: float = _f(96.0, 0, 255, doc="grey level of the floor around the pad")
    floor: str = _f("", doc="a floor texture instead: asphalt, grass or concrete")
    effects: bool = _f(True, doc="a real camera's noise, softness, vignetting (vlcli.synth)")
    noise_sigma: float = _f(math.nan, 0, 50, optional=True,
                            doc="read noise, grey levels (unset: the effects' own, 1.5)")
    blur_sigma_px: float = _f(math.nan, 0, 20, optional=True,
                              doc="lens softness, Gaussian sigma (unset: the effects' own, 0.5)")
    exposure_gain: float = _f(1.0, 0.05, 20, doc="gain on the light (0.5: a stop under)")


@dataclass(frozen=True)
class RealWorldSection:
    """The imperfect world (docs/synth.md): off by default, so that ``vl sim`` renders exactly
    what the pad and camera files say unless asked."""

    enabled: bool = _f(False, doc="the pad as built, a calibrated (not true) camera, rolling "
                       "shutter, auto-exposure, shadow, glare, low light, as below")
    pad_page: str = _f("a4", doc="the paper the pad was printed on (vl make-pad --page)")
    pad_joint_mm: float = _f(0.5, 0, 20, doc="each taped joint's misplacement, per axis")
    pad_joint_deg: float = _f(0.05, 0, 5, doc="each taped joint's rotation")
    pad_scale: float = _f(0.002, 0, 0.05, doc="print scale error (0.002: 0.2 %)")
    pad_curl_mm: float = _f(2.0, 0, 50, doc="paper curl: the mean lift of a sheet's edges")
    calibration_centre_px: float = _f(0.3, 0, 10, doc="the estimator's camera: principal "
                                      "point error per axis")
    calibration_focal: float = _f(0.001, 0, 0.05, doc="its focal length error (0.001: 0.1 %)")
    calibration_radial_px: float = _f(0.3, 0, 10, doc="its k1, k2 error at the image corner")
    rolling_shutter_ms: float = _f(25.0, 0, 100, doc="sensor readout, first row to last")
    auto_exposure: bool = _f(True, doc="exposure stepped 1/3 stop a frame toward mid-grey")
    light_level: float = _f(1.0, 0.005, 1, doc="light relative to daylight (0.05: dusk); "
                            "the gain makes up for it, noise grows")
    shadow_depth: float = _f(0.6, 0, 1, doc="share of the light the vehicle's shadow takes")
    glare_level: float = _f(60.0, 0, 255, doc="grey levels the sun's reflection on the pad adds")
    glare_width_deg: float = _f(4.0, 0.5, 45, doc="the pad's gloss: the reflection's spread")
    sun_elevation_deg: float = _f(55.0, 1, 90)
    sun_azimuth_deg: float = _f(200.0, -360, 360, doc="compass bearing of the sun")


@dataclass(frozen=True)
class FaultsSection:
    latency_s: float = _f(0.0, 0, 10, doc="added to every packet, both ways")
    packet_loss: float = _f(0.0, 0, 1, doc="fraction of packets dropped, both ways")
    dropout_at_s: float = _f(math.nan, 0, 1e6, optional=True, doc="the link goes dead at this time")
    dropout_s: float = _f(0.0, 0, 1e6)
    garbage_hz: float = _f(0.0, 0, 1000, doc="bursts of random bytes sent per second")
    mode_change_at_s: float = _f(math.nan, 0, 1e6, optional=True, doc="pilot flips the mode switch")
    mode_change_to: str = _f("LOITER", doc="STABILIZE, GUIDED, LOITER, RTL or LAND (PX4: "
                             "POSCTL, AUTO.LOITER, AUTO.LAND, ...)")


@dataclass(frozen=True)
class TelemetrySection:
    default_streams: bool = _f(False, doc="stream telemetry unasked, at vl sim's old default "
                               "rates (ArduPilot sends only HEARTBEAT until asked)")


@dataclass(frozen=True)
class VisionSection:
    sigma_m: float = _f(math.nan, 0.001, 10, optional=True,
                        doc="noise the EKF assumes for a vision fix without covariance "
                        "(default VISO_POS_M_NSE 0.2 / EKF2_EVP_NOISE 0.1)")
    delay_s: float = _f(math.nan, 0, 0.5, optional=True,
                        doc="subtracted from a fix's timestamp (VISO_DELAY_MS 10 ms / "
                        "EKF2_EV_DELAY 0)")
    timeout_s: float = _f(5.0, 0.1, 60, doc="without GPS: no position this long after the "
                          "last vision fix")


@dataclass(frozen=True)
class OriginSection:
    lat_deg: float = _f(-35.363261, -89, 89)
    lon_deg: float = _f(149.165230, -180, 180)
    alt_m: float = _f(584.0, -500, 9000)


@dataclass(frozen=True)
class Scenario:
    seed: int = _f(1, 0, 2 ** 32 - 1)
    start: Start = field(default_factory=Start)
    pad: PadSection = field(default_factory=PadSection)
    wind: WindSection = field(default_factory=WindSection)
    vehicle: VehicleSection = field(default_factory=VehicleSection)
    noise: NoiseSection = field(default_factory=NoiseSection)
    rangefinder: RangefinderSection = field(default_factory=RangefinderSection)
    camera: CameraSection = field(default_factory=CameraSection)
    real_world: RealWorldSection = field(default_factory=RealWorldSection)
    faults: FaultsSection = field(default_factory=FaultsSection)
    telemetry: TelemetrySection = field(default_factory=TelemetrySection)
    vision: VisionSection = field(default_factory=VisionSection)
    origin: OriginSection = field(default_factory=OriginSection)


def _is_section(tp) -> bool:
    return isinstance(tp, type) and dataclasses.is_dataclass(tp)


def _types(cls) -> dict[str, Any]:
    import typing

    return typing.get_type_hints(cls)


def _convert(value: Any, tp, meta: dict, where: str, problems: list[str]):
    if tp is bool:
        if isinstance(value, bool):
            return value
        if isinstance(value, str) and value.lower() in ("true", "false", "yes", "no", "1", "0"):
            return value.lower() in ("true", "yes", "1")
        problems.append(f"{where}: {value!r} is not true or false")
        return None
    if tp is str:
        if isinstance(value, (str, int, float)) and not isinstance(value, bool):
            return str(value)
        problems.append(f"{where}: {value!r} is not a string")
        return None
    try:
        if isinstance(value, bool):
            raise ValueError
        number = float(value)
        if tp is int:
            if number != int(number):
                raise ValueError
            number = int(number)
    except (TypeError, ValueError):
        kind = "a whole number" if tp is int else "a number"
        problems.append(f"{where}: {value!r} is not {kind}")
        return None
    if isinstance(number, float) and not math.isfinite(number):
        problems.append(f"{where}: {value!r} is not a finite number")
        return None
    lo, hi = meta.get("range", (None, None))
    if (lo is not None and number < lo) or (hi is not None and number > hi):
        problems.append(f"{where}: {value!r} is out of range [{lo:g}, {hi:g}]")
        return None
    return number


def _build(cls, data: Any, prefix: str, problems: list[str]):
    if data is None:
        data = {}
    if not isinstance(data, dict):
        where = prefix.rstrip(".") or "scenario"
        problems.append(f"{where}: expected a mapping of fields, got {data!r}")
        return cls()
    types = _types(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    kwargs = {}
    for key, value in data.items():
        where = f"{prefix}{key}"
        if key not in fields:
            problems.append(f"{where}: unknown field (known: {', '.join(fields)})")
            continue
        tp = types[key]
        if _is_section(tp):
            kwargs[key] = _build(tp, value, f"{where}.", problems)
            continue
        meta = fields[key].metadata
        if value is None and meta.get("optional"):
            continue
        converted = _convert(value, tp, meta, where, problems)
        if converted is not None:
            kwargs[key] = converted
    return cls(**kwargs)


def scenario_from_dict(data: Any, *, source: str | None = None) -> Scenario:
    """A :class:`Scenario` from nested dicts; every problem is reported at once."""
    problems: list[str] = []
    scenario = _build(Scenario, data, "", problems)
    if not problems:
        problems.extend(_cross_checks(scenario))
    if problems:
        raise InputErrors(problems, source=source)
    return scenario


def _cross_checks(s: Scenario) -> list[str]:
    from vlcli.mavlink.modes import mode_number
    from vlcli.sim.vehicle import SIMULATED_MODES

    problems = []
    if s.vehicle.autopilot not in ("ardupilot", "px4"):
        return [f"vehicle.autopilot: {s.vehicle.autopilot!r} is not ardupilot or px4"]
    if s.vehicle.autopilot == "px4":
        from vlcli.mavlink.modes import PX4
        from vlcli.sim.px4 import SIMULATED_PX4_MODES

        known, autopilot = SIMULATED_PX4_MODES, PX4
        names = "POSCTL, AUTO.LOITER, AUTO.LAND, AUTO.PRECLAND, AUTO.RTL, STABILIZED, MANUAL"
    else:
        known, autopilot = SIMULATED_MODES, 3
        names = "STABILIZE, GUIDED, LOITER, RTL, LAND"
    try:
        if mode_number(s.faults.mode_change_to, autopilot=autopilot) not in known:
            raise InputError("")
    except InputError:
        problems.append(f"faults.mode_change_to: {s.faults.mode_change_to!r} is not one of "
                        f"{names}")
    if s.rangefinder.min_m >= s.rangefinder.max_m:
        problems.append(f"rangefinder.min_m: {s.rangefinder.min_m:g} is not below max_m "
                        f"({s.rangefinder.max_m:g})")
    from vlcli.synth.texture import KINDS

    if s.camera.floor and s.camera.floor not in KINDS:
        problems.append(f"camera.floor: {s.camera.floor!r} is not one of {', '.join(KINDS)}")
    from vlcli.pad.pdf import parse_page

    try:
        parse_page(s.real_world.pad_page)
    except InputError:
        problems.append(f"real_world.pad_page: {s.real_world.pad_page!r} is not a page size "
                        "(a4, letter, a3, a0, WxHmm such as 300x200mm, or fit)")
    problems.extend(_motion_checks(s.pad.motion))
    if (s.camera.width_px == 0) != (s.camera.height_px == 0):
        problems.append("camera.width_px: give both width_px and height_px, or neither")
    problems.extend(_resolvable(s))
    return problems


def _motion_checks(m: PadMotionSection) -> list[str]:
    from vlcli.sim.pad_motion import KINDS

    if m.kind not in KINDS:
        return [f"pad.motion.kind: {m.kind!r} is not one of {', '.join(KINDS)}"]
    problems = []
    if m.kind == "none" and m.speed_mps > 0:
        problems.append(f"pad.motion.speed_mps: {m.speed_mps:g} with pad.motion.kind none "
                        "(give straight, circle, stop-go or deck)")
    if m.kind != "deck":
        for name in ("heave_m", "roll_deg", "pitch_deg"):
            if getattr(m, name) > 0:
                problems.append(f"pad.motion.{name}: {getattr(m, name):g} needs "
                                f"pad.motion.kind deck, not {m.kind}")
    if m.kind == "circle" and m.speed_mps ** 2 / m.radius_m > 9.81:
        problems.append(f"pad.motion.radius_m: {m.radius_m:g} m at {m.speed_mps:g} m/s is a "
                        "turn no vehicle drives (over 1 g sideways)")
    return problems


def _resolvable(s: Scenario) -> list[str]:
    """The pad and the camera model must exist."""
    from vlcli.camera.file import load_camera
    from vlcli.pad.resolve import resolve_pad

    problems = []
    for where, load, value in (("pad.name", resolve_pad, s.pad.name),
                               ("camera.model", load_camera, s.camera.model)):
        try:
            load(value)
        except InputError as exc:
            problems.append(f"{where}: {exc}")
    return problems


def load_scenario(path: str | Path | None = None, overrides: dict | None = None) -> Scenario:
    """The scenario in ``path`` (or the default one) with ``overrides`` (dotted keys such as
    ``"wind.speed_mps"``, from flags) applied on top."""
    data: dict = {}
    source = None
    if path is not None:
        source = str(path)
        data = load_yaml_file(path) or {}
        if not isinstance(data, dict):
            raise InputError("a scenario file is a mapping of sections", source=source)
    for key, value in (overrides or {}).items():
        _set_dotted(data, key, value)
    return scenario_from_dict(data, source=source)


def _set_dotted(data: dict, key: str, value: Any) -> None:
    parts = key.split(".")
    node = data
    for part in parts[:-1]:
        child = node.get(part)
        if not isinstance(child, dict):
            child = {}
            node[part] = child
        node = child
    node[parts[-1]] = value


def parse_set_option(text: str) -> tuple[str, Any]:
    """``--set wind.speed_mps=3``: (dotted key, YAML value)."""
    key, sep, value = text.partition("=")
    if not sep or not key.strip():
        raise InputError(f"{text!r}: expected SECTION.FIELD=VALUE, e.g. wind.speed_mps=3",
                         field="--set")
    try:
        parsed = parse_yaml(value, "--set") if value.strip() else None
    except InputError:
        parsed = value
    return key.strip(), parsed

