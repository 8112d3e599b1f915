"""The navigation estimate the autopilot's EKF would give. The position controller flies on it
and LOCAL_POSITION_NED reports it, as on the real autopilot; the attitude is taken as exact.

With GPS (the default): the true state with a slowly wandering position error and a small
velocity error (first-order Gauss-Markov, seeded; the velocity error smoothed once more, as an
IMU-integrated velocity has no steps).

Without GPS (``gps=False``, ``vl sim --no-gps``): the position comes only from external vision
(VISION_POSITION_ESTIMATE / ODOMETRY, :meth:`NavEstimate.fuse_vision`). Between fixes it is
dead-reckoned on the (slightly wrong) velocity; each fix is fused at the time it was taken
(a delayed-state correction against the estimate's own history), weighted by the variance the
message gives, or by the autopilot's default noise parameter when it gives none. The first fix
resets the estimate onto the vision frame, so the local frame *is* the vision frame (its origin
wherever the companion puts it: the pad). Without a fix for ``vision_timeout_s`` the estimate
stops being a position (LOCAL_POSITION_NED stops, position modes are refused).
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from vlcli.sim.dynamics import State

HISTORY_S = 1.0  # how old a vision fix may be and still be fused
PROCESS_VAR_M2_PER_S = 0.1 ** 2  # dead reckoning's growth of the position variance


class NavEstimate:
    POSITION_TAU_S = 10.0
    VELOCITY_TAU_S = 0.5
    VELOCITY_SMOOTH_S = 0.2

    def __init__(self, position_sigma_m: float = 0.0, velocity_sigma_mps: float = 0.0,
                 rng: np.random.Generator | None = None, *, gps: bool = True,
                 vision_timeout_s: float = 5.0, vision_default_sigma_m: float = 0.2):
        self.sigma = (position_sigma_m, velocity_sigma_mps)
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self.e_p = np.zeros(3)
        self.e_v = np.zeros(3)
        self._e_v_raw = np.zeros(3)
        self.state = State()
        self._block, self._at = np.zeros((0, 3)), 0
        self.gps = gps
        self.vision_timeout_s = vision_timeout_s
        self.vision_default_sigma_m = vision_default_sigma_m
        self.t_s = 0.0
        self.p_est = np.zeros(3)  # without GPS: the estimate in the vision frame
        self.var_m2 = np.full(3, 1e4)
        self.last_vision_s = -math.inf
        self.vision_fixes = 0
        self.vision_rejected = 0
        self.resets = 0
        self._history: deque[tuple[float, np.ndarray]] = deque()

    def has_position(self) -> bool:
        if self.gps:
            return True
        return self.vision_fixes > 0 and self.t_s - self.last_vision_s <= self.vision_timeout_s

    def _walk(self, e: np.ndarray, sigma: float, tau: float, dt: float) -> np.ndarray:
        if sigma <= 0:
            return e
        if self._at >= len(self._block):
            self._block, self._at = self.rng.standard_normal((2048, 3)), 0
        draw = self._block[self._at]
        self._at += 1
        a = math.exp(-dt / tau)
        return a * e + math.sqrt(1 - a * a) * sigma * draw

    def update(self, truth: State, dt: float) -> State:
        self.t_s += dt
        if self.gps:  # (draws in this order: a seed flies as it did before --no-gps existed)
            self.e_p = self._walk(self.e_p, self.sigma[0], self.POSITION_TAU_S, dt)
        self._e_v_raw = self._walk(self._e_v_raw, self.sigma[1], self.VELOCITY_TAU_S, dt)
        self.e_v = self.e_v + (self._e_v_raw - self.e_v) * (dt / (dt + self.VELOCITY_SMOOTH_S))
        s = self.state
        s.v_ned_mps = truth.v_ned_mps + self.e_v
        if self.gps:
            s.p_ned_m = truth.p_ned_m + self.e_p
        else:
            self.p_est = self.p_est + s.v_ned_mps * dt
            self.var_m2 = self.var_m2 + PROCESS_VAR_M2_PER_S * dt
            self._history.append((self.t_s, self.p_est.copy()))
            while self._history and self._history[0][0] < self.t_s - HISTORY_S:
                self._history.popleft()
            s.p_ned_m = self.p_est.copy()
        s.R_ned_body = truth.R_ned_body
        s.omega_body_radps = truth.omega_body_radps
        s.accel_ned_mps2 = truth.accel_ned_mps2
        s.thrust_n = truth.thrust_n
        s.on_ground = truth.on_ground
        return s

    def _estimate_at(self, t_s: float) -> np.ndarray | None:
        for t, p in reversed(self._history):
            if t <= t_s + 1e-9:
                return p
        return None

    def fuse_vision(self, t_meas_s: float, position_m, variance_m2=None) -> bool:
        """A vision fix of the position at ``t_meas_s`` (this estimate's clock), with its
        per-axis variance (``None`` or NaN entries: the default noise). Ignored with GPS (the
        sources are not switched to vision) and when older than the history kept."""
        if self.gps:
            return False
        z = np.asarray(position_m, dtype=float)
        if z.shape != (3,) or not np.all(np.isfinite(z)):
            self.vision_rejected += 1
            return False
        default = self.vision_default_sigma_m ** 2
        var = np.full(3, default) if variance_m2 is None else np.array(variance_m2, dtype=float)
        var = np.where(np.isfinite(var) & (var > 0), var, default)
        then = self._estimate_at(min(t_meas_s, self.t_s))
        if then is None:
            self.vision_rejected += 1
            return False
        innovation = z - then
        if self.vision_fixes == 0 or not self.has_position():
            correction = innovation  # a reset onto the vision frame
            self.var_m2 = var.copy()
            self.resets += 1
        else:
            gain = self.var_m2 / (self.var_m2 + var)
            correction = gain * innovation
            self.var_m2 = (1 - gain) * self.var_m2
        self.p_est = self.p_est + correction
        self._history = deque((t, p + correction) for t, p in self._history)
        self.state.p_ned_m = self.p_est.copy()
        self.last_vision_s = self.t_s
        self.vision_fixes += 1
        return True
