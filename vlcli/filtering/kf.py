"""The ``kf`` filter: the pad's position and velocity relative to the vehicle (filterpy).

State: the pad centre minus the vehicle centre, north/east/down (m), and a velocity (m/s),
with a constant-velocity model driven by white acceleration. Without the vehicle's own velocity
the velocity is the position's rate (the pad is taken as still, the acceleration the vehicle's:
``accel_sigma_mps2``). With it (``Measurement.vehicle_velocity_ned_mps``, LOCAL_POSITION_NED)
the velocity is the pad's own over ground, the vehicle's velocity the model's known input
(the position's rate is the pad's velocity less the vehicle's) and the acceleration the pad's
(``pad_accel_sigma_mps2``): a truck's speed, a deck's heave rate. The first measurement with a
velocity turns a filter from the first form into the second; a later one without holds the
vehicle's last. Beside it a scalar filter keeps the pad's heading, wrapped to (-pi, pi].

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
INPUT_ROWS = np.vstack([np.eye(3), np.zeros((3, 3))])  # the vehicle's velocity moves the position


@lru_cache(maxsize=64)
def gate_threshold(probability: float, dof: int) -> float:
    """The chi-square quantile a squared Mahalanobis distance must not exceed."""
    return float(chi2.ppf(probability, dof))


def _wrap(a: float) -> float:
    return math.remainder(a, 2.0 * math.pi)


def vehicle_velocity(m: Measurement) -> np.ndarray | None:
    """The measurement's vehicle velocity as a (3,) array; None when absent or not finite."""
    v = getattr(m, "vehicle_velocity_ned_mps", None)
    if v is None:
        return None
    v = np.asarray(v, dtype=float).reshape(3)
    return v if bool(np.all(np.isfinite(v))) else None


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
        self._ground = False  # the velocity state is the pad's over ground (else the rate)
        self._v_vehicle: np.ndarray | None = None  # the vehicle's, at the posterior's time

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
        v_vehicle = vehicle_velocity(m)
        self._update_rangefinder_mode(height)
        stale = self._t_vision is None or m.t_s - self._t_vision > self.config.stale_limit_s
        accepted = False
        if fix is not None:
            if stale:
                self._start(m.t_s, fix, height, v_vehicle)
                accepted = True
            else:
                self._propagate_to(m.t_s, v_vehicle)
                accepted = self._vision_update(m.t_s, fix, height)
            if accepted:
                self._t_vision = m.t_s
                self._marker_ids = tuple(m.pose.marker_ids)
        if self._rangefinder_mode and height is not None and not stale and not accepted:
            # a range on its own (no pose, or a refused one) still holds the height
            self._propagate_to(m.t_s, v_vehicle)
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
        valid = stale <= self.config.stale_limit_s
        if not self._ground:
            return TargetState(self._t_now, x[:3].copy(), x[3:].copy(), 0.5 * (P + P.T),
                               self._yaw, stale, valid, self._height_source, self._marker_ids)
        # the vehicle holds its last velocity: the position's rate is the pad's less it
        x[:3] -= self._v_vehicle * dt
        P = 0.5 * (P + P.T)
        covariance = P.copy()
        covariance[3:, 3:] += np.eye(3) * self.config.vehicle_velocity_sigma_mps**2
        return TargetState(self._t_now, x[:3].copy(), x[3:] - self._v_vehicle, covariance,
                           self._yaw, stale, valid, self._height_source, self._marker_ids,
                           x[3:].copy(), np.sqrt(np.clip(np.diag(P)[3:], 0.0, None)))

    @property
    def yaw_sigma_rad(self) -> float | None:
        if self._yaw is None:
            return None
        dt = max(0.0, self._t_now - self._t_post)
        return math.sqrt(self._yaw_var + self.config.yaw_drift_sigma_rad**2 * dt)

    # --- the model ---

    def _model(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        c = self.config
        F = np.eye(6)
        F[:3, 3:] = np.eye(3) * dt
        accel = c.pad_accel_sigma_mps2 if self._ground else c.accel_sigma_mps2
        Q = Q_continuous_white_noise(dim=2, dt=dt, spectral_density=accel**2,
                                     block_size=3, order_by_dim=False)
        if self._ground:  # the autopilot's velocity error, carried into the position
            Q[:3, :3] += np.eye(3) * (c.vehicle_velocity_sigma_mps * dt)**2
        return F, Q

    def _propagate_to(self, t_s: float, v_vehicle: np.ndarray | None = None) -> None:
        if v_vehicle is not None and not self._ground:
            self._to_ground(v_vehicle)
        dt = t_s - self._t_post
        if dt <= 0:
            return
        F, Q = self._model(dt)
        if self._ground:
            v_new = self._v_vehicle if v_vehicle is None else v_vehicle
            u = 0.5 * (self._v_vehicle + v_new)  # the vehicle's mean velocity over the step
            self._kf.predict(u=u.reshape(3, 1), B=-dt * INPUT_ROWS, F=F, Q=Q)
            self._v_vehicle = v_new
        else:
            self._kf.predict(F=F, Q=Q)
        self._yaw_var += self.config.yaw_drift_sigma_rad**2 * dt
        self._t_post = t_s

    def _to_ground(self, v_vehicle: np.ndarray) -> None:
        """From the position's rate to the pad's velocity over ground: add the vehicle's."""
        self._kf.x[3:, 0] += v_vehicle
        self._kf.P[3:, 3:] += np.eye(3) * self.config.vehicle_velocity_sigma_mps**2
        self._ground, self._v_vehicle = True, v_vehicle

    def _start(self, t_s: float, fix, height: float | None,
               v_vehicle: np.ndarray | None = None) -> None:
        c = self.config
        x = np.zeros(6)
        x[:3] = fix.position_ned_m
        P = np.zeros((6, 6))
        P[:3, :3] = fix.covariance
        self._ground = v_vehicle is not None or self._ground
        if v_vehicle is not None:
            self._v_vehicle = v_vehicle
        # the pad's velocity over ground from nothing (it may be a truck driving), else the
        # position's rate (0: the vehicle holds still over a still pad)
        sigma = c.init_pad_velocity_sigma_mps if self._ground else c.init_velocity_sigma_mps
        P[3:, 3:] = np.eye(3) * sigma**2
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
