"""One ``vl land`` run as the command line asks for it: checked whole before anything flies,
recorded, then flown against the built-in simulator (:mod:`.sim_run`) or a vehicle
(:mod:`.device_run`)."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from vlcli.errors import InputError, VlError, check_number
from vlcli.frames import CameraMount
from vlcli.land import MAX_HEIGHT_M, interrupt
from vlcli.land.autopilot import AUTOPILOTS
from vlcli.land.camera_faults import CameraFaults
from vlcli.land.events import Event, Sink, Sinks
from vlcli.land.recorder import Recorder, default_log_dir
from vlcli.land.runner import LandOptions
from vlcli.land.strategy import controller_config
from vlcli.pad.resolve import resolve_pad
from vlcli.sim.options import scenario_from_options


_HEIGHT = "max_height_m"  # a bound that is this option's value


def _number(default, lo: float | None = None, hi: float | str | None = None, *,
            above: bool = False):
    """A numeric option refused (by :func:`check_request_numbers`) outside ``[lo, hi]``
    (``(lo, hi]`` with ``above``); ``hi`` may name the option that bounds it."""
    return dataclasses.field(default=default, metadata={"range": (lo, hi, above)})


@dataclass(frozen=True)
class LandRequest:
    """Everything ``vl land`` was told (docs/land.md has each option); each number is checked
    against its bounds here."""

    sim: bool = False
    device: str | None = None
    baud: int = _number(115200, 1, 10_000_000)
    heartbeat_timeout_s: float = _number(10.0, 0, 3600, above=True)
    ready_timeout_s: float = _number(60.0, 1, 3600)
    signing_key: Path | None = None
    source: str = "sim"
    camera: str | None = None
    pad: str = "aruco-8"
    mount: str | None = None
    detector: str = "aruco"
    tracking: bool = False  # opt-in: docs/land.md, "Tracking"
    estimator: str = "joint"
    filter_: str = "none"
    strategy: str = "precland"
    law: str | None = None
    servo: list[str] | None = None
    engage: str = "land"
    autopilot: str = "auto"
    no_gps: bool = False
    vision_position: bool = False
    hold_s: float = _number(0.0, 0, 3600)
    moving_pad: bool = False  # docs/land.md, "moving pad"
    max_speed_mps: float | None = _number(None, 0, 100, above=True)
    speed_margin_mps: float = _number(1.0, 0, 100)
    arm: bool = False
    takeoff: float | None = _number(None, 0, _HEIGHT, above=True)
    max_height_m: float = _number(MAX_HEIGHT_M, 0, 10_000, above=True)
    log_dir: Path | None = None
    scenario: Path | None = None
    # --sim: the world (vlcli.sim.options: parameter name -> value, None when not given)
    world: dict[str, Any] = dataclasses.field(default_factory=dict)
    set_: list[str] | None = None
    speedup: str = "max"
    start_height_m: float = _number(5.0, 0, _HEIGHT, above=True)
    target_lost_at_m: float | None = _number(None, 0, _HEIGHT, above=True)
    target_lost_s: float = _number(5.0, 0, 1e6)
    camera_freeze_at_s: float | None = _number(None, 0, 1e6)
    camera_freeze_s: float = _number(3.0, 0, 1e6)
    web: str | None = None  # [HOST:]PORT of the live view (vlcli.web)
    web_control: bool = False  # the live view's ABORT, with the token said at start-up

    @classmethod
    def of(cls, values: dict[str, Any], world: dict[str, Any]) -> "LandRequest":
        """From a command's parameters (those named as this class's fields are taken)."""
        names = {f.name for f in dataclasses.fields(cls)} - {"world"}
        return cls(**{k: v for k, v in values.items() if k in names}, world=world)


def land(request: LandRequest, output: Callable[[Recorder], Sink],
         notice: Callable[[str], None] | None = None) -> dict:
    """Checks ``request``, records the run (``output(recorder)`` is the display beside the
    recorder) and flies it; returns the summary (``landed`` among it). SIGINT and SIGTERM stop
    it safely (vlcli.land.interrupt). ``notice(line)`` is told what is for the person at the
    console only: the web view's address and ABORT token, its clients and refusals (from the
    web server's thread)."""
    with interrupt.handlers():
        return _land(request, output, notice or _stderr)


def _stderr(line: str) -> None:
    import sys

    print(line, file=sys.stderr, flush=True)


