"""A quadrotor as a rigid body (seed 002, eq. 19-24) under an autopilot's inner loops.

Pure: numbers in, numbers out, no clock and no I/O. Frames: local NED (the autopilot's
LOCAL_POSITION_NED, origin at the vehicle's centre of mass resting on the ground at start, so
the ground is the plane down = 0 for the centre of mass) and body FRD.

    p' = v                                          (19)
    v' = g n3 - (f/m) R n3 + F_drag/m               (20), drag on the air-relative velocity
    J w' = -w x (J w) + tau                         (21), gyroscopic moment G_a neglected

The inner loops stand in for ArduPilot's position/velocity -> attitude -> rate cascade: a
position or velocity target becomes an acceleration, the acceleration a thrust direction
(body z) and magnitude, the attitude error a body rate, the rate error a torque.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from vlcli.geometry import rot_z

G_MPS2 = 9.80665
E3 = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class Airframe:
    """Seed 002's F450 class vehicle: 1.6 kg, 45 cm."""

    mass_kg: float = 1.6
    inertia_kgm2: tuple[float, float, float] = (0.0123, 0.0123, 0.0224)
    thrust_to_weight: float = 2.2
    drag_kgps: float = 0.35  # linear drag on the air-relative velocity, N per m/s
    motor_tau_s: float = 0.04  # thrust lag
    max_torque_nm: tuple[float, float, float] = (1.5, 1.5, 0.3)


@dataclass(frozen=True)
class Limits:
    """ArduPilot-like defaults (WPNAV_SPEED, PILOT_SPEED_UP/DN, ANGLE_MAX)."""

    max_speed_xy_mps: float = 5.0
    max_climb_mps: float = 2.5
    max_descent_mps: float = 1.5
    max_tilt_deg: float = 30.0
    max_accel_xy_mps2: float = 4.0
    max_yaw_rate_dps: float = 90.0
    position_accel_mps2: float = 2.5  # the position loop's square-root controller


@dataclass(frozen=True)
class Gains:
    position: float = 1.0  # 1/s
    velocity_xy: float = 2.0
    velocity_xy_i: float = 0.8
    velocity_z: float = 4.0
    velocity_z_i: float = 2.0
    attitude: float = 8.0  # 1/s
    yaw: float = 2.5
    rate: float = 25.0  # 1/s


@dataclass
class State:
    p_ned_m: np.ndarray = field(default_factory=lambda: np.zeros(3))
    v_ned_mps: np.ndarray = field(default_factory=lambda: np.zeros(3))
    R_ned_body: np.ndarray = field(default_factory=lambda: np.eye(3))
    omega_body_radps: np.ndarray = field(default_factory=lambda: np.zeros(3))
    thrust_n: float = 0.0
    accel_ned_mps2: np.ndarray = field(default_factory=lambda: np.zeros(3))
    on_ground: bool = True

    @property
    def yaw_rad(self) -> float:
        return math.atan2(self.R_ned_body[1, 0], self.R_ned_body[0, 0])

    @property
    def height_m(self) -> float:
        return -float(self.p_ned_m[2])


@dataclass(frozen=True)
class Setpoint:
    """What the autopilot's inner loops track. ``kind``:

    - ``"idle"``: motors stopped (disarmed);
    - ``"position"``: ``position_ned_m`` (+ ``velocity_ned_mps`` feed-forward); a NaN down
      component flies ``velocity_ned_mps[2]`` instead (LAND);
    - ``"velocity"``: ``velocity_ned_mps``; a NaN down component holds ``position_ned_m[2]``;
    - ``"attitude"``: level, hover throttle (STABILIZE with centred sticks).
    Yaw: ``yaw_rad`` held, or ``yaw_rate_radps`` if given.
    """

    kind: str = "idle"
    position_ned_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    velocity_ned_mps: tuple[float, float, float] = (0.0, 0.0, 0.0)
    yaw_rad: float = 0.0
    yaw_rate_radps: float | None = None
    max_descent_mps: float | None = None  # LAND's own descent limit


