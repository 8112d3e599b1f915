"""The ``kf`` filter: the pad's position and velocity relative to the vehicle (filterpy).

State: the pad centre minus the vehicle centre, north/east/down (m), and its rate (m/s), with
a constant-velocity model driven by white acceleration (the vehicle's own, the pad is still).
Beside it a scalar filter keeps the pad's heading, wrapped to (-pi, pi].

The posterior stays at the capture time of the last fused measurement; ``predict(t_s)`` only
moves the time the ``state`` is reported at, so a frame captured before the last ``predict``
still fuses at its own capture time. A measurement older than the posterior is refused.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from filterpy.common import Q_continuous_white_noise
from filterpy.kalman import KalmanFilter
from scipy.stats import chi2

from vlcli.filtering.config import FilterConfig, filter_config
from vlcli.filtering.measurement import pad_fix, rangefinder_height_m
from vlcli.types import Measurement, TargetState

UNKNOWN_VARIANCE = 1e6
HEIGHT_ROW = np.array([[0.0, 0.0, 1.0, 0.0, 0.0, 0.0]])


@lru_cache(maxsize=64)
def gate_threshold(probability: float, dof: int) -> float:
    """The chi-square quantile a squared Mahalanobis distance must not exceed."""
    return float(chi2.ppf(probability, dof))


def _wrap(a: float) -> float:
    return math.remainder(a, 2.0 * math.pi)


class KalmanTargetFilter:
    """Vision pose + attitude + rangefinder, gated by Mahalanobis distance."""

    name = "kf"

    def __init__(self, config: FilterConfig | None = None):
        self.config = filter_config(config)
        kf = KalmanFilter(dim_x=6, dim_z=3)
        kf.H = np.hstack([np.eye(3), np.zeros((3, 3))])
        self._kf = kf
        self._t_post: float | None = None  # when the posterior holds
        self._t_now: float | None = None  # when the state is reported
        self._t_vision: float | None = None
        self._yaw: float | None = None
        self._yaw_var = 0.0
        self._rangefinder_mode = False
        self._height_source = "vision"
        self._marker_ids: tuple[int, ...] = ()
        self._rejected_in_row = {"vision": 0, "rangefinder": 0, "yaw": 0}
        self.last_mahalanobis2: float | None = None  # of the last gated vision update

    # --- the hook's interface ---

    def predict(self, t_s: float) -> None:
        """Report the state at ``t_s`` from now on (never earlier than already reported)."""
        if self._t_now is None or t_s > self._t_now:
            self._t_now = float(t_s)

    def update(self, m: Measurement) -> bool:
        """Fuse one frame's measurement; ``True`` when its pose was accepted (for a
        measurement without a pose: when its rangefinder height was)."""
        self.predict(m.t_s)
        if self._t_post is not None and m.t_s < self._t_post - 1e-9:
            return False  # older than what is already fused
        fix = pad_fix(m, self.config.attitude_sigma_rad)
        height = rangefinder_height_m(m, self.config.rangefinder_max_tilt_rad)
        self._update_rangefinder_mode(height)
        stale = self._t_vision is None or m.t_s - self._t_vision > self.config.stale_limit_s
        accepted = False
        if fix is not None:
            if stale:
                self._start(m.t_s, fix, height)
                accepted = True
            else:
                self._propagate_to(m.t_s)
                accepted = self._vision_update(m.t_s, fix, height)
            if accepted:
                self._t_vision = m.t_s
                self._marker_ids = tuple(m.pose.marker_ids)
        if self._rangefinder_mode and height is not None and not stale and not accepted:
            # a range on its own (no pose, or a refused one) still holds the height
            self._propagate_to(m.t_s)
            range_ok = self._height_update(height)
            return range_ok if fix is None else False
        return accepted

    @property
    def state(self) -> TargetState:
        if self._t_post is None:
            t = 0.0 if self._t_now is None else self._t_now
            return TargetState(t, np.zeros(3), np.zeros(3), np.eye(6) * UNKNOWN_VARIANCE, None,
                               math.inf, False, self._height_source, ())
        dt = max(0.0, self._t_now - self._t_post)
        F, Q = self._model(dt)
        x = F @ self._kf.x.ravel()
        P = F @ self._kf.P @ F.T + Q
        stale = self._t_now - self._t_vision
        return TargetState(self._t_now, x[:3].copy(), x[3:].copy(), 0.5 * (P + P.T),
                           self._yaw, stale, stale <= self.config.stale_limit_s,
                           self._height_source, self._marker_ids)

    @property
    def yaw_sigma_rad(self) -> float | None:
        if self._yaw is None:
            return None
        dt = max(0.0, self._t_now - self._t_post)
        return math.sqrt(self._yaw_var + self.config.yaw_drift_sigma_rad**2 * dt)

    # --- the model ---

    def _model(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        F = np.eye(6)
        F[:3, 3:] = np.eye(3) * dt
        Q = Q_continuous_white_noise(dim=2, dt=dt, spectral_density=self.config.accel_sigma_mps2**2,
                                     block_size=3, order_by_dim=False)
        return F, Q

    def _propagate_to(self, t_s: float) -> None:
        dt = t_s - self._t_post
        if dt > 0:
            self._kf.F, self._kf.Q = self._model(dt)
            self._kf.predict()
            self._yaw_var += self.config.yaw_drift_sigma_rad**2 * dt
            self._t_post = t_s

    def _start(self, t_s: float, fix, height: float | None) -> None:
        x = np.zeros(6)
        x[:3] = fix.position_ned_m
        P = np.zeros((6, 6))
        P[:3, :3] = fix.covariance
        P[3:, 3:] = np.eye(3) * self.config.init_velocity_sigma_mps**2
        self._height_source = "vision"
        if self._rangefinder_mode and height is not None:
            x[2] = height
            P[2, :3] = P[:3, 2] = 0.0
            P[2, 2] = self.config.rangefinder_sigma_m**2
            self._height_source = "rangefinder"
        self._kf.x = x.reshape(6, 1)
        self._kf.P = P
        self._t_post = t_s
        self._yaw, self._yaw_var = None, 0.0
        if math.isfinite(fix.yaw_variance):
            self._yaw, self._yaw_var = _wrap(fix.yaw_pad_rad), fix.yaw_variance
        self._rejected_in_row = {"vision": 0, "rangefinder": 0, "yaw": 0}

    # --- updates ---

    def _gate(self, y: np.ndarray, S: np.ndarray, channel: str) -> bool:
        d2 = float(y @ np.linalg.solve(S, y))
        if channel == "vision":
            self.last_mahalanobis2 = d2
        if d2 <= gate_threshold(self.config.gate_probability, len(y)):
            self._rejected_in_row[channel] = 0
            return True
        self._rejected_in_row[channel] += 1
        return False

    def _vision_update(self, t_s: float, fix, height: float | None) -> bool:
        rows = [0, 1] if self._rangefinder_mode else [0, 1, 2]
        H = self._kf.H[rows]
        R = fix.covariance[np.ix_(rows, rows)]
        z = fix.position_ned_m[rows]
        y = z - (H @ self._kf.x).ravel()
        if not self._gate(y, H @ self._kf.P @ H.T + R, "vision"):
            if self._rejected_in_row["vision"] >= self.config.reset_after_rejections:
                self._start(t_s, fix, height)  # consistently refused: the filter is lost
                return True
            return False
        self._kf.update(z.reshape(-1, 1), R=R, H=H)
        self._yaw_update(fix)
        if self._rangefinder_mode and height is not None:
            self._height_update(height)
        else:
            self._height_source = "vision"
        return True

    def _height_update(self, height: float) -> bool:
        R = np.array([[self.config.rangefinder_sigma_m**2]])
        y = np.array([height - self._kf.x[2, 0]])
        if not self._gate(y, HEIGHT_ROW @ self._kf.P @ HEIGHT_ROW.T + R, "rangefinder"):
            if self._rejected_in_row["rangefinder"] < self.config.reset_after_rejections:
                return False
            self._kf.P[2, :] = self._kf.P[:, 2] = 0.0  # the range holds; forget vision's height
            self._kf.P[2, 2] = UNKNOWN_VARIANCE
            self._rejected_in_row["rangefinder"] = 0
        self._kf.update(np.array([[height]]), R=R, H=HEIGHT_ROW)
        self._height_source = "rangefinder"
        return True

    def _yaw_update(self, fix) -> None:
        if not math.isfinite(fix.yaw_variance):
            return
        if self._yaw is None:
            self._yaw, self._yaw_var = _wrap(fix.yaw_pad_rad), fix.yaw_variance
            return
        innovation = _wrap(fix.yaw_pad_rad - self._yaw)
        S = self._yaw_var + fix.yaw_variance
        if S <= 0:
            return
        if not self._gate(np.array([innovation]), np.array([[S]]), "yaw"):
            if self._rejected_in_row["yaw"] < self.config.reset_after_rejections:
                return  # a pose whose position fits but whose heading does not
            self._yaw, self._yaw_var = _wrap(fix.yaw_pad_rad), fix.yaw_variance
            self._rejected_in_row["yaw"] = 0
            return
        k = self._yaw_var / S
        self._yaw = _wrap(self._yaw + k * innovation)
        self._yaw_var = (1.0 - k) * self._yaw_var

    def _update_rangefinder_mode(self, height: float | None) -> None:
        c = self.config
        if height is None:
            self._rangefinder_mode = False
        elif height < c.rangefinder_takeover_m:
            self._rangefinder_mode = True
        elif height > c.rangefinder_takeover_m + c.rangefinder_hysteresis_m:
            self._rangefinder_mode = False
        if not self._rangefinder_mode:
            self._height_source = "vision"
