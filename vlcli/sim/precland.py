"""ArduPilot's precision landing (AC_PrecLand, AC_PrecLand_StateMachine): LANDING_TARGET
line-of-sight measurements turned into the target's position relative to the vehicle, by the
raw estimator (PLND_EST_TYPE 0) or the Kalman filter (PLND_EST_TYPE 1, PosVelEKF), with the
lag buffer (PLND_LAG), the STATUSTEXTs, the target states and the retry state machine
(PLND_STRICT, PLND_RET_MAX, PLND_TIMEOUT). PLND_OPTIONS bit 0 (a moving target): the filter's
relative velocity plus the vehicle's is the target's own, which LAND hands the position
controller as feed-forward with the target's position (``get_target_velocity_ms``); without
it the target is taken as still and the vehicle trails a moving one. Pure: the vehicle hands
it times and states.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mav

EKF_INIT_TIME_S = 2.0  # EKF_INIT_TIME_MS
EKF_INIT_SENSOR_MIN_UPDATE_S = 0.5  # EKF_INIT_SENSOR_MIN_UPDATE_MS
LANDING_TARGET_TIMEOUT_S = 2.0  # LANDING_TARGET_TIMEOUT_MS
LANDING_TARGET_LOST_TIMEOUT_S = 180.0
LANDING_TARGET_LOST_DIST_THRESH_M = 30.0
MAX_POS_ERROR_M = 0.75  # AC_PrecLand_StateMachine
FAILSAFE_INIT_TIMEOUT_S = 7.0
RETRY_OFFSET_ALT_M = 1.5

RAW_SENSOR, KALMAN_FILTER = 0, 1
NOT_STRICT, NORMAL, VERY_STRICT = 0, 1, 2
FOUND, RECENTLY_LOST, NEVER_SEEN, OUT_OF_RANGE = ("found", "recently lost", "never seen",
                                                 "out of range")


@dataclass(frozen=True)
class PrecLandParams:
    """PLND_* with ArduPilot's defaults (PLND_ENABLED 1 and PLND_TYPE 1 as the issue's SITL)."""

    enabled: bool = True  # PLND_ENABLED
    est_type: int = KALMAN_FILTER  # PLND_EST_TYPE
    accel_noise: float = 2.5  # PLND_ACC_P_NSE
    lag_s: float = 0.02  # PLND_LAG
    xy_dist_max_m: float = 2.5  # PLND_XY_DIST_MAX
    strict: int = NORMAL  # PLND_STRICT
    retry_max: int = 4  # PLND_RET_MAX
    timeout_s: float = 4.0  # PLND_TIMEOUT
    ret_behave: int = 0  # PLND_RET_BEHAVE: 0 last vehicle position, 1 last target position
    alt_min_m: float = 0.75  # PLND_ALT_MIN
    alt_max_m: float = 8.0  # PLND_ALT_MAX
    options: int = 0  # PLND_OPTIONS: bit 0 moving target (the others are not simulated)


MOVING_TARGET = 1  # PLND_OPTION_MOVING_TARGET


class PosVelEKF:
    """One axis of AC_PrecLand's Kalman filter: [position, velocity] of the target relative
    to the vehicle, driven by the vehicle's delta velocity (PosVelEKF.cpp)."""

    def init(self, pos: float, pos_var: float, vel: float, vel_var: float) -> None:
        self.x = [pos, vel]
        self.P = [pos_var, 0.0, vel_var]

    def predict(self, dt: float, dvel: float, dvel_noise: float) -> None:
        p, v = self.x
        c0, c1, c2 = self.P
        self.x = [p + dt * v, v + dvel]
        self.P = [dt * c1 + dt * (dt * c2 + c1) + c0, dt * c2 + c1, dvel_noise ** 2 + c2]

    def nis(self, pos: float, pos_var: float) -> float:
        r = pos - self.x[0]
        return r * r / (self.P[0] + pos_var)

    def fuse(self, pos: float, pos_var: float) -> None:
        c0, c1, c2 = self.P
        s = c0 + pos_var
        r = pos - self.x[0]
        self.x = [self.x[0] + c0 * r / s, self.x[1] + c1 * r / s]
        self.P = [c0 * pos_var / s, c1 * pos_var / s, c2 - c1 * c1 / s]