def hat(w: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``np.cross`` for two 3-vectors, without its general-case overhead (the hot path)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


def norm(v: np.ndarray) -> float:
    return math.sqrt(float(v @ v))


def exp_so3(w: np.ndarray) -> np.ndarray:
    """Rodrigues: the rotation by the rotation vector ``w``."""
    theta = math.sqrt(float(w @ w))
    K = hat(w)
    if theta < 1e-9:
        return np.eye(3) + K
    return np.eye(3) + (math.sin(theta) / theta) * K \
        + ((1 - math.cos(theta)) / theta ** 2) * (K @ K)


def sqrt_controller(error: np.ndarray, p: float, accel: float) -> np.ndarray:
    """ArduPilot's square-root controller, per axis: linear (gain ``p``) near the target,
    ``sqrt(2 a d)`` far from it, so the vehicle brakes at ``accel`` instead of creeping in."""
    linear = accel / (p * p)

    def one(e: float) -> float:
        if abs(e) <= linear:
            return p * e
        return math.copysign(math.sqrt(2 * accel * (abs(e) - linear / 2)), e)

    return np.array([one(float(e)) for e in error])


def _limit_norm(v: np.ndarray, limit: float) -> np.ndarray:
    n = math.hypot(v[0], v[1])
    if n > limit > 0:
        v = v.copy()
        v[:2] *= limit / n
    return v


class InnerLoops:
    """Position/velocity -> acceleration -> attitude -> rate -> torque, with integrators."""

    def __init__(self, airframe: Airframe, limits: Limits = Limits(), gains: Gains = Gains()):
        self.airframe = airframe
        self.limits = limits
        self.gains = gains
        self.J = np.diag(airframe.inertia_kgm2)
        self.i_vel = np.zeros(3)

    def reset(self) -> None:
        self.i_vel[:] = 0.0

    def velocity_target(self, s: State, sp: Setpoint) -> np.ndarray:
        lim, g = self.limits, self.gains
        if sp.kind == "position":
            v = sqrt_controller(np.asarray(sp.position_ned_m) - s.p_ned_m, g.position,
                                lim.position_accel_mps2)
            v = v + np.asarray(sp.velocity_ned_mps)
            if math.isnan(v[2]):  # horizontal position, vertical velocity (LAND)
                v[2] = sp.velocity_ned_mps[2]
        else:
            v = np.array(sp.velocity_ned_mps, dtype=float)
            if math.isnan(v[2]):
                v[2] = g.position * (sp.position_ned_m[2] - s.p_ned_m[2])
        v = _limit_norm(v, lim.max_speed_xy_mps)
        descent = lim.max_descent_mps if sp.max_descent_mps is None else sp.max_descent_mps
        v[2] = min(max(v[2], -lim.max_climb_mps), descent)
        return v

    def control(self, s: State, sp: Setpoint, dt: float) -> tuple[float, np.ndarray]:
        """(thrust N, torque N m) for the setpoint."""
        af, lim, g = self.airframe, self.limits, self.gains
        m = af.mass_kg
        max_thrust = af.thrust_to_weight * m * G_MPS2
        if sp.kind == "idle":
            self.reset()
            return 0.0, np.zeros(3)
        if sp.kind == "attitude":
            a_des = np.zeros(3)
            f_dir = E3 * G_MPS2
        else:
            v_des = self.velocity_target(s, sp)
            err = v_des - s.v_ned_mps
            self.i_vel += err * dt
            if s.on_ground:  # no horizontal wind-up while sitting on the ground
                self.i_vel[:2] = 0.0
            ki = np.array([g.velocity_xy_i, g.velocity_xy_i, g.velocity_z_i])
            self.i_vel = np.clip(self.i_vel, -4.0 / ki, 4.0 / ki)
            kp = np.array([g.velocity_xy, g.velocity_xy, g.velocity_z])
            a_des = kp * err + ki * self.i_vel
            a_des[2] = min(max(a_des[2], -(af.thrust_to_weight - 1) * G_MPS2), 0.8 * G_MPS2)
            # tilt = atan(|a_xy| / (g - a_z)) stays within ANGLE_MAX
            a_max = min(lim.max_accel_xy_mps2,
                        (G_MPS2 - a_des[2]) * math.tan(math.radians(lim.max_tilt_deg)))
            if math.hypot(a_des[0], a_des[1]) > a_max:
                self.i_vel[:2] -= err[:2] * dt  # anti-windup: no integrating while saturated
                a_des = _limit_norm(a_des, a_max)
            # eq. 20 solved for the thrust: (f/m) b3 = g n3 - a (drag is left to the I term)
            f_dir = G_MPS2 * E3 - a_des
        b3 = f_dir / norm(f_dir)
        yaw = s.yaw_rad if sp.yaw_rate_radps is not None else sp.yaw_rad
        R_des = _attitude_from_b3_yaw(b3, yaw)
        thrust = m * float(f_dir @ (s.R_ned_body @ E3))
        thrust = min(max(thrust, 0.0), max_thrust)
        # attitude error (geometric, in body axes) -> rate -> torque
        E = R_des.T @ s.R_ned_body
        e_R = 0.5 * np.array([E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1]])
        k_att = np.array([g.attitude, g.attitude, g.yaw])
        w_des = -k_att * e_R
        if sp.yaw_rate_radps is not None:
            w_des[2] = sp.yaw_rate_radps
        max_rate = math.radians(lim.max_yaw_rate_dps)
        w_des[2] = min(max(w_des[2], -max_rate), max_rate)
        w = s.omega_body_radps
        tau = self.J @ (g.rate * (w_des - w)) + cross(w, self.J @ w)
        tau = np.clip(tau, -np.asarray(af.max_torque_nm), np.asarray(af.max_torque_nm))
        return thrust, tau


