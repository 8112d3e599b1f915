"""The dataclasses that flow through the pipeline (DESIGN.md: one pipeline, many front doors).

CameraSource --Frame--> Detector --[Detection]--> PoseEstimator --PoseEstimate--> ...
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Frame:
    """One camera image and when it was captured."""

    image: np.ndarray  # grey (H, W) or BGR (H, W, 3) uint8
    t_capture_s: float  # capture time, seconds (source's clock; monotonic for live sources)
    index: int = 0
    truth: dict = field(default_factory=dict, compare=False)  # simulators: true pose etc.


@dataclass(frozen=True)
class Detection:
    """Image points of one thing on the pad, each paired with its position on the pad."""

    marker_id: int  # ArUco id; for a nested-squares pattern, its index on the pad
    # (N, 2) distorted pixel coordinates; the first four are the outer square's corners in
    # OpenCV's order (a marker has just those; nested squares add their inner squares' corners,
    # the outer square being the largest one found: the pattern's own may be out of view)
    corners_px: np.ndarray
    points_pad_m: np.ndarray  # (N, 3) the same points in the pad frame
    size_m: float  # edge length of the marker or outer square (found)
    kind: str = "aruco"  # "aruco" | "squares"
    dictionary: str | None = None
    # False: the points are paired only up to the pattern's quarter turns about its centre, so
    # the yaw they give may be off by 90, 180 or 270 deg (nested squares whose orientation cue is
    # out of view or absent); the pattern's centre and the tilt are right whichever turn it is.
    yaw_resolved: bool = True
    # The detector's own measure of how far its corners scatter in this image, px per image
    # axis (vl's: from its edge fits' residuals; it grows with the noise over the edges'
    # contrast: a dim frame gained up, glare); None: the detector does not say.
    corner_sigma_px: float | None = None


@dataclass(frozen=True)
class DetectionHint:
    """Where a detector may look in one frame (tracking, :mod:`vlcli.detection.tracking`).

    Each region is a pixel box ``(x0, y0, x1, y1)`` (x1, y1 exclusive) searched at ``1/scale``
    of the full resolution (a power of 2, the one below for another integer: large markers are
    found on a downscaled image); corners are always refined at full resolution. A detector
    that takes no hint searches everywhere.
    """

    regions_px: tuple[tuple[int, int, int, int], ...]
    scales: tuple[int, ...]
    # per region, the (dictionary, id) of the marker found in the frame before that it is
    # for, None for others; a detector may find such a marker another way (aruco: an outer
    # marker from the marker nested in it)
    tracked: tuple[tuple[str, int] | None, ...] = ()
    # per region of a tracked marker, its predicted corners ((x, y) four times; the region
    # is the box around them plus a margin), None for others: a detector may leave out what
    # lies farther from them than that margin
    corners_px: tuple[tuple[tuple[float, float], ...] | None, ...] = ()


@dataclass(frozen=True)
class PoseEstimate:
    """Where the camera is in the pad frame (see docs/frames.md)."""

    R_pad_cam: np.ndarray  # (3, 3): columns are the camera axes in pad coordinates
    t_pad_cam_m: np.ndarray  # (3,): the camera centre in pad coordinates
    covariance: np.ndarray  # (6, 6): position (m) then rotation vector (rad), pad frame
    marker_ids: tuple[int, ...]
    reprojection_px: float  # RMS over the points used
    estimator: str
    notes: tuple[str, ...] = ()
    # (N, 2) where the pose projects the points minus where they were detected, over the
    # detections used, in order; optional (the validity gate projects them itself without)
    residuals_px: np.ndarray | None = field(default=None, compare=False)
    # False when the pad's turn about the optical axis is known only up to a quarter turn (a
    # nested-squares pattern whose turn cue is out of view): position and tilt still hold
    yaw_resolved: bool = True


@dataclass(frozen=True)
class TargetState:
    """Where the pad is relative to the vehicle, as a filter estimates it.

    The frame is the local level frame: north, east, down axes (the autopilot's local NED) with
    the origin at the vehicle's centre, so ``position_ned_m`` is the pad centre minus the vehicle
    centre and does not turn when the vehicle tilts.
    """

    t_s: float  # the time the state holds at, on the vehicle's clock (seconds since boot)
    position_ned_m: np.ndarray  # (3,) pad centre relative to the vehicle centre
    velocity_ned_mps: np.ndarray  # (3,) rate of change of position_ned_m
    covariance: np.ndarray  # (6, 6): position (m) then velocity (m/s)
    yaw_pad_rad: float | None  # the pad's +y axis heading, radians from north; None if unknown
    stale_s: float  # time since the last accepted vision update
    valid: bool  # False before the first fix or once too stale to act on
    height_source: str = "vision"  # "vision" | "rangefinder"
    marker_ids: tuple[int, ...] = ()  # the markers of the last accepted update
    # The pad's own velocity over ground, local NED (m/s; down is the deck's heave rate), and
    # its 1-sigma per axis; None when the filter does not estimate it (it needs the vehicle's
    # own velocity: ``Measurement.vehicle_velocity_ned_mps``)
    pad_velocity_ned_mps: np.ndarray | None = None
    pad_velocity_sigma_mps: np.ndarray | None = None

    @property
    def horizontal_error_m(self) -> float:
        return float(np.hypot(self.position_ned_m[0], self.position_ned_m[1]))

    @property
    def height_m(self) -> float:
        """Height of the vehicle above the pad."""
        return float(self.position_ned_m[2])


@dataclass(frozen=True)
class Measurement:
    """What a filter fuses for one camera frame: the pose and the vehicle's state at capture.

    Attitude and rangefinder are taken at ``t_s`` (interpolated from telemetry), not the latest.
    """

    t_s: float  # capture time on the vehicle's clock (seconds since boot)
    pose: PoseEstimate | None  # camera in the pad frame, already through the validity gate
    R_ned_body: np.ndarray | None  # (3, 3) vehicle attitude at t_s; None if unknown
    R_body_cam: np.ndarray  # (3, 3) camera mount rotation (vlcli.frames.CameraMount)
    t_body_cam_m: np.ndarray  # (3,) camera offset from the vehicle centre, body FRD
    rangefinder_m: float | None = None  # downward range at t_s, None when out of range/absent
    # (3,) the vehicle's velocity over ground at t_s, local NED (LOCAL_POSITION_NED), m/s;
    # None when unknown (a filter then cannot tell the pad's motion from the vehicle's)
    vehicle_velocity_ned_mps: np.ndarray | None = None


@dataclass(frozen=True)
class Command:
    """What a controller asks the link to send for one :class:`TargetState`.

    ``kind`` "landing_target": LANDING_TARGET in MAV_FRAME_BODY_FRD, the pad centre from the
    vehicle centre (``position_body_frd_m``, ``distance_m``, and the same direction as
    ``angle_x_rad``/``angle_y_rad`` the way ArduPilot reads them); "velocity": a GUIDED velocity
    setpoint in local NED; "none": nothing to send for this state (``reason`` says why).
    """

    kind: str
    t_s: float  # capture time of the state it answers, vehicle clock
    position_body_frd_m: np.ndarray | None = None
    distance_m: float = 0.0
    angle_x_rad: float = 0.0
    angle_y_rad: float = 0.0
    velocity_ned_mps: np.ndarray | None = None
    yaw_rate_radps: float | None = None
    reason: str = ""