@dataclass
class _Frame:
    """One entry of the inertial history (``inertial_data_frame_s``)."""

    R_ned_body: np.ndarray
    v_ned_mps: np.ndarray
    dv_ned_mps: np.ndarray
    dt_s: float
    p_ned_m: np.ndarray


class PrecLand:
    """``AC_PrecLand`` with the MAVLink backend. ``handle_los`` takes a LANDING_TARGET's unit
    line of sight in body FRD (and its distance, 0 if none); ``update`` runs every vehicle
    step; ``say(text, severity)`` sends a STATUSTEXT."""

    def __init__(self, params: PrecLandParams, say, rate_hz: float):
        self.p = params
        self.say = say
        self.history: deque[_Frame] = deque(maxlen=max(1, round(params.lag_s * rate_hz)))
        self.x, self.y = PosVelEKF(), PosVelEKF()
        self.target_acquired_flag = False
        self.estimator_initialized = False
        self.last_update_s = -math.inf
        self.estimator_init_s = -math.inf
        self.last_valid_target_s = -math.inf
        self.outliers = 0
        self.meas_rel_ned_m = np.zeros(3)  # _target_pos_rel_meas_NED
        self.est_rel_ne = np.zeros(2)
        self.est_vel_ne = np.zeros(2)
        self.out_rel_ne = np.zeros(2)  # _target_pos_rel_out_NE
        self.out_vel_ne = np.zeros(2)  # _target_vel_rel_out_NE
        self.last_target_ned_m = np.zeros(3)  # _last_target_pos_rel_origin_NED
        self.last_vehicle_ned_m = np.zeros(3)
        self.state = NEVER_SEEN
        self._los: tuple[np.ndarray, float] | None = None
        self.measurements = 0

    def handle_los(self, los_body: np.ndarray, distance_m: float) -> None:
        self._los = (np.asarray(los_body, dtype=float), float(distance_m))
        self.measurements += 1

    # --- AC_PrecLand::target_acquired / get_target_position_cm ---

    def target_acquired(self, t_s: float) -> bool:
        if t_s - self.last_update_s > LANDING_TARGET_TIMEOUT_S:
            if self.target_acquired_flag:
                self.say("PrecLand: Target Lost", mav.MAV_SEVERITY_CRITICAL)
            self.estimator_initialized = False
            self.target_acquired_flag = False
        return self.target_acquired_flag

    def target_position_ne(self, t_s: float, nav_p_ned: np.ndarray) -> np.ndarray | None:
        if not self.target_acquired(t_s):
            return None
        return self.out_rel_ne + nav_p_ned[:2]

    def target_velocity_ne(self, t_s: float, nav_v_ned: np.ndarray) -> np.ndarray:
        """``get_target_velocity_ms``: the target's own velocity (its estimated relative one
        plus the vehicle's) with PLND_OPTIONS bit 0 and the Kalman filter; else zero (a
        still target, or the raw estimator that has no velocity of its own)."""
        if not self.p.options & MOVING_TARGET or self.p.est_type == RAW_SENSOR or \
                not self.target_acquired(t_s):
            return np.zeros(2)
        return self.out_vel_ne + np.asarray(nav_v_ned[:2], dtype=float)

    # --- AC_PrecLand::update ---

    def update(self, t_s: float, R_ned_body: np.ndarray, v_ned: np.ndarray, dv_ned: np.ndarray,
               dt_s: float, p_ned: np.ndarray, gyro_radps: float,
               rangefinder_height_m: float | None) -> None:
        self.history.append(_Frame(R_ned_body.copy(), v_ned.copy(), dv_ned.copy(), dt_s,
                                   p_ned.copy()))
        if self.p.enabled:
            self._run_estimator(t_s, gyro_radps, rangefinder_height_m)
        self._check_target_status(t_s, p_ned, rangefinder_height_m)

    def _check_target_status(self, t_s: float, p_ned: np.ndarray, rf: float | None) -> None:
        if self.target_acquired(t_s):
            self.state = FOUND
            return
        self.state = RECENTLY_LOST if self.state in (FOUND, RECENTLY_LOST) else NEVER_SEEN
        if not self._sensor_in_range(rf):
            self.state = OUT_OF_RANGE
            return
        if self.state == RECENTLY_LOST:
            if t_s - self.last_valid_target_s > LANDING_TARGET_LOST_TIMEOUT_S or max(
                    math.hypot(*(p_ned[:2] - self.last_target_ned_m[:2])),
                    math.hypot(*(p_ned[:2] - self.last_vehicle_ned_m[:2]))) > \
                    LANDING_TARGET_LOST_DIST_THRESH_M:
                self.state = NEVER_SEEN

    def _sensor_in_range(self, rf: float | None) -> bool:
        """``check_if_sensor_in_range``: needs a rangefinder unless PLND_ALT_MIN/MAX are 0."""
        lo, hi = self.p.alt_min_m, self.p.alt_max_m
        if lo == 0 and hi == 0:
            return True
        if rf is None:
            return False
        return not (hi > 0 and rf > hi) and not (lo > 0 and rf < lo)

    def _run_estimator(self, t_s: float, gyro: float, rf: float | None) -> None:
        delayed = self.history[0]
        if self.p.est_type == RAW_SENSOR:
            if self.target_acquired(t_s):
                self.est_rel_ne = self.est_rel_ne - delayed.v_ned_mps[:2] * delayed.dt_s
                self.est_vel_ne = -delayed.v_ned_mps[:2]
            if self._construct_measurement(rf):
                if not self.estimator_initialized:
                    self.say("PrecLand: Target Found")
                    self.estimator_initialized = True
                self.est_rel_ne = self.meas_rel_ned_m[:2].copy()
                self.est_vel_ne = -delayed.v_ned_mps[:2]
                self.last_update_s = t_s
                self.target_acquired_flag = True
            if self.target_acquired(t_s):
                self._output_prediction(t_s)
            return
        # KALMAN_FILTER
        if self.target_acquired(t_s) or self.estimator_initialized:
            dt, dv = delayed.dt_s, delayed.dv_ned_mps
            self.x.predict(dt, -dv[0], self.p.accel_noise * dt)
            self.y.predict(dt, -dv[1], self.p.accel_noise * dt)
        if self._construct_measurement(rf):
            m = self.meas_rel_ned_m
            var = (m[2] * (0.01 + 0.01 * gyro) + 0.02) ** 2
            if not self.estimator_initialized:
                self.say("PrecLand: Target Found")
                self.x.init(m[0], var, -delayed.v_ned_mps[0], 4.0)
                self.y.init(m[1], var, -delayed.v_ned_mps[1], 4.0)
                self.last_update_s = self.estimator_init_s = t_s
                self.estimator_initialized = True
            elif max(self.x.nis(m[0], var), self.y.nis(m[1], var)) < 3.0 or self.outliers >= 3:
                self.outliers = 0
                self.x.fuse(m[0], var)
                self.y.fuse(m[1], var)
                self.last_update_s = t_s
            else:
                self.outliers += 1
        # check_ekf_init_timeout
        if not self.target_acquired(t_s) and self.estimator_initialized:
            if t_s - self.last_update_s > EKF_INIT_SENSOR_MIN_UPDATE_S:
                self.estimator_initialized = False
                self.say("PrecLand: Init Failed", mav.MAV_SEVERITY_CRITICAL)
            elif t_s - self.estimator_init_s > EKF_INIT_TIME_S:
                self.target_acquired_flag = True
                self.say("PrecLand: Init Complete")
        if self.target_acquired(t_s):
            self.est_rel_ne = np.array([self.x.x[0], self.y.x[0]])
            self.est_vel_ne = np.array([self.x.x[1], self.y.x[1]])
            self._output_prediction(t_s)

    def _construct_measurement(self, rf: float | None) -> bool:
        """``construct_pos_meas_using_rangefinder``, with the attitude PLND_LAG ago."""
        if self._los is None:
            return False
        los, distance = self._los
        self._los = None
        delayed = self.history[0]
        los_ned = delayed.R_ned_body @ los
        if not los[2] > 0:  # behind the downward approach vector
            return False
        if distance > 0:
            dist = distance
        elif rf is not None and rf > 0:
            dist = rf / los_ned[2] if los_ned[2] > 0 else 0.0
        else:
            return False
        if not dist > 0:
            return False
        self.meas_rel_ned_m = los_ned * dist
        self.last_target_ned_m[2] = delayed.p_ned_m[2]
        self.last_vehicle_ned_m = delayed.p_ned_m.copy()
        return True

    def _output_prediction(self, t_s: float) -> None:
        """``run_output_prediction``: from the delayed horizon forward to now."""
        pos, vel = self.est_rel_ne.copy(), self.est_vel_ne.copy()
        for frame in list(self.history)[1:]:
            vel -= frame.dv_ned_mps[:2]
            pos += vel * frame.dt_s
        self.out_rel_ne, self.out_vel_ne = pos, vel
        newest = self.history[-1]
        self.last_target_ned_m[:2] = pos + newest.p_ned_m[:2]
        self.last_valid_target_s = t_s


