"""ArduPilot Copter's position controller: AC_PosControl and the jerk-limited kinematic shaping of
AP_Math/control.cpp, in SI units. Pure: numbers in, numbers out.

Each axis keeps a shaped trajectory (``pos_target``, ``vel_desired``, ``accel_desired``) that
moves toward the mode's input with the acceleration and jerk limits
(``shape_pos_vel_accel_xy`` / ``shape_vel_accel``); ``update_xy`` and ``update_z`` then correct
the vehicle onto that trajectory as ``AC_PosControl::update_xy_controller`` and
``update_z_controller`` do: position P (square-root limited) -> velocity PID with integrator
(PSC_VELXY_*) -> acceleration -> lean angles (limited by ANGLE_MAX); vertically velocity P ->
acceleration PI (PSC_ACCZ_*) -> throttle around the hover throttle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

G_MPS2 = 9.80665


@dataclass(frozen=True)
class PscParams:
    """ArduCopter's defaults (parameter names in comments; ArduPilot's cm converted to m)."""

    pos_xy_p: float = 1.0  # PSC_POSXY_P
    vel_xy_p: float = 2.0  # PSC_VELXY_P
    vel_xy_i: float = 1.0  # PSC_VELXY_I
    vel_xy_d: float = 0.5  # PSC_VELXY_D
    vel_xy_imax_mps2: float = 10.0  # PSC_VELXY_IMAX 1000 cm/s/s
    vel_xy_filt_hz: float = 5.0  # PSC_VELXY_FLTE
    vel_xy_filt_d_hz: float = 5.0  # PSC_VELXY_FLTD
    jerk_xy_mps3: float = 5.0  # PSC_JERK_XY
    pos_z_p: float = 1.0  # PSC_POSZ_P
    vel_z_p: float = 5.0  # PSC_VELZ_P
    accel_z_p: float = 0.5  # PSC_ACCZ_P, throttle per 10 m/s/s (ArduPilot: per 1000 cm/s/s)
    accel_z_i: float = 1.0  # PSC_ACCZ_I
    accel_z_imax: float = 0.8  # PSC_ACCZ_IMAX 800 (throttle x 1000)
    accel_z_filt_hz: float = 20.0  # PSC_ACCZ_FLTE
    jerk_z_mps3: float = 5.0  # PSC_JERK_Z
    speed_xy_mps: float = 10.0  # WPNAV_SPEED
    accel_xy_mps2: float = 2.5  # WPNAV_ACCEL
    speed_up_mps: float = 2.5  # WPNAV_SPEED_UP
    speed_down_mps: float = 1.5  # WPNAV_SPEED_DN
    accel_z_mps2: float = 1.0  # WPNAV_ACCEL_Z
    angle_max_deg: float = 30.0  # ANGLE_MAX


# --- AP_Math/control.cpp ---


def sqrt_controller(error: float, p: float, second_ord_lim: float, dt: float = 0.0) -> float:
    """Linear (gain ``p``) near zero, ``sqrt(2 a d)`` beyond, never past zero in one ``dt``."""
    if second_ord_lim <= 0:
        rate = error * p
    elif p == 0:
        rate = math.copysign(math.sqrt(2 * second_ord_lim * abs(error)), error)
    else:
        linear_dist = second_ord_lim / (p * p)
        if error > linear_dist:
            rate = math.sqrt(2 * second_ord_lim * (error - linear_dist / 2))
        elif error < -linear_dist:
            rate = -math.sqrt(2 * second_ord_lim * (-error - linear_dist / 2))
        else:
            rate = error * p
    if dt > 0:
        return min(max(rate, -abs(error) / dt), abs(error) / dt)
    return rate


def sqrt_controller_accel(error: float, rate_cmd: float, rate_state: float, p: float,
                          second_ord_lim: float) -> float:
    """The rate of change of ``sqrt_controller``'s output at the actual closing rate."""
    if not rate_cmd * rate_state > 0:
        return 0.0
    if second_ord_lim <= 0:
        return -p * rate_state
    if p <= 0:
        return 0.0 if rate_cmd == 0 else -(second_ord_lim / abs(rate_cmd)) * rate_state
    if abs(error) <= second_ord_lim / (p * p):
        return -p * rate_state
    return 0.0 if rate_cmd == 0 else -(second_ord_lim / abs(rate_cmd)) * rate_state


