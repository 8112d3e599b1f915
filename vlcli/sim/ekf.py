"""The navigation estimate ArduPilot's EKF would give: the true state with a slowly wandering
position error and a small velocity error (first-order Gauss-Markov, seeded; the velocity
error smoothed once more, as an IMU-integrated velocity has no steps). The position controller
flies on it and LOCAL_POSITION_NED reports it, as on the real autopilot; the attitude is taken
as exact."""

from __future__ import annotations

import math

import numpy as np

from vlcli.sim.dynamics import State


class NavEstimate:
    POSITION_TAU_S = 10.0
    VELOCITY_TAU_S = 0.5
    VELOCITY_SMOOTH_S = 0.2

    def __init__(self, position_sigma_m: float = 0.0, velocity_sigma_mps: float = 0.0,
                 rng: np.random.Generator | None = None):
        self.sigma = (position_sigma_m, velocity_sigma_mps)
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self.e_p = np.zeros(3)
        self.e_v = np.zeros(3)
        self._e_v_raw = np.zeros(3)
        self.state = State()
        self._block, self._at = np.zeros((0, 3)), 0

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
        self.e_p = self._walk(self.e_p, self.sigma[0], self.POSITION_TAU_S, dt)
        self._e_v_raw = self._walk(self._e_v_raw, self.sigma[1], self.VELOCITY_TAU_S, dt)
        self.e_v = self.e_v + (self._e_v_raw - self.e_v) * (dt / (dt + self.VELOCITY_SMOOTH_S))
        s = self.state
        s.p_ned_m = truth.p_ned_m + self.e_p
        s.v_ned_mps = truth.v_ned_mps + self.e_v
        s.R_ned_body = truth.R_ned_body
        s.omega_body_radps = truth.omega_body_radps
        s.accel_ned_mps2 = truth.accel_ned_mps2
        s.thrust_n = truth.thrust_n
        s.on_ground = truth.on_ground
        return s
