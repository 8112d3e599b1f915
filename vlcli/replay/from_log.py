"""A ``vl land`` log directory (docs/logs.md) as a :class:`Recording`, cut-off logs included."""

from __future__ import annotations

import math
from pathlib import Path

from vlcli.errors import InputError
from vlcli.frames import CameraMount
from vlcli.land.log import Log
from vlcli.mavlink.telemetry import Attitude, Rangefinder, TelemetryStore
from vlcli.replay.recording import FrameRef, Inputs, Recording
from vlcli.types import PoseEstimate, TargetState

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
    rec = Recording(name, "log", frames, pad, camera, mount or _mount(log.config)
                    or _sim_mount(log.config),
                    plugins=_plugins(log.config))
    rec.skipped.extend(log.problems)
    if dropped:
        rec.skipped.append(f"{len(dropped)} frames the recorder dropped in flight (not on "
                           "disk): not replayed")
    for r in log.read("inputs"):
        v = r.value
        if isinstance(v, dict) and isinstance(v.get("frame"), int):
            att = v.get("attitude")
            rng = v.get("rangefinder_m")
            rec.inputs[v["frame"]] = Inputs(att if isinstance(att, Attitude) else None,
                                            float(rng) if isinstance(rng, (int, float)) else None)
    if rec.inputs:
        rec.used.append(f"attitude and rangefinder as the flight's pipeline got them, "
                        f"{len(rec.inputs)} frames (inputs.jsonl)")
    else:
        rec.telemetry = _telemetry(log)
        rec.used.append("attitude and rangefinder interpolated from telemetry.jsonl"
                        if rec.telemetry is not None else
                        "no attitude in the log: the filter runs without it")
    rec.flight = {r.t_s: r.value for r in log.read("filter") if isinstance(r.value, TargetState)}
    rec.flight_poses = {r.t_s: r.value for r in log.read("estimates")
                        if isinstance(r.value, PoseEstimate)}
    rec.events = log.events()
    rec.latency = [(r.t_s, float(r.value.get("latency_ms")))
                   for r in log.read("status", decode=False)
                   if isinstance(r.value, dict) and isinstance(r.value.get("latency_ms"),
                                                                (int, float))]
    rec.used.append(f"{len(frames)} frames from {name}" + ("" if log.complete else
                                                           " (the run was cut short)"))
    if not frames:
        raise InputError("no frame in the log can be replayed" + (
            ": " + "; ".join(rec.skipped) if rec.skipped else ""), source=name)
    return rec


def _telemetry(log: Log) -> TelemetryStore | None:
    store = TelemetryStore(history_s=math.inf)
    n = 0
    for r in log.read("telemetry"):
        for item in _records(r.value):
            store.add(item)
            n += 1
    return store if n else None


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

    return scenario_camera(scenario_from_dict(log.config["scenario"]))


def _sim_mount(config: dict) -> CameraMount:
    c = _scenario_camera(config)
    if c is None:
        return CameraMount()
    return CameraMount(*(float(c.get(k) or 0.0) for k in (
        "roll_deg", "pitch_deg", "yaw_deg", "forward_m", "right_m", "down_m")))


def _mount(config: dict) -> CameraMount | None:
    value = config.get("mount")
    if isinstance(value, dict):
        fields = {k: float(v) for k, v in value.items()
                  if k in CameraMount.__dataclass_fields__ and isinstance(v, (int, float))}
        return CameraMount(**fields)
    if isinstance(value, str) and value.strip():
        from vlcli.land.request import parse_mount

        return parse_mount(value)  # as vl land read it
    return None
