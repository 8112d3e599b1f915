"""``vl locate``'s core: where the camera was, in the pad frame, for each image of a list.

Inputs (image files, folders, globs, video files: every frame) come from the one input
expander, :mod:`vlcli.pipeline.inputs`. Each item is checked (an unreadable image, a size that
does not match the camera file) and run through one detector and one estimator built once. A bad item
gives a :class:`Located` carrying its error; the other items still run. No typer or rich here: the command formats what this returns.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field

import numpy as np

from vlcli import plugins
from vlcli.camera import CameraModel
from vlcli.errors import PluginError
from vlcli.geometry import camera_rpy_deg
from vlcli.pipeline.inputs import Item, read_all
from vlcli.pipeline.pipeline import Pipeline
from vlcli.pad import Pad
from vlcli.types import Detection, Frame, PoseEstimate

CALIBRATED_ESTIMATOR = "joint"
UNCALIBRATED_ESTIMATOR = "planar"


@dataclass(frozen=True)
class Located:
    """What ``vl locate`` found in one image."""

    image: str
    found: bool
    pose: PoseEstimate | None = None
    detections: tuple[Detection, ...] = ()
    rejected_ids: tuple[int, ...] = ()  # detected markers the validity gate dropped
    error: str | None = None  # an input problem with this item (exit status 2)
    reason: str | None = None  # why a readable image gave no position
    size_px: tuple[int, int] | None = None  # width, height
    detector: str = ""
    estimator: str = ""
    calibrated: bool = True
    t_s: float | None = None

    @property
    def position_m(self) -> np.ndarray | None:
        return None if self.pose is None else np.asarray(self.pose.t_pad_cam_m, dtype=float)

    @property
    def rpy_deg(self) -> tuple[float, float, float] | None:
        return None if self.pose is None else camera_rpy_deg(self.pose.R_pad_cam)

    def to_json(self) -> dict:
        """The JSON object documented in docs/locate.md."""
        pose = self.pose
        out = {
            "image": self.image,
            "found": self.found,
            "position_m": _floats(self.position_m),
            "rpy_deg": _floats(self.rpy_deg),
            "marker_ids": list(pose.marker_ids) if pose is not None else [],
            "rejected_ids": [int(i) for i in self.rejected_ids],
            "reprojection_px": _float(pose.reprojection_px) if pose is not None else None,
            "estimator": self.estimator,
            "detector": self.detector,
            "calibrated": self.calibrated,
            "position_sigma_m": _floats(np.sqrt(np.clip(np.diag(pose.covariance)[:3], 0, None)))
            if pose is not None and pose.covariance is not None else None,
            "size_px": list(self.size_px) if self.size_px else None,
            "detections": [{"id": int(d.marker_id), "kind": d.kind,
                            "corners_px": np.round(np.asarray(d.corners_px), 3).tolist()}
                           for d in self.detections],
            "notes": list(pose.notes) if pose is not None else [],
            "yaw_resolved": pose.yaw_resolved if pose is not None else None,
        }
        if self.t_s is not None:
            out["t_s"] = round(self.t_s, 6)
        if self.error is not None:
            out["error"] = self.error
        if self.reason is not None:
            out["reason"] = self.reason
        return out


def _float(x) -> float | None:
    x = float(x)
    return round(x, 6) if math.isfinite(x) else None


def _floats(values) -> list | None:
    return None if values is None else [_float(v) for v in values]


# --- The pipeline ----------------------------------------------------------------------------


@dataclass
class Locator:
    """A detector and an estimator for one pad and camera, built once, run per image."""

    pad: Pad
    camera: CameraModel | None = None
    detector_name: str = "aruco"
    estimator_name: str | None = None  # default: joint with a camera, planar without
    camera_label: str | None = None  # how the user named the camera file, for messages
    registry: plugins.Registry | None = None
    estimator_options: dict = field(default_factory=dict)  # keyword arguments to its factory
    _pipeline: Pipeline = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if self.estimator_name is None:
            self.estimator_name = CALIBRATED_ESTIMATOR if self.camera is not None \
                else UNCALIBRATED_ESTIMATOR
        # the pipeline land and replay run, without the filter: a photo has no vehicle
        self._pipeline = Pipeline.from_plugins(
            self.pad, self.camera, detector=self.detector_name, estimator=self.estimator_name,
            filter=None, estimator_options=self.estimator_options, registry=self.registry)

    @property
    def calibrated(self) -> bool:
        return self.camera is not None

    def locate(self, item: Item) -> Located:
        base = {"image": item.name, "detector": self.detector_name,
                "estimator": self.estimator_name, "calibrated": self.calibrated, "t_s": item.t_s}
        if item.error is not None:
            return Located(found=False, error=item.error, **base)
        h, w = item.image.shape[:2]
        base["size_px"] = (w, h)
        if self.camera is not None and (w, h) != self.camera.size:
            label = self.camera_label or self.camera.name
            return Located(found=False, error=(
                f"image is {w}x{h} px but the camera file {label} is for "
                f"{self.camera.width_px}x{self.camera.height_px} px"), **base)
        try:
            m = self._pipeline.measure(Frame(item.image, item.t_s or 0.0))
        except PluginError as exc:
            raise PluginError(f"{item.name}: {exc}") from exc
        if not m.detections:
            return Located(found=False, reason="no pad marker found", **base)
        return Located(found=m.pose is not None, pose=m.pose, detections=m.detections,
                       rejected_ids=m.rejected_ids, reason=m.reason or None, **base)

    def run(self, specs: Iterable[str]) -> Iterator[tuple[Item, Located]]:
        for item in read_all(specs):
            yield item, self.locate(item)


def exit_status(results: Iterable[Located]) -> int:
    """0 when every image was located, 1 when some had no pad, 2 when some could not be used."""
    status = 0
    for r in results:
        if r.error is not None:
            return 2
        if not r.found:
            status = 1
    return status
