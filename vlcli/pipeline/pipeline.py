"""The one path a frame takes: detector -> estimator -> filter (-> controller, by the runner).

Pure: a :class:`Frame` and the vehicle's attitude and range at its capture time in, a
:class:`FrameResult` out. ``vl land`` runs it live, ``vl replay`` on recorded frames; the
plugins are found once (by name) and called directly per frame.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np


from vlcli import plugins
from vlcli.camera import CameraModel
from vlcli.errors import InputError, PluginError, VlError
from vlcli.estimation.attitude import Attitude
from vlcli.estimation.gate import GateResult, PoseGate
from vlcli.estimation.rolling_shutter import CameraMotion
from vlcli.frames import CameraMount
from vlcli.pad import Pad
from vlcli.plugin_calls import call, wrong
from vlcli.detection.tracking import Tracker, takes_hint
from vlcli.types import Detection, DetectionHint, Frame, Measurement, PoseEstimate, TargetState


@dataclass(frozen=True)
class FrameResult:
    frame_index: int
    t_capture_s: float
    detections: tuple[Detection, ...]
    pose: PoseEstimate | None
    accepted: bool  # the filter took the measurement
    state: TargetState
    compute_s: float  # wall time the pipeline spent on this frame
    reason: str = ""  # why there is no pose, if there is none


@dataclass(frozen=True)
class Measured:
    """A frame's detections and pose, before the filter (:meth:`Pipeline.measure`)."""

    frame_index: int
    t_capture_s: float
    detections: tuple[Detection, ...]
    pose: PoseEstimate | None
    reason: str
    compute_s: float
    rejected_ids: tuple[int, ...] = ()  # markers the validity gate dropped


