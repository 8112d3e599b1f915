"""The benchmark's baseline: the target from the simulator's truth instead of the camera."""

from __future__ import annotations

import time

import numpy as np

from vlcli.pipeline.pipeline import FrameResult
from vlcli.types import TargetState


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
        rel = np.asarray(self.placement.origin_ned_m, dtype=float) - np.asarray(
            frame.truth["p_ned_m"], dtype=float)
        state = TargetState(frame.t_capture_s, rel, np.zeros(3), np.eye(6) * 1e-6, None, 0.0,
                            True, "truth")
        return FrameResult(frame.index, frame.t_capture_s, (), None, True, state,
                           time.perf_counter() - start)