class PrecLandStateMachine:
    """``AC_PrecLand_StateMachine``: what LAND does when the target is not in sight.
    ``update`` returns ("descend", None), ("retry", position NED) or ("failsafe", None);
    ``failsafe_action`` then says "hold" or "descend"."""

    def __init__(self, precland: PrecLand):
        self.pl = precland
        self.init()

    def init(self) -> None:
        self.retry_count = 0
        self.reset()

    def reset(self) -> None:
        self.lost_action = "init"
        self.retry_state = "init"
        self.failsafe_start_s: float | None = None

    def update(self, t_s: float, nav_p_ned: np.ndarray):
        state = self.pl.state
        if state == RECENTLY_LOST:
            return self._target_lost(t_s, nav_p_ned)
        if state == NEVER_SEEN:
            return "failsafe", None
        self.reset()
        return "descend", None

    def _target_lost(self, t_s: float, nav_p_ned: np.ndarray):
        p = self.pl.p
        if self.lost_action == "init":
            self.lost_action = "land vertically" if p.strict == NOT_STRICT else "descend"
            return "descend", None
        if self.lost_action == "descend":
            if t_s - self.pl.last_valid_target_s >= p.timeout_s:
                self.lost_action = "retry"
                self.retry_state = "init"
            return "descend", None
        if self.lost_action == "retry":
            return self._retry(nav_p_ned)
        return "descend", None

    def _retry(self, nav_p_ned: np.ndarray):
        p, pl = self.pl.p, self.pl
        if p.retry_max == 0 or self.retry_count > p.retry_max:
            return "failsafe", None
        go_to = (pl.last_target_ned_m if p.ret_behave == 1 else pl.last_vehicle_ned_m).copy()
        go_to[2] -= RETRY_OFFSET_ALT_M
        if self.retry_state == "init":
            self.retry_count += 1
            self.retry_state = "in progress"
            if self.retry_count <= p.retry_max:
                pl.say("PrecLand: Retrying")
            return "retry", go_to
        if self.retry_state == "in progress":
            if np.linalg.norm(go_to - nav_p_ned) < MAX_POS_ERROR_M:
                self.retry_state = "descend"
            return "retry", go_to
        if self.retry_state == "descend":
            z_target = go_to[2] + RETRY_OFFSET_ALT_M
            if abs(nav_p_ned[2] - z_target) < MAX_POS_ERROR_M:
                self.retry_state = "complete"
                pl.say("PrecLand: Retry Completed")
            return "retry", np.array([nav_p_ned[0], nav_p_ned[1], z_target])
        return "failsafe", None

    def failsafe_action(self, t_s: float) -> str:
        if self.failsafe_start_s is None:
            self.failsafe_start_s = t_s
            self.pl.say("PrecLand: Failsafe Measures")
        strict = self.pl.p.strict
        if strict == VERY_STRICT:
            return "hold"
        if strict == NORMAL and t_s - self.failsafe_start_s < FAILSAFE_INIT_TIMEOUT_S:
            return "hold"
        return "descend"
