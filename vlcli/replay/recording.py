"""What every replay input becomes: frames with their capture times, and what goes with them."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from vlcli.camera import CameraModel
from vlcli.frames import CameraMount
from vlcli.pad import Pad


@dataclass(frozen=True)
class FrameRef:
    """One frame to replay: an image file, or frame ``video_frame`` of a video."""

    index: int
    t_s: float  # capture time on the recording's clock (a log's: the vehicle's)
    path: Path | None = None
    video: Path | None = None
    video_frame: int = 0
    truth: dict = field(default_factory=dict, compare=False)


@dataclass(frozen=True)
class Inputs:
    """The vehicle's state a frame's pipeline was (or is to be) given."""

    attitude: Any = None  # vlcli.mavlink.telemetry.Attitude
    rangefinder_m: float | None = None
    velocity_ned_mps: tuple | None = None  # LOCAL_POSITION_NED's (the rolling shutter's)


@dataclass
class Recording:
    name: str
    kind: str  # "log" | "video" | "images"
    frames: list[FrameRef]
    pad: Pad
    camera: CameraModel
    mount: CameraMount = field(default_factory=CameraMount)
    plugins: dict[str, str] = field(default_factory=dict)  # what the flight ran
    tracking: bool = False  # whether the flight's detector tracked (vl land --tracking)
    inputs: dict[int, Inputs] = field(default_factory=dict)  # frame index -> as in flight
    telemetry: Any = None  # a TelemetryStore on the vehicle clock (video + telemetry log)
    flight: dict[float, Any] = field(default_factory=dict)  # t_s -> in-flight TargetState
    flight_poses: dict[float, Any] = field(default_factory=dict)  # t_s -> in-flight pose
    events: list = field(default_factory=list)  # vlcli.land.events.Event
    latency: list[tuple[float, float]] = field(default_factory=list)  # (t_s, ms) in flight
    used: list[str] = field(default_factory=list)  # one line each: what was read
    skipped: list[str] = field(default_factory=list)  # one line each: what was left out

    @property
    def has_truth(self) -> bool:
        return any(f.truth for f in self.frames)