def _attitude_from_b3_yaw(b3: np.ndarray, yaw: float) -> np.ndarray:
    """R_ned_body with body z along ``b3`` and heading ``yaw``."""
    x_c = np.array([math.cos(yaw), math.sin(yaw), 0.0])
    b2 = cross(b3, x_c)
    b2 /= norm(b2)
    b1 = cross(b2, b3)
    return np.array([b1, b2, b3]).T


class Wind:
    """Steady wind plus gusts: a first-order Gauss-Markov process per axis (seeded)."""

    def __init__(self, speed_mps: float = 0.0, from_deg: float = 0.0, gust_mps: float = 0.0,
                 gust_tau_s: float = 2.0, rng: np.random.Generator | None = None):
        toward = math.radians(from_deg) + math.pi
        self.mean_ned_mps = np.array([speed_mps * math.cos(toward),
                                      speed_mps * math.sin(toward), 0.0])
        self.gust_sigma = np.array([gust_mps, gust_mps, 0.3 * gust_mps])
        self.gust_tau_s = gust_tau_s
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self.gust_ned_mps = np.zeros(3)

    def step(self, dt: float) -> np.ndarray:
        if self.gust_sigma.any():
            a = math.exp(-dt / self.gust_tau_s)
            self.gust_ned_mps = a * self.gust_ned_mps + math.sqrt(1 - a * a) * self.gust_sigma \
                * self.rng.standard_normal(3)
        return self.mean_ned_mps + self.gust_ned_mps


class RigidBody:
    """Integrates eq. 19-21 with ground contact at down = 0 (semi-implicit Euler)."""

    def __init__(self, airframe: Airframe = Airframe(), state: State | None = None):
        self.airframe = airframe
        self.J = np.diag(airframe.inertia_kgm2)
        self.J_inv = np.linalg.inv(self.J)
        self.state = state if state is not None else State()
        self.touchdowns: list[dict] = []  # {"p_ned_m", "speed_mps"} at each first contact
        self._steps = 0

    def step(self, dt: float, thrust_cmd_n: float, torque_nm: np.ndarray,
             wind_ned_mps: np.ndarray) -> None:
        af, s = self.airframe, self.state
        s.thrust_n += (thrust_cmd_n - s.thrust_n) * min(1.0, dt / af.motor_tau_s)
        b3 = s.R_ned_body @ E3
        drag = -af.drag_kgps * (s.v_ned_mps - wind_ned_mps)
        a = G_MPS2 * E3 - (s.thrust_n / af.mass_kg) * b3 + drag / af.mass_kg
        w = s.omega_body_radps
        w_dot = self.J_inv @ (torque_nm - cross(w, self.J @ w))
        if s.on_ground and a[2] >= 0.0:  # pressed onto the ground: the ground pushes back
            self._rest(dt)
            s.accel_ned_mps2 = np.zeros(3)
            return
        s.on_ground = False
        s.accel_ned_mps2 = a
        s.v_ned_mps = s.v_ned_mps + a * dt
        s.p_ned_m = s.p_ned_m + s.v_ned_mps * dt
        s.omega_body_radps = w + w_dot * dt
        s.R_ned_body = s.R_ned_body @ exp_so3(s.omega_body_radps * dt)
        self._steps += 1
        if self._steps % 200 == 0:
            s.R_ned_body = reorthonormalize(s.R_ned_body)
        if s.p_ned_m[2] >= 0.0:
            self.touchdowns.append({"p_ned_m": s.p_ned_m.copy(),
                                    "speed_mps": norm(s.v_ned_mps)})
            s.on_ground = True
            self._rest(dt)

    def _rest(self, dt: float) -> None:
        """On the ground: no sinking, friction stops sliding, the legs level the body."""
        s = self.state
        s.p_ned_m = np.array([s.p_ned_m[0], s.p_ned_m[1], 0.0])
        s.v_ned_mps = np.zeros(3)
        s.omega_body_radps = np.zeros(3)
        s.R_ned_body = rot_z(s.yaw_rad)
        s.on_ground = True


def reorthonormalize(R: np.ndarray) -> np.ndarray:
    u, _, vt = np.linalg.svd(R)
    return u @ vt
