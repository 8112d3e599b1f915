"""The benchmark's baseline: the target from the simulator's truth instead of the camera: the
pad's position relative to the vehicle at the frame's capture time, and its relative velocity
(a moving pad's own less the vehicle's), and the pad's own velocity over ground, known to
within ``PAD_VELOCITY_SIGMA_MPS`` (what the kf filter estimates, so servo chases as it would)."""

from __future__ import annotations

import time

import numpy as np

from vlcli.pipeline.pipeline import FrameResult
from vlcli.types import TargetState

PAD_VELOCITY_SIGMA_MPS = 0.01  # the truth's: far under servo's ff_max_sigma_mps


class TruthPipeline:
    """Same interface as :class:`vlcli.pipeline.pipeline.Pipeline`; the frame's true pose in."""

    def __init__(self, pipeline, placement):
        self.inner = pipeline
        self.camera = pipeline.camera
        self.placement = placement

    def check_frame_size(self, frame, source: str) -> None:
        self.inner.check_frame_size(frame, source)

    def process(self, frame, attitude=None, rangefinder_m=None,
                velocity_ned_mps=None) -> FrameResult:
        start = time.perf_counter()
        truth = frame.truth
        pad = truth.get("pad_ned_m", self.placement.origin_ned_m)
        rel = np.asarray(pad, dtype=float) - np.asarray(truth["p_ned_m"], dtype=float)
        # a moving pad: the target's velocity relative to the vehicle too
        pad_v = np.asarray(truth.get("pad_v_ned_mps", np.zeros(3)), dtype=float)
        rel_v = pad_v - np.asarray(truth.get("v_ned_mps", np.zeros(3)), dtype=float)
        state = TargetState(frame.t_capture_s, rel, rel_v, np.eye(6) * 1e-6, None, 0.0,
                            True, "truth", pad_velocity_ned_mps=pad_v.copy(),
                            pad_velocity_sigma_mps=np.full(3, PAD_VELOCITY_SIGMA_MPS))
        return FrameResult(frame.index, frame.t_capture_s, (), None, True, state,
                           time.perf_counter() - start)
