"""A ``vl land`` log directory (docs/logs.md) as a :class:`Recording`, cut-off logs included."""

from __future__ import annotations

import math
from pathlib import Path

from vlcli.errors import InputError
from vlcli.frames import CameraMount
from vlcli.land.log import Log
from vlcli.mavlink.telemetry import Attitude, Rangefinder, TelemetryStore
from vlcli.replay.recording import FrameRef, Inputs, Recording
from vlcli.types import Detection, PoseEstimate, TargetState

PLUGIN_KEYS = ("detector", "estimator", "filter")


def read_log(path: str | Path, *, pad=None, camera=None, mount: CameraMount | None = None
             ) -> Recording:
    log = Log(path)
    name = str(path)
    pad = pad if pad is not None else log.pad()
    if camera is None:
        camera = _sim_camera(log) if not (log.path / "camera.yaml").is_file() else log.camera()
    entries = log.frame_entries()
    frames = [FrameRef(e.index, e.t_s, e.path, truth=e.truth) for e in entries if e.path]
    dropped = [e for e in entries if e.path is None]
    rec = Recording(name, "log", frames, pad, camera, mount or _mount(log)
                    or _sim_mount(log.config),
                    plugins=_plugins(log.config), tracking=log.config.get("tracking") is True)
    if dropped:
        rec.skipped.append(f"{len(dropped)} frames the recorder dropped in flight (not on "
                           "disk): not replayed")
    for r in log.read("inputs", valid=_input):
        v = r.value
        rng = v.get("rangefinder_m")
        vel = v.get("velocity_ned_mps")
        rec.inputs[v["frame"]] = Inputs(v.get("attitude"), None if rng is None else float(rng),
                                        None if vel is None else tuple(map(float, vel)))
    if rec.inputs:
        rec.used.append(f"attitude and rangefinder as the flight's pipeline got them, "
                        f"{len(rec.inputs)} frames (inputs.jsonl)")
    else:
        rec.telemetry = _telemetry(log)
        rec.used.append("attitude and rangefinder interpolated from telemetry.jsonl"
                        if rec.telemetry is not None else
                        "no attitude in the log: the filter runs without it")
    rec.flight = {r.t_s: r.value for r in log.read(
        "filter", valid=lambda v: isinstance(v, TargetState))}
    rec.flight_poses = {r.t_s: r.value for r in log.read(
        "estimates", valid=lambda v: isinstance(v, PoseEstimate))}
    log.read("detections", valid=lambda v: isinstance(v, list)
             and all(isinstance(d, Detection) for d in v))  # only checked: replay detects anew
    rec.events = log.events()
    rec.latency = [(r.t_s, float(r.value["latency_ms"])) for r in log.read(
        "status", decode=False, valid=lambda v: isinstance(v, dict)
        and (v.get("latency_ms") is None or _number(v["latency_ms"])))
        if r.value.get("latency_ms") is not None]
    rec.used.append(f"{len(frames)} frames from {name}" + ("" if log.complete else
                                                           " (the run was cut short)"))
    rec.skipped[:0] = log.problems  # after every stream is read: each file's malformed lines
    if not frames:
        raise InputError("no frame in the log can be replayed" + (
            ": " + "; ".join(rec.skipped) if rec.skipped else ""), source=name)
    return rec


def _number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _attitude(v) -> bool:
    return isinstance(v, Attitude) and all(_number(getattr(v, k)) for k in (
        "t_s", "roll_rad", "pitch_rad", "yaw_rad"))


def _input(v) -> bool:
    """An inputs.jsonl value: the frame index, its attitude (or null), its range (or null),
    the vehicle's velocity (or null, or absent: logs before the rolling shutter's)."""
    if not isinstance(v, dict) or not isinstance(v.get("frame"), int) \
            or isinstance(v["frame"], bool):
        return False
    att, rng, vel = v.get("attitude"), v.get("rangefinder_m"), v.get("velocity_ned_mps")
    return (att is None or _attitude(att)) and (rng is None or (_number(rng) and rng >= 0)) \
        and (vel is None or (isinstance(vel, (list, tuple)) and len(vel) == 3
                             and all(_number(x) for x in vel)))


def _telemetry(log: Log) -> TelemetryStore | None:
    store = TelemetryStore(history_s=math.inf)
    n = 0
    for r in log.read("telemetry"):
        items = list(_records(r.value))
        if not items and _other_telemetry(r.value):
            continue
        if not items or not all(_valid_item(i) for i in items):
            log.malformed("telemetry", r.line)
            continue
        for item in items:
            store.add(item)
            n += 1
    return store if n else None


def _valid_item(item) -> bool:
    return _attitude(item) if isinstance(item, Attitude) else (
        isinstance(item, Rangefinder) and _number(item.t_s))


def _other_telemetry(value) -> bool:
    """A telemetry line replay has no use for (a snapshot without attitude or range, another
    record type): not malformed."""
    return hasattr(value, "attitude") or (isinstance(value, dict) and "_type" in value)


def _records(value):
    if isinstance(value, (Attitude, Rangefinder)):
        yield value
    elif hasattr(value, "attitude") or hasattr(value, "rangefinder"):  # a Telemetry snapshot
        for item in (getattr(value, "attitude", None), getattr(value, "rangefinder", None)):
            if isinstance(item, (Attitude, Rangefinder)):
                yield item


def _plugins(config: dict) -> dict[str, str]:
    found = {}
    for where in (config, config.get("pipeline") or {}, config.get("options") or {}):
        if isinstance(where, dict):
            for key in PLUGIN_KEYS:
                value = where.get(key, where.get(f"{key}_"))
                if isinstance(value, str) and key not in found:
                    found[key] = value
    return found


def _scenario_camera(config: dict) -> dict | None:
    c = (config.get("scenario") or {}).get("camera") if isinstance(config.get("scenario"),
                                                                   dict) else None
    return c if isinstance(c, dict) else None


def _sim_camera(log: Log):
    """A `vl land --sim` log without camera.yaml (written before vl recorded it): the scenario's
    camera, as the simulator built it."""
    if _scenario_camera(log.config) is None:
        return log.camera()  # the error: the log has no camera.yaml
    from vlcli.sim.camera_source import scenario_camera
    from vlcli.sim.scenario import scenario_from_dict

    return scenario_camera(scenario_from_dict(log.config["scenario"],
                                              source=f"{log.path / 'config.json'}: scenario"))


def _sim_mount(config: dict) -> CameraMount:
    c = _scenario_camera(config)
    if c is None:
        return CameraMount()
    return CameraMount(*(float(c.get(k) or 0.0) for k in (
        "roll_deg", "pitch_deg", "yaw_deg", "forward_m", "right_m", "down_m")))


def _mount(log: Log) -> CameraMount | None:
    value = log.config.get("mount")
    mount = None
    if isinstance(value, dict):
        mount = CameraMount(**{k: v for k, v in value.items()
                               if k in CameraMount.__dataclass_fields__})
    elif isinstance(value, str) and value.strip():
        from vlcli.land.request import parse_mount

        try:
            mount = parse_mount(value)  # as vl land read it
        except InputError as exc:
            raise InputError(f"{exc}; give --mount", source=str(log.path / "config.json"),
                             field="mount") from None
    problem = mount.problem() if mount is not None else None
    if problem:
        raise InputError(f"{problem}; give --mount", source=str(log.path / "config.json"),
                         field="mount")
    return mount
