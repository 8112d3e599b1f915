"""The ``none`` filter: the latest measurement as the state, no smoothing, no gate (for
comparing against ``kf``). The rangefinder takes over the height below the same height."""

from __future__ import annotations

import math

import numpy as np

from vlcli.filtering.config import FilterConfig, filter_config
from vlcli.filtering.kf import UNKNOWN_VARIANCE
from vlcli.filtering.measurement import pad_fix, rangefinder_height_m
from vlcli.types import Measurement, TargetState


_UNKNOWN = np.eye(6) * UNKNOWN_VARIANCE  # copied per update: built once


class LatestMeasurement:
    name = "none"

    def __init__(self, config: FilterConfig | None = None):
        self.config = filter_config(config)
        self._t_now: float | None = None
        self._t_vision: float | None = None
        self._position = np.zeros(3)
        self._covariance = np.eye(6) * UNKNOWN_VARIANCE
        self._yaw: float | None = None
        self._height_source = "vision"
        self._marker_ids: tuple[int, ...] = ()

    def predict(self, t_s: float) -> None:
        if self._t_now is None or t_s > self._t_now:
            self._t_now = float(t_s)

    def update(self, m: Measurement) -> bool:
        """``True`` when the measurement had a usable pose (every one is taken)."""
        self.predict(m.t_s)
        fix = pad_fix(m, self.config.attitude_sigma_rad)
        if fix is None:
            return False
        position, covariance = fix.position_ned_m.copy(), fix.covariance.copy()
        height = rangefinder_height_m(m, self.config.rangefinder_max_tilt_rad)
        self._height_source = "vision"
        if height is not None and height < self.config.rangefinder_takeover_m:
            position[2] = height
            covariance[2, :] = covariance[:, 2] = 0.0
            covariance[2, 2] = self.config.rangefinder_sigma_m**2
            self._height_source = "rangefinder"
        self._position = position
        self._covariance = _UNKNOWN.copy()  # velocity: unknown
        self._covariance[:3, :3] = covariance
        self._yaw = fix.yaw_pad_rad
        self._t_vision = m.t_s
        self._marker_ids = tuple(m.pose.marker_ids)
        return True

    @property
    def state(self) -> TargetState:
        t = 0.0 if self._t_now is None else self._t_now
        stale = math.inf if self._t_vision is None else t - self._t_vision
        return TargetState(t, self._position.copy(), np.zeros(3), self._covariance.copy(),
                           self._yaw, stale, stale <= self.config.stale_limit_s,
                           self._height_source, self._marker_ids)
