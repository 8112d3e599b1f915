"""Replay inputs rendered on the spot: a vehicle rocking over the aruco-8 pad as a video or a
folder of images (with each frame's exact camera pose), and the same motion in the telemetry
logs an autopilot writes (a tlog through pymavlink, an ArduPilot dataflash .bin)."""

from __future__ import annotations

import csv
import json
import math
import struct
from pathlib import Path

import numpy as np

from support.dataflash import (ATT, ATT_LEGACY, RANGEFINDER_GOOD, RFND, ROTATION_PITCH_270,
                               DataflashWriter)

HEIGHT_M = 2.0
P_NED_M = (0.1, -0.05, -HEIGHT_M)  # the vehicle; the pad lies at the local origin
SIZE = (640, 360)


def rocking_rpy(t: float) -> tuple[float, float, float]:
    """Roll, pitch, yaw (rad) of the vehicle at time t: enough rocking and turning for the
    clock offset to be found from the motion."""
    return (math.radians(6) * math.sin(2 * math.pi * 0.7 * t),
            math.radians(5) * math.sin(2 * math.pi * 0.45 * t + 1.0),
            math.radians(25) * math.sin(2 * math.pi * 0.23 * t))


def still_position(t: float) -> tuple[float, float, float]:
    return P_NED_M


def save_camera_file(directory: Path):
    """The 640x360 camera every render here uses, saved as camera.yaml; the model."""
    from vlcli.camera.file import load_camera, save_camera

    camera = load_camera("generic-720p").scaled(*SIZE)
    save_camera(camera, Path(directory) / "camera.yaml", "ros")
    return camera


def render(camera, times_s, rpy=rocking_rpy, p_ned_m=still_position):
    """Yields (t, BGR image, CameraPose) for each time: the pad as the body-fixed downward
    camera sees it with the vehicle at ``p_ned_m(t)`` turned by ``rpy(t)``."""
    import cv2

    from vlcli.frames import CameraMount, PadPlacement, camera_pose_in_pad
    from vlcli.geometry import matrix_from_rpy
    from vlcli.pad.resolve import resolve_pad
    from vlcli.synth.capture import SyntheticCamera
    from vlcli.synth.effects import Effects

    cam = SyntheticCamera(camera, resolve_pad("aruco-8"))
    for t in times_s:
        pose = camera_pose_in_pad(list(p_ned_m(t)), matrix_from_rpy(*rpy(t)), CameraMount(),
                                  PadPlacement())
        image, _ = cam.capture(pose, Effects.none())
        yield t, (cv2.cvtColor(image, cv2.COLOR_GRAY2BGR) if image.ndim == 2 else image), pose


def write_video(path: Path, camera, fps: float, seconds: float, **motion) -> Path:
    import cv2

    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), fps, SIZE, True)
    for _, image, _ in render(camera, [i / fps for i in range(int(seconds * fps))], **motion):
        writer.write(image)
    writer.release()
    return path


def write_tlog(path: Path, offset_s: float, end_s: float, rpy=rocking_rpy,
               step_s: float = 0.02) -> Path:
    """ATTITUDE at 50 Hz from boot to ``end_s`` (vehicle clock = video clock + offset_s),
    written by pymavlink."""
    from pymavlink import mavutil

    tlog = mavutil.mavlogfile(str(path), write=True)
    for k in range(int(end_s / step_s)):
        t = k * step_s
        tlog.write(struct.pack(">Q", int((1.7e9 + t) * 1e6)))  # a tlog's own time stamp
        r, p, y = rpy(t - offset_s)
        tlog.mav.attitude_send(int(round(t * 1000)), r, p, y, 0.0, 0.0, 0.0)
    tlog.close()
    return path


def write_bin(path: Path, offset_s: float, end_s: float, rpy=rocking_rpy,
              height_m=lambda t: HEIGHT_M, legacy: bool = False,
              forward_range_m: float | None = None, step_s: float = 0.02,
              start_s: float = 0.0) -> Path:
    """An ArduPilot dataflash log from ``start_s`` to ``end_s`` (TimeUS on the vehicle clock =
    video clock + offset_s): ATT at 50 Hz in degrees, yaw 0-360 as ArduPilot logs it, and RFND
    at 25 Hz from a downward rangefinder (instance 0) reading ``height_m(video time)``; with
    ``forward_range_m`` a second, forward-facing one (instance 1) too. ``legacy``: the
    centidegree ATT of ArduPilot up to 4.4."""
    with DataflashWriter(path) as log:
        log.define(*(ATT_LEGACY if legacy else ATT))
        log.define(*RFND)
        for k in range(int(round(start_s / step_s)), int(end_s / step_s)):
            t = k * step_s
            t_us = int(round(t * 1e6))
            roll, pitch, yaw = (math.degrees(a) for a in rpy(t - offset_s))
            yaw %= 360.0
            log.write("ATT", TimeUS=t_us, DesRoll=roll, Roll=roll, DesPitch=pitch, Pitch=pitch,
                      DesYaw=yaw, Yaw=yaw, **({} if legacy else {"AEKF": 3}))
            if k % 2 == 0:
                log.write("RFND", TimeUS=t_us + 300, Instance=0, Dist=height_m(t - offset_s),
                          Stat=RANGEFINDER_GOOD, Orient=ROTATION_PITCH_270, Quality=100)
                if forward_range_m is not None:
                    log.write("RFND", TimeUS=t_us + 400, Instance=1, Dist=forward_range_m,
                              Stat=RANGEFINDER_GOOD, Orient=0, Quality=100)
    return path


def replay_json(*args) -> dict:
    """``vl replay ARGS --json`` through the CLI; the summary (the run must succeed)."""
    from typer.testing import CliRunner

    from vlcli.cli import app

    result = CliRunner().invoke(app, ["replay", *map(str, args), "--json"])
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout)


def csv_rows(path: Path) -> list[dict]:
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def valid_column(rows: list[dict], name: str) -> np.ndarray:
    return np.array([float(r[name]) for r in rows if r["valid"] == "True"])
