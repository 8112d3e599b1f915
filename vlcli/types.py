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
    # OpenCV's order (a marker has just those; nested squares add their inner squares' corners)
    corners_px: np.ndarray
    points_pad_m: np.ndarray  # (N, 3) the same points in the pad frame
    size_m: float  # edge length of the marker or outer square
    kind: str = "aruco"  # "aruco" | "squares"
    dictionary: str | None = None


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