def _limit_length(v: np.ndarray, limit: float) -> np.ndarray:
    n = math.hypot(v[0], v[1])
    if n > limit > 0:
        return v * (limit / n)
    return v


def limit_accel_corner_xy(vel: np.ndarray, accel: np.ndarray, accel_max: float) -> np.ndarray:
    """Limit the acceleration, braking along the velocity first (``limit_accel_corner_xy``)."""
    if accel_max <= 0:
        return accel
    speed = math.hypot(vel[0], vel[1])
    if speed == 0:
        return _limit_length(accel, accel_max)
    accel = _limit_length(accel, 2 * accel_max)
    unit = vel / speed
    along = float(accel @ unit)
    cross = accel - unit * along
    if along > 0:
        cross_mag = min(math.hypot(*cross), accel_max)
        along_max = math.sqrt(max(0.0, accel_max ** 2 - cross_mag ** 2))
        return _limit_length(cross, accel_max) + unit * min(along, along_max)
    along = max(along, -accel_max)
    cross = _limit_length(cross, math.sqrt(max(0.0, accel_max ** 2 - along ** 2)))
    return cross + unit * along


def shape_accel_xy(accel_desired: np.ndarray, accel: np.ndarray, jerk_max: float,
                   dt: float) -> np.ndarray:
    return accel + _limit_length(accel_desired - accel, jerk_max * dt)


def shape_accel(accel_desired: float, accel: float, jerk_max: float, dt: float) -> float:
    return accel + min(max(accel_desired - accel, -jerk_max * dt), jerk_max * dt)


def shape_pos_vel_accel_xy(pos_desired, vel_desired, accel_desired, pos, vel, accel,
                           vel_max: float, accel_max: float, jerk_max: float, dt: float,
                           limit_total: bool = False) -> np.ndarray:
    """The next acceleration of a trajectory at ``pos``/``vel``/``accel`` toward
    ``pos_desired`` moving at ``vel_desired``."""
    k_v = jerk_max / accel_max
    pos_error = np.asarray(pos_desired, dtype=float) - pos
    length = math.hypot(pos_error[0], pos_error[1])
    vel_corr = np.zeros(2)
    if length > 0:
        closing = float((vel - vel_desired) @ pos_error) / length
        cmd = sqrt_controller(length, k_v, accel_max, dt)
        cmd += sqrt_controller_accel(length, cmd, closing, k_v, accel_max) / k_v
        if vel_max > 0:
            cmd = min(max(cmd, -vel_max), vel_max)
        vel_corr = pos_error * (cmd / length)
    vel_target = vel_desired + vel_corr
    if limit_total and vel_max > 0:
        vel_target = _limit_length(vel_target, vel_max)
    accel_target = limit_accel_corner_xy(vel, (vel_target - vel) * k_v, accel_max)
    accel_target = accel_target + accel_desired
    if limit_total:
        accel_target = _limit_length(accel_target, accel_max)
    return shape_accel_xy(accel_target, accel, jerk_max, dt)


def shape_vel_accel_xy(vel_desired, accel_desired, vel, accel, accel_max: float,
                       jerk_max: float, dt: float, limit_total: bool = False) -> np.ndarray:
    k_a = jerk_max / accel_max
    err = np.asarray(vel_desired, dtype=float) - vel
    n = math.hypot(err[0], err[1])
    accel_target = err * (sqrt_controller(n, k_a, jerk_max, dt) / n) if n > 0 else np.zeros(2)
    accel_target = limit_accel_corner_xy(vel, accel_target, accel_max) + accel_desired
    if limit_total:
        accel_target = _limit_length(accel_target, accel_max)
    return shape_accel_xy(accel_target, accel, jerk_max, dt)