def _land(request: LandRequest, output: Callable[[Recorder], Sink],
          notice: Callable[[str], None]) -> dict:
    r = request
    check_request_numbers(r)
    if r.web_control and r.web is None:
        raise InputError("--web-control needs --web [HOST:]PORT", field="--web-control")
    if r.engage not in ("land", "auto"):
        raise InputError(f"{r.engage!r} is not land or auto", field="--engage")
    if r.sim == (r.device is not None):
        raise InputError("give --device DEV for a vehicle, or --sim for the built-in simulator"
                         if not r.sim else "--sim and --device exclude each other",
                         field="--device")
    if r.takeoff is not None and not r.arm:
        raise InputError("--takeoff flies only with --arm as well", field="--takeoff")
    if r.sim and r.source != "sim":
        raise InputError("--sim renders its own camera: --source is for --device",
                         field="--source")
    if r.sim and r.signing_key is not None:
        raise InputError("--sim's link is in-process and unsigned: --signing-key is for "
                         "--device", field="--signing-key")
    config = controller_config(r.strategy, engage=r.engage, law=r.law, servo=r.servo)
    if r.moving_pad and r.strategy == "servo" and r.filter_ == "none":
        raise InputError("--moving-pad with --strategy servo needs a filter that estimates the "
                         "pad's velocity: --filter kf (the none filter gives none)",
                         field="--filter")
    if r.autopilot not in AUTOPILOTS:
        raise InputError(f"{r.autopilot!r} is not auto, ardupilot or px4", field="--autopilot")
    if r.no_gps and not r.sim:
        raise InputError("--no-gps is the simulator's (a real vehicle's GPS is its "
                         "parameters' business)", field="--no-gps")
    world = scenario_from_options(r.scenario, r.world, r.set_ or [], pad=r.pad,
                                  autopilot=r.autopilot if r.sim and r.autopilot != "auto"
                                  else None, no_gps=r.no_gps)
    if r.sim and r.engage == "auto":
        _check_someone_lands(world)
    _check_plugin_names(r)
    speedup = parse_speedup(r.speedup)
    mount = parse_mount(r.mount)
    camera = _camera(r.camera)
    pad = resolve_pad(world.pad.name if r.sim else r.pad)
    recorded_camera = camera
    if recorded_camera is None and r.sim:
        from vlcli.sim.camera_source import scenario_camera

        recorded_camera = scenario_camera(world)  # the camera the simulator renders
    web = None
    if r.web is not None:  # bound before anything is written: a port in use is one line
        from vlcli.web.serve import live_view

        web = live_view(r.web, pad, recorded_camera, control=r.web_control, notice=notice)
    try:
        recorder = _recorder(r, pad, recorded_camera, world)
    except BaseException:
        if web is not None:
            web.close()
        raise
    sinks = Sinks(output(recorder), recorder, *(() if web is None else (web.view,)))
    options = LandOptions(engage=r.engage, arm=r.arm, takeoff_m=r.takeoff,
                          vision_position=r.vision_position, hold_s=r.hold_s,
                          autopilot=r.autopilot, ready_timeout_s=r.ready_timeout_s,
                          moving_pad=r.moving_pad, max_speed_mps=r.max_speed_mps,
                          speed_margin_mps=r.speed_margin_mps)
    try:
        if web is not None:
            web.log_to(recorder)
            sinks.event(Event(0.0, "info", web.said()))
        if r.sim:
            from vlcli.land.sim_run import land_sim

            faults = CameraFaults(_nan(r.target_lost_at_m), r.target_lost_s,
                                  _nan(r.camera_freeze_at_s), r.camera_freeze_s)
            return land_sim(world, sinks, speedup=speedup, start_height_m=r.start_height_m,
                            options=options, camera_faults=faults, detector=r.detector,
                            tracking=r.tracking,
                            estimator=r.estimator, filter=r.filter_, strategy=r.strategy,
                            camera=camera, controller_config=config)
        from vlcli.land.device_run import land_device

        summary = land_device(r.device, r.source, pad=pad, camera=camera, mount=mount,
                              sinks=sinks, options=options, baud=r.baud,
                              signing_key=None if r.signing_key is None else str(r.signing_key),
                              scenario=world, detector=r.detector, tracking=r.tracking,
                              estimator=r.estimator,
                              filter=r.filter_, strategy=r.strategy,
                              heartbeat_timeout_s=r.heartbeat_timeout_s,
                              controller_config=config)
        sinks.event(Event(0.0, "summary", "landed" if summary["landed"] else "not landed",
                          data=summary))
        return summary
    except VlError as exc:
        if not getattr(exc, "recorded", False):
            recorder.event(_refusal(exc))  # the log says why it ends here (docs/logs.md)
        raise
    finally:
        sinks.close()
        if web is not None:
            web.close()


