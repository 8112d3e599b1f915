"""Camera faults for ``vl land --sim`` (the link's faults are vl sim's own): the pad hidden
below a height for a while (target lost), and the camera freezing (no frames for a while)."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np


@dataclass(frozen=True)
class CameraFaults:
    target_lost_at_m: float = math.nan  # hide the pad once the camera is this high or lower...
    target_lost_s: float = 5.0  # ...for this long (vehicle clock)
    freeze_at_s: float = math.nan  # no frames from this vehicle time...
    freeze_s: float = 3.0  # ...for this long

    @property
    def any(self) -> bool:
        return not (math.isnan(self.target_lost_at_m) and math.isnan(self.freeze_at_s))


class FaultyCamera:
    """Wraps a polling camera whose frames carry their truth (the ``sim`` camera)."""

    def __init__(self, camera, faults: CameraFaults):
        self.camera = camera
        self.faults = faults
        self.error = None
        self.ended = False
        self._lost_from_s: float | None = None
        self._been_above = False  # the fault is for the way down, not the take-off

    def poll(self, timeout_s: float = 0.0):
        frame = self.camera.poll(timeout_s)
        if frame is None:
            return None
        f, t = self.faults, frame.t_capture_s
        if not math.isnan(f.freeze_at_s) and f.freeze_at_s <= t < f.freeze_at_s + f.freeze_s:
            return None
        if not math.isnan(f.target_lost_at_m) and self._lost_from_s is None:
            height = -float(frame.truth["p_ned_m"][2]) if "p_ned_m" in frame.truth else math.inf
            self._been_above = self._been_above or height > f.target_lost_at_m + 0.5
            if not self._been_above:
                pass
            elif 0.2 < height <= f.target_lost_at_m or (f.target_lost_at_m < 0.5 and
                                                      height <= f.target_lost_at_m):
                self._lost_from_s = t
        if self._lost_from_s is not None and t < self._lost_from_s + f.target_lost_s:
            blank = np.full_like(frame.image, int(np.median(frame.image[:8, :8])))
            return replace(frame, image=blank)
        return frame

    @property
    def wrapped(self):
        return self.camera

    def close(self) -> None:
        self.camera.close()