def shape_vel_accel(vel_desired: float, accel_desired: float, vel: float, accel: float,
                    accel_min: float, accel_max: float, jerk_max: float, dt: float,
                    limit_total: bool = False) -> float:
    err = vel_desired - vel
    k_a = jerk_max / accel_max if err > 0 else jerk_max / -accel_min
    target = min(max(sqrt_controller(err, k_a, jerk_max, dt), accel_min), accel_max)
    target += accel_desired
    if limit_total:
        target = min(max(target, accel_min), accel_max)
    return shape_accel(target, accel, jerk_max, dt)


def shape_pos_vel_accel(pos_desired: float, vel_desired: float, accel_desired: float,
                        pos: float, vel: float, accel: float, vel_min: float, vel_max: float,
                        accel_min: float, accel_max: float, jerk_max: float, dt: float,
                        limit_total: bool = False) -> float:
    pos_error = pos_desired - pos
    accel_lim = -accel_min if pos_error > 0 else accel_max
    k_v = jerk_max / accel_lim
    cmd = sqrt_controller(pos_error, k_v, accel_lim, dt)
    cmd += sqrt_controller_accel(pos_error, cmd, vel - vel_desired, k_v, accel_lim) / k_v
    if vel_min < 0:
        cmd = max(cmd, vel_min)
    if vel_max > 0:
        cmd = min(cmd, vel_max)
    vel_target = vel_desired + cmd
    target = min(max((vel_target - vel) * k_v, accel_min), accel_max) + accel_desired
    if limit_total:
        target = min(max(target, accel_min), accel_max)
    return shape_accel(target, accel, jerk_max, dt)


# --- AC_PosControl ---


def _lowpass_alpha(cutoff_hz: float, dt: float) -> float:
    if cutoff_hz <= 0:
        return 1.0
    rc = 1.0 / (2 * math.pi * cutoff_hz)
    return dt / (dt + rc)