class Pipeline:
    def __init__(self, pad: Pad, camera: CameraModel | None, mount: CameraMount, *, detector,
                 estimator, filter, names: dict[str, str] | None = None,
                 tracking: bool = False):
        self.pad = pad
        self.camera = camera
        self.mount = mount
        self._R_body_cam = mount.R_body_cam  # used thrice a frame; the mount is frozen
        self._attitude_R: tuple = (None, None)  # the last attitude and its R_ned_body
        self.detector = detector
        self.estimator = estimator
        self.filter = filter
        self.names = names or {}
        # tracking (image sequences: land, replay) needs a detector that takes a hint
        self.tracker = Tracker(pad, camera) if tracking and takes_hint(detector) else None

    @classmethod
    def from_plugins(cls, pad: Pad, camera: CameraModel | None,
                     mount: CameraMount = CameraMount(), *, detector: str = "aruco",
                     estimator: str = "joint", filter: str | None = "none",
                     filter_config: dict | None = None, estimator_options: dict | None = None,
                     registry: plugins.Registry | None = None,
                     tracking: bool = False) -> "Pipeline":
        """The named plugins, built once. ``filter`` None: detection and estimation only
        (``vl locate``, which has no vehicle); ``camera`` None: uncalibrated estimators;
        ``tracking``: frames are a sequence, each searched where the ones before predict
        (:mod:`vlcli.detection.tracking`)."""
        registry = registry or plugins.registry()
        found = {}
        for hook, name, flag in (("detectors", detector, "--detector"),
                                 ("estimators", estimator, "--estimator"),
                                 ("filters", filter, "--filter")):
            if name is not None:
                found[hook] = registry.get(hook, name, option=flag)
        made = call("estimator", estimator, "factory", found["estimators"].factory, pad, camera,
                    **(estimator_options or {}))
        return cls(pad, camera, mount,
                   detector=call("detector", detector, "factory", found["detectors"].factory,
                                 pad, camera),
                   estimator=PoseGate(made, camera, estimator),
                   filter=None if filter is None else call("filter", filter, "factory",
                                                           found["filters"].factory,
                                                           filter_config),
                   names={"detector": detector, "estimator": estimator, "filter": filter},
                   tracking=tracking)

    def check_frame_size(self, frame: Frame, source: str) -> None:
        h, w = frame.image.shape[:2]
        if (w, h) != self.camera.size:
            raise InputError(f"frames are {w}x{h} px but the camera model "
                             f"{self.camera.name} is for {self.camera.width_px}x"
                             f"{self.camera.height_px} px", field=f"--source {source}")

    def estimate(self, detections: list[Detection], attitude=None,
                 image_size_px: tuple[int, int] | None = None, motion=None) -> GateResult:
        """The camera's pose from the detections, through the validity gate (land never flies
        on a pose it refuses), with the markers it dropped and its reason when there is none;
        ``motion`` (the camera's over the frame) undoes a rolling shutter."""
        try:
            return self.estimator.estimate(detections, attitude, image_size_px=image_size_px,
                                           motion=motion)
        except PluginError:
            raise
        except VlError as exc:
            return GateResult(None, (), (), str(exc))

    def detect(self, image, hint: DetectionHint | None = None) -> tuple[Detection, ...]:
        """The detector's markers; a detector that raises or returns anything but a list of
        :class:`Detection` is named in a :class:`PluginError`."""
        name = self.names.get("detector")
        if hint is None:
            got = call("detector", name, "detect", self.detector.detect, image)
        else:
            got = call("detector", name, "detect", self.detector.detect, image, hint=hint)
        if not isinstance(got, (list, tuple)) or not all(isinstance(d, Detection) for d in got):
            raise wrong("detector", name, "detect", got, "a list of Detection")
        return tuple(got)

    def _R_ned_body(self, attitude, required: bool = True):
        """``attitude.R_ned_body``, worked out once per attitude: the tracker and the filter
        both use it (an attitude is frozen: it cannot go stale). Not ``required``: None for
        an attitude without one."""
        last, R = self._attitude_R
        if last is not attitude:
            R = getattr(attitude, "R_ned_body", None)
            self._attitude_R = (attitude, R)
        if R is None and required:
            return attitude.R_ned_body  # its AttributeError
        return R

    def camera_motion(self, attitude, velocity_ned_mps) -> CameraMotion | None:
        """The camera's motion from the vehicle's attitude and body rates (ATTITUDE) and
        velocity (LOCAL_POSITION_NED, m/s), through the mount; None without either."""
        if attitude is None or velocity_ned_mps is None \
                or not hasattr(attitude, "rollspeed_radps"):
            return None
        return CameraMotion.of_vehicle(
            self._R_ned_body(attitude), velocity_ned_mps,
            (attitude.rollspeed_radps, attitude.pitchspeed_radps, attitude.yawspeed_radps),
            self.mount.R_body_cam, self.mount.t_body_cam_m)

    def measure(self, frame: Frame, attitude=None,
                detections: tuple[Detection, ...] | None = None,
                velocity_ned_mps=None) -> Measured:
        """Detection and estimation: per frame and independent of every other frame (replay
        runs this part in parallel). ``detections`` already found skip the detector;
        ``velocity_ned_mps`` (the vehicle's, with ``attitude``'s rates) undoes a rolling
        shutter the camera file states."""
        start = time.perf_counter()
        if detections is None:
            detections = self.detect(frame.image) if self.tracker is None \
                else self._detect_tracked(frame, attitude)
        pose, reason, rejected = None, "", ()
        if detections:
            prior = None if attitude is None else Attitude(attitude.roll_rad, attitude.pitch_rad,
                                                           self._R_body_cam)
            h, w = frame.image.shape[:2]
            result = self.estimate(list(detections), prior, image_size_px=(w, h),
                                   motion=self.camera_motion(attitude, velocity_ned_mps))
            pose, rejected = result.pose, result.rejected_ids
            if pose is None:
                reason = result.reason or "no pose from markers " + ", ".join(
                    str(d.marker_id) for d in detections)
        else:
            reason = "no pad marker in view"
        return Measured(frame.index, frame.t_capture_s, tuple(detections), pose, reason,
                        time.perf_counter() - start, rejected)

    def _detect_tracked(self, frame: Frame, attitude) -> tuple[Detection, ...]:
        """Detection in the regions the tracker predicts, the whole image when it says so."""
        R_body = self._R_ned_body(attitude, required=False)
        R_ned_cam = None if R_body is None else R_body @ self._R_body_cam
        h, w = frame.image.shape[:2]
        hint = self.tracker.hint(frame.t_capture_s, (w, h), R_ned_cam)
        detections = None
        if hint is not None:
            detections = self.detect(frame.image, hint)
            if self.tracker.search_whole(detections):
                detections = None
        whole = detections is None
        if whole:
            detections = self.detect(frame.image)
        self.tracker.update(detections, frame.t_capture_s, whole, R_ned_cam)
        return detections

    def reset_tracking(self) -> None:
        """The next frame starts a new sequence (searched whole)."""
        if self.tracker is not None:
            self.tracker.reset()

    def fuse(self, measured: Measured, attitude=None, rangefinder_m: float | None = None,
             velocity_ned_mps=None) -> FrameResult:
        """The filter's part: sequential, frames in capture order; ``velocity_ned_mps`` (the
        vehicle's) lets a filter tell the pad's own motion from the vehicle's."""
        start = time.perf_counter()
        R_ned_body = None if attitude is None else self._R_ned_body(attitude)
        t_s, pose, reason = measured.t_capture_s, measured.pose, measured.reason
        name = self.names.get("filter")
        call("filter", name, "predict", self.filter.predict, t_s)
        accepted = False
        if pose is not None:
            accepted = bool(call("filter", name, "update", self.filter.update, Measurement(
                t_s, pose, R_ned_body, self._R_body_cam, self.mount.t_body_cam_m,
                rangefinder_m, None if velocity_ned_mps is None
                else np.asarray(velocity_ned_mps, dtype=float))))
            if not accepted:
                reason = "the filter refused the pose"
        return FrameResult(measured.frame_index, t_s, measured.detections, pose, accepted,
                           self._filter_state(), measured.compute_s + time.perf_counter() -
                           start, reason)

    def _filter_state(self) -> TargetState:
        name = self.names.get("filter")
        state = call("filter", name, "state", lambda: self.filter.state)
        if not isinstance(state, TargetState):
            raise wrong("filter", name, "state", state, "a TargetState")
        return state

    def process(self, frame: Frame, attitude=None, rangefinder_m: float | None = None,
                velocity_ned_mps=None) -> FrameResult:
        """One frame; ``attitude`` (a :class:`vlcli.mavlink.telemetry.Attitude`),
        ``rangefinder_m`` and ``velocity_ned_mps`` at its capture time, ``None`` when
        unknown."""
        return self.fuse(self.measure(frame, attitude, velocity_ned_mps=velocity_ned_mps),
                         attitude, rangefinder_m, velocity_ned_mps)

    def predict(self, t_s: float) -> TargetState:
        call("filter", self.names.get("filter"), "predict", self.filter.predict, t_s)
        return self._filter_state()