def _recorder(r: LandRequest, pad, camera, world) -> Recorder:
    """The run's recorder, its configuration written first."""
    return Recorder(r.log_dir if r.log_dir is not None else default_log_dir(), sim=r.sim,
                    pad=pad, camera=camera, config={
                        "sim": r.sim, "device": r.device,
                        "source": "sim" if r.sim else r.source, "camera": r.camera,
                        "pad": r.pad, "mount": r.mount, "detector": r.detector,
                        "tracking": r.tracking,
                        "estimator": r.estimator, "filter": r.filter_,
                        "strategy": r.strategy, "law": r.law, "servo": r.servo,
                        "autopilot": r.autopilot, "vision_position": r.vision_position,
                        "hold_s": r.hold_s, "engage": r.engage, "arm": r.arm,
                        "moving_pad": r.moving_pad, "max_speed_mps": r.max_speed_mps,
                        "speed_margin_mps": r.speed_margin_mps,
                        "takeoff_m": r.takeoff, "max_height_m": r.max_height_m,
                        "scenario": dataclasses.asdict(world) if r.sim else None,
                        "web": r.web, "web_control": r.web_control})


def check_request_numbers(request: LandRequest) -> None:
    """Every numeric option finite and within its bounds; a height above ``--max-height-m``
    is refused with the way to allow it."""
    bounded = [f for f in dataclasses.fields(request) if "range" in f.metadata]
    # the options that bound others first
    for f in sorted(bounded, key=lambda f: isinstance(f.metadata["range"][1], str)):
        value = getattr(request, f.name)
        if value is None:
            continue
        lo, hi, above = f.metadata["range"]
        hint = ""
        if isinstance(hi, str):
            option = "--" + hi.replace("_", "-")
            hint = (f"the maximum height is {option} {getattr(request, hi):g}; give "
                    f"{option} to fly higher")
            hi = getattr(request, hi)
        check_number(value, field="--" + f.name.replace("_", "-"), lo=lo, hi=hi, above=above,
                     hint=hint)


def _refusal(exc: VlError) -> Event:
    """The log's last event for a run refused or ended before vl commanded anything."""
    cause = "signal" if isinstance(exc, interrupt.Interrupted) else \
        "abort" if isinstance(exc, interrupt.Aborted) else \
        "refused" if isinstance(exc, InputError) else "error"
    return Event(0.0, "abort", str(exc), data={"cause": cause, "error": str(exc)})


def _check_plugin_names(r: LandRequest) -> None:
    """Unknown plugin names are usage errors: refused before a log directory is made."""
    from vlcli import plugins

    registry = plugins.registry()
    for hook, name, flag in (("detectors", r.detector, "--detector"),
                             ("estimators", r.estimator, "--estimator"),
                             ("filters", r.filter_, "--filter")):
        registry.get(hook, name, option=flag)


def _check_someone_lands(world) -> None:
    """``--sim --engage auto``: vl never switches to LAND, so only the scenario's pilot (its
    mode change fault) can; without one the simulated vehicle would hover until vl's time
    limit."""
    from vlcli.mavlink.modes import ARDUPILOT, LAND, PX4, PX4_LAND, PX4_PRECLAND, mode_number

    f = world.faults
    px4 = world.vehicle.autopilot == "px4"
    landing = (PX4_LAND, PX4_PRECLAND) if px4 else (LAND,)
    if not math.isnan(f.mode_change_at_s) and mode_number(
            f.mode_change_to, autopilot=PX4 if px4 else ARDUPILOT) in landing:
        return
    raise InputError("with --engage auto the pilot switches to LAND, and nothing in the "
                     "simulator does: add --mode-change-at-s T --mode-change-to LAND (the "
                     "simulated pilot), or use --engage land", field="--engage")


def parse_speedup(text: str) -> float:
    """``--speedup``: simulated seconds per second, or ``max``."""
    if text.strip().lower() == "max":
        return math.inf
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not 0 < value <= 1000:
        raise InputError(f"{text!r} is not a number in (0, 1000] or max", field="--speedup")
    return value


def parse_mount(text: str | None) -> CameraMount:
    """``--mount ROLL,PITCH,YAW[,FORWARD,RIGHT,DOWN]``."""
    if text is None:
        return CameraMount()
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) not in (3, 6):
        raise InputError(f"{text!r}: expected ROLL,PITCH,YAW degrees [,FORWARD,RIGHT,DOWN "
                         "metres]", field="--mount")
    mount = CameraMount(*values)
    problem = mount.problem()
    if problem:
        raise InputError(problem, field="--mount")
    return mount


def _camera(spec: str | None):
    if spec is None:
        return None
    from vlcli.camera.file import load_camera

    try:
        return load_camera(spec)
    except InputError as exc:
        raise InputError(str(exc), field="--camera") from None


def _nan(value: float | None) -> float:
    return math.nan if value is None else value