class PosControl:
    """``AC_PosControl`` for one vehicle: NED horizontally, up (``_u``) vertically."""

    def __init__(self, params: PscParams = PscParams(), hover_throttle: float = 0.5):
        self.p = params
        self.hover_throttle = hover_throttle
        self.pos_target = np.zeros(2)
        self.vel_desired = np.zeros(2)
        self.accel_desired = np.zeros(2)
        self.accel_target = np.zeros(2)
        self._i_xy = (0.0, 0.0)
        self._err_xy = (0.0, 0.0)
        self._d_xy = (0.0, 0.0)
        self._last_err_xy = None
        self._limit_xy = (0.0, 0.0)
        self.pos_target_u = 0.0
        self.vel_desired_u = 0.0
        self.accel_desired_u = 0.0
        self._i_z = 0.0
        self._err_z = 0.0
        self.throttle_lower = False  # AP_Motors limit.throttle_lower
        self.throttle_upper = False
        self.active_xy = False
        self.active_z = False
        self._horizontal_error = 0.0

    @property
    def horizontal_error_m(self) -> float:
        """``get_horizontal_error``: how far the vehicle is from the shaped target."""
        return self._horizontal_error

    # --- initialisation (init_xy_controller, init_z_controller) ---

    def init_xy(self, p_ned: np.ndarray, v_ned: np.ndarray, a_ned: np.ndarray,
                lean_accel_ned: np.ndarray) -> None:
        self.pos_target = np.array(p_ned[:2], dtype=float)
        self.vel_desired = np.array(v_ned[:2], dtype=float)
        self.accel_desired = _limit_length(np.array(a_ned[:2], dtype=float),
                                           self.p.accel_xy_mps2)
        self._i_xy = tuple((np.array(lean_accel_ned[:2], dtype=float)
                            - self.accel_desired).tolist())
        self._err_xy = (0.0, 0.0)
        self._d_xy = (0.0, 0.0)
        self._last_err_xy = None
        self._limit_xy = (0.0, 0.0)
        self.active_xy = True

    def init_z(self, p_ned: np.ndarray, v_ned: np.ndarray, a_ned: np.ndarray,
               throttle: float) -> None:
        lim = self.p.accel_z_mps2
        self.pos_target_u = -float(p_ned[2])
        self.vel_desired_u = -float(v_ned[2])
        self.accel_desired_u = min(max(-float(a_ned[2]), -lim), lim)
        self._i_z = throttle - self.hover_throttle
        self._err_z = 0.0
        self.active_z = True

    # --- inputs (input_pos_vel_accel_xy, input_vel_accel_xy, input_vel_accel_z, ...) ---

    def _advance_xy(self, dt: float) -> None:
        """``update_pos_vel_accel_xy``: the trajectory moves on, except into a limit."""
        delta = self.vel_desired * dt + self.accel_desired * 0.5 * dt * dt
        self.pos_target = self.pos_target + delta
        dv = self.accel_desired * dt
        ln, le = self._limit_xy
        if (ln or le) and dv[0] * ln + dv[1] * le > 0 and \
                self.vel_desired[0] * ln + self.vel_desired[1] * le >= 0:
            dv = np.zeros(2)
        self.vel_desired = self.vel_desired + dv

    def input_pos_xy(self, pos_ned, dt: float, vel_ned=(0.0, 0.0)) -> None:
        self._advance_xy(dt)
        self.accel_desired = shape_pos_vel_accel_xy(
            np.asarray(pos_ned[:2], dtype=float), np.asarray(vel_ned, dtype=float), np.zeros(2),
            self.pos_target, self.vel_desired, self.accel_desired, self.p.speed_xy_mps,
            self.p.accel_xy_mps2, self.p.jerk_xy_mps3, dt)

    def input_vel_xy(self, vel_ned, dt: float) -> None:
        self._advance_xy(dt)
        vel = _limit_length(np.asarray(vel_ned[:2], dtype=float), self.p.speed_xy_mps)
        self.accel_desired = shape_vel_accel_xy(vel, np.zeros(2), self.vel_desired,
                                                self.accel_desired, self.p.accel_xy_mps2,
                                                self.p.jerk_xy_mps3, dt)

    def _advance_z(self, dt: float, ignore_descent_limit: bool) -> None:
        delta = self.vel_desired_u * dt + self.accel_desired_u * 0.5 * dt * dt
        limited_down = self.throttle_lower and not ignore_descent_limit
        if not ((delta < 0 and limited_down) or (delta > 0 and self.throttle_upper)):
            self.pos_target_u += delta
        dv = self.accel_desired_u * dt
        if (dv < 0 and limited_down and self.vel_desired_u <= 0) or (
                dv > 0 and self.throttle_upper and self.vel_desired_u >= 0):
            dv = 0.0
        self.vel_desired_u += dv

    def _accel_z_limits(self) -> tuple[float, float]:
        a = self.p.accel_z_mps2
        # POSCONTROL_OVERSPEED_GAIN_Z: brake harder when faster than the limits
        if self.vel_desired_u < -self.p.speed_down_mps:
            a *= 2.0 * self.vel_desired_u / -self.p.speed_down_mps
        if self.vel_desired_u > self.p.speed_up_mps:
            a *= 2.0 * self.vel_desired_u / self.p.speed_up_mps
        return -min(max(a, 0.0), 7.5), a

    def input_vel_z(self, climb_mps: float, dt: float,
                    ignore_descent_limit: bool = False) -> None:
        """``input_vel_accel_z`` (``land_at_climb_rate_cm``, GUIDED velocity)."""
        self._advance_z(dt, ignore_descent_limit)
        lo, hi = self._accel_z_limits()
        climb_mps = min(max(climb_mps, -self.p.speed_down_mps), self.p.speed_up_mps)
        self.accel_desired_u = shape_vel_accel(climb_mps, 0.0, self.vel_desired_u,
                                               self.accel_desired_u, lo, hi,
                                               self.p.jerk_z_mps3, dt)

    def input_pos_z(self, up_m: float, dt: float) -> None:
        """``input_pos_vel_accel_z`` toward a height, within WPNAV_SPEED_UP/DN."""
        self._advance_z(dt, False)
        lo, hi = self._accel_z_limits()
        self.accel_desired_u = shape_pos_vel_accel(
            up_m, 0.0, 0.0, self.pos_target_u, self.vel_desired_u, self.accel_desired_u,
            -self.p.speed_down_mps, self.p.speed_up_mps, lo, hi, self.p.jerk_z_mps3, dt)

    # --- the controllers ---

    def update_xy(self, p_ned: np.ndarray, v_ned: np.ndarray, dt: float) -> np.ndarray:
        """``update_xy_controller``: the NE acceleration target (m/s/s), lean-limited."""
        p = self.p
        en = float(self.pos_target[0] - p_ned[0])
        ee = float(self.pos_target[1] - p_ned[1])
        n = math.hypot(en, ee)
        self._horizontal_error = n
        vn, ve = float(self.vel_desired[0]), float(self.vel_desired[1])
        if n > 0:  # AC_P_2D with its square-root limit (set_correction_speed_accel_xy)
            k = min(sqrt_controller(n, p.pos_xy_p, p.accel_xy_mps2, dt), p.speed_xy_mps) / n
            vn += en * k
            ve += ee * k
        # AC_PID_2D: filtered error, filtered derivative, integrator held against a limit
        a_e = _lowpass_alpha(p.vel_xy_filt_hz, dt)
        fn, fe = self._err_xy
        fn += (vn - float(v_ned[0]) - fn) * a_e
        fe += (ve - float(v_ned[1]) - fe) * a_e
        dn, de = self._d_xy
        if self._last_err_xy is not None:
            a_d = _lowpass_alpha(p.vel_xy_filt_d_hz, dt)
            dn += ((fn - self._last_err_xy[0]) / dt - dn) * a_d
            de += ((fe - self._last_err_xy[1]) / dt - de) * a_d
        self._err_xy = (fn, fe)
        self._last_err_xy = (fn, fe)
        self._d_xy = (dn, de)
        in_, ie = self._i_xy
        din, die = fn * p.vel_xy_i * dt, fe * p.vel_xy_i * dt
        ln, le = self._limit_xy
        if not ((ln or le) and din * ln + die * le > 0):
            in_, ie = in_ + din, ie + die
            m = math.hypot(in_, ie)
            if m > p.vel_xy_imax_mps2:
                in_, ie = in_ * p.vel_xy_imax_mps2 / m, ie * p.vel_xy_imax_mps2 / m
        self._i_xy = (in_, ie)
        an = p.vel_xy_p * fn + in_ + p.vel_xy_d * dn + float(self.accel_desired[0])
        ae = p.vel_xy_p * fe + ie + p.vel_xy_d * de + float(self.accel_desired[1])
        accel_max = G_MPS2 * math.tan(math.radians(p.angle_max_deg))
        m = math.hypot(an, ae)
        if m > accel_max:
            an, ae = an * accel_max / m, ae * accel_max / m
            self._limit_xy = (an, ae)
        else:
            self._limit_xy = (0.0, 0.0)
        self.accel_target = np.array([an, ae])
        return self.accel_target

    def update_z(self, p_ned: np.ndarray, v_ned: np.ndarray, accel_up_mps2: float,
                 dt: float) -> float:
        """``update_z_controller``: the throttle (0-1, before the angle boost)."""
        p = self.p
        up, vu = -float(p_ned[2]), -float(v_ned[2])
        lo, hi = -p.speed_down_mps, p.speed_up_mps
        corr = sqrt_controller(self.pos_target_u - up, p.pos_z_p, p.accel_z_mps2, dt)
        vel_target = self.vel_desired_u + min(max(corr, lo), hi)
        accel_target = p.vel_z_p * (vel_target - vu) + self.accel_desired_u
        # the acceleration PID, in throttle (ArduPilot's gains are per cm/s/s x 1000)
        err = accel_target - accel_up_mps2
        self._err_z += (err - self._err_z) * _lowpass_alpha(p.accel_z_filt_hz, dt)
        scale = 0.1  # 100 cm/s/s per m/s/s, / 1000
        delta_i = self._err_z * p.accel_z_i * scale * dt
        if not ((delta_i < 0 and self.throttle_lower) or (delta_i > 0 and self.throttle_upper)):
            self._i_z = min(max(self._i_z + delta_i, -p.accel_z_imax), p.accel_z_imax)
        throttle = self.hover_throttle + p.accel_z_p * scale * self._err_z + self._i_z
        self.throttle_lower = throttle <= 0.0
        self.throttle_upper = throttle >= 1.0
        return min(max(throttle, 0.0), 1.0)
