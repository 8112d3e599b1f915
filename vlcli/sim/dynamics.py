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
from vlcli.sim.poscontrol import G_MPS2, PosControl, PscParams

E3 = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class Airframe:
    """Seed 002's F450 class vehicle: 1.6 kg, 45 cm."""

    mass_kg: float = 1.6
    inertia_kgm2: tuple[float, float, float] = (0.0123, 0.0123, 0.0224)
    thrust_to_weight: float = 2.2
    # Quadratic drag on the air-relative velocity, as ArduPilot SITL's multicopter frame:
    # F = -k |v| v, k such that holding station in 5 m/s of wind leans 12 degrees (the lean
    # ArduCopter SITL shows in SIM_WIND_SPD 5).
    drag_kg_per_m: float = 1.6 * G_MPS2 * math.tan(math.radians(12.0)) / 25.0
    motor_tau_s: float = 0.04  # thrust lag
    max_torque_nm: tuple[float, float, float] = (1.5, 1.5, 0.3)

    @property
    def max_thrust_n(self) -> float:
        return self.thrust_to_weight * self.mass_kg * G_MPS2

    @property
    def hover_throttle(self) -> float:
        """MOT_THST_HOVER: thrust is linear in throttle here."""
        return 1.0 / self.thrust_to_weight


@dataclass(frozen=True)
class Gains:
    """The attitude and rate loops (AC_AttitudeControl stands in as a geometric controller)."""

    attitude: float = 12.0  # 1/s
    yaw: float = 2.5
    rate: float = 40.0  # 1/s
    max_yaw_rate_dps: float = 90.0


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

    @property
    def tilt_rad(self) -> float:
        return math.acos(min(1.0, max(-1.0, float(self.R_ned_body[2, 2]))))


@dataclass(frozen=True)
class Setpoint:
    """What a flight mode asks of the position controller (:mod:`vlcli.sim.poscontrol`).
    ``kind``:

    - ``"idle"``: no thrust (disarmed, or armed at ground idle);
    - ``"throttle"``: level, ``throttle`` (0-1) straight to the motors (the takeoff ramp);
    - ``"attitude"``: level, hover throttle (STABILIZE with centred sticks);
    - ``"position"``: fly the shaped path to ``position_ned_m``; a NaN down component climbs
      at ``-velocity_ned_mps[2]`` instead (LAND's ``land_at_climb_rate``);
    - ``"velocity"``: ``velocity_ned_mps``; a NaN down component holds ``position_ned_m[2]``.
    Yaw: ``yaw_rad`` held, or ``yaw_rate_radps`` if given.
    """

    kind: str = "idle"
    position_ned_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    velocity_ned_mps: tuple[float, float, float] = (0.0, 0.0, 0.0)
    yaw_rad: float = 0.0
    yaw_rate_radps: float | None = None
    ignore_descent_limit: bool = False  # LAND near the ground: keep lowering the target
    throttle: float = 0.0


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


def lean_accel_ned(R_ned_body: np.ndarray) -> np.ndarray:
    """The horizontal acceleration the present lean gives at hover thrust
    (``lean_angles_to_accel_xy``)."""
    b3 = R_ned_body[:, 2]
    return np.array([-G_MPS2 * b3[0] / b3[2], -G_MPS2 * b3[1] / b3[2], 0.0]) \
        if b3[2] > 0.1 else np.zeros(3)


class InnerLoops:
    """ArduCopter's position controller (:class:`vlcli.sim.poscontrol.PosControl`) on the
    navigation estimate, then the attitude and rate loops on the attitude, giving thrust and
    torque. Thrust is throttle x maximum thrust, boosted by 1 / cos(tilt) as
    ``get_throttle_boosted``."""

    def __init__(self, airframe: Airframe, psc: PscParams = PscParams(), gains: Gains = Gains()):
        self.airframe = airframe
        self.gains = gains
        self.psc = PosControl(psc, airframe.hover_throttle)
        self.J = np.diag(airframe.inertia_kgm2)
        self.throttle = 0.0  # before the boost, as the land detector reads it
        self._was = "idle"
        self._R_des_last: np.ndarray | None = None
        self._skip = 0

    POSITION_EVERY = 2  # physics steps per position-controller update (100 Hz; ArduPilot: 400)

    @property
    def params(self) -> PscParams:
        return self.psc.p

    def reset(self) -> None:
        self.psc.active_xy = self.psc.active_z = False
        self._skip = 0

    def control(self, s: State, sp: Setpoint, dt: float, nav: State | None = None
                ) -> tuple[float, np.ndarray]:
        """(thrust N, torque N m) for the setpoint; ``nav`` is the navigation estimate the
        position controller flies on (default: the true state)."""
        af, pc = self.airframe, self.psc
        nav = s if nav is None else nav
        if sp.kind == "idle":
            self.reset()
            self.throttle = 0.0
            self._was = "idle"
            return 0.0, np.zeros(3)
        if sp.kind in ("attitude", "throttle"):
            self.reset()
            a_xy = np.zeros(2)
            self.throttle = af.hover_throttle if sp.kind == "attitude" else sp.throttle
            pc.throttle_lower = self.throttle <= 0.0
        elif self._skip > 0 and pc.active_xy and pc.active_z:
            self._skip -= 1  # the position controller runs at its own, lower rate
            a_xy = pc.accel_target
        else:
            self._skip = self.POSITION_EVERY - 1
            dt = dt * self.POSITION_EVERY
            if not pc.active_xy:
                pc.init_xy(nav.p_ned_m, nav.v_ned_mps, nav.accel_ned_mps2,
                           lean_accel_ned(s.R_ned_body))
            if not pc.active_z:
                pc.init_z(nav.p_ned_m, nav.v_ned_mps, nav.accel_ned_mps2, self.throttle)
            pos, vel = sp.position_ned_m, sp.velocity_ned_mps
            if sp.kind == "position":
                pc.input_pos_xy(pos, dt, vel[:2])
                if math.isnan(pos[2]):
                    pc.input_vel_z(-vel[2], dt, sp.ignore_descent_limit)
                else:
                    pc.input_pos_z(-pos[2], dt)
            else:
                pc.input_vel_xy(vel, dt)
                if math.isnan(vel[2]):
                    pc.input_pos_z(-pos[2], dt)
                else:
                    pc.input_vel_z(-vel[2], dt, sp.ignore_descent_limit)
            a_xy = pc.update_xy(nav.p_ned_m, nav.v_ned_mps, dt)
            self.throttle = pc.update_z(nav.p_ned_m, nav.v_ned_mps, -float(nav.accel_ned_mps2[2]),
                                        dt)
            dt = dt / self.POSITION_EVERY
        self._was = sp.kind
        f_dir = np.array([-a_xy[0], -a_xy[1], G_MPS2])
        b3 = f_dir / norm(f_dir)
        yaw = s.yaw_rad if sp.yaw_rate_radps is not None else sp.yaw_rad
        R_des = _attitude_from_b3_yaw(b3, yaw)
        cos_tilt = float(s.R_ned_body[2, 2])
        boost = min(1.0, max(0.0, 10 * cos_tilt)) / min(1.0, max(0.5, cos_tilt))
        thrust = min(1.0, self.throttle * boost) * af.max_thrust_n
        return thrust, self._torque(s, R_des, sp.yaw_rate_radps, dt)

    def _torque(self, s: State, R_des: np.ndarray, yaw_rate: float | None,
                dt: float) -> np.ndarray:
        """The attitude error (geometric, body axes) -> rate, plus the target's own rate as
        feed-forward (ATC_RATE_FF_ENAB) -> torque."""
        g = self.gains
        E = R_des.T @ s.R_ned_body
        e_R = 0.5 * np.array([E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1]])
        w_des = -np.array([g.attitude, g.attitude, g.yaw]) * e_R
        if self._R_des_last is not None and dt > 0:
            D = self._R_des_last.T @ R_des
            w_ff = 0.5 * np.array([D[2, 1] - D[1, 2], D[0, 2] - D[2, 0], D[1, 0] - D[0, 1]]) / dt
            w_des[:2] += w_ff[:2]
        self._R_des_last = R_des
        if yaw_rate is not None:
            w_des[2] = yaw_rate
        max_rate = math.radians(g.max_yaw_rate_dps)
        w_des[2] = min(max(w_des[2], -max_rate), max_rate)
        w = s.omega_body_radps
        tau = self.J @ (g.rate * (w_des - w)) + cross(w, self.J @ w)
        lim = self.airframe.max_torque_nm
        return np.array([min(max(float(t), -m), m) for t, m in zip(tau, lim)])


def _attitude_from_b3_yaw(b3: np.ndarray, yaw: float) -> np.ndarray:
    """R_ned_body with body z along ``b3`` and heading ``yaw``."""
    x_c = np.array([math.cos(yaw), math.sin(yaw), 0.0])
    b2 = cross(b3, x_c)
    b2 /= norm(b2)
    b1 = cross(b2, b3)
    return np.array([b1, b2, b3]).T


TURBULENCE_HZ = 400.0  # SITL updates its wind once per physics frame, at Copter's loop rate


class Wind:
    """Steady wind plus ArduPilot SITL's turbulence (``Aircraft::update_wind``, SIM_WIND_TURB):
    a horizontal speed and a vertical speed, each an IIR-filtered normal process
    (coefficient 0.98 per 400 Hz frame, standard deviation ``gust_mps``), the horizontal one
    pointed in a fresh random direction every frame. Seeded; no turbulence on the ground."""

    IIR = 0.98

    def __init__(self, speed_mps: float = 0.0, from_deg: float = 0.0, gust_mps: float = 0.0,
                 rng: np.random.Generator | None = None):
        toward = math.radians(from_deg) + math.pi
        self.mean_ned_mps = np.array([speed_mps * math.cos(toward),
                                      speed_mps * math.sin(toward), 0.0])
        self.gust_mps = gust_mps
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self.gust_ned_mps = np.zeros(3)
        self._h = 0.0
        self._v = 0.0
        self._frames = 0.0
        self._block_at, self._block_az, self._block_n = 0, np.zeros(0), np.zeros((0, 2))

    def _draws(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """The next ``n`` frames' normal pairs and azimuths, drawn in blocks (speed)."""
        if self._block_at + n > len(self._block_az):
            self._block_n = self.rng.standard_normal((4096, 2))
            self._block_az = self.rng.random(4096) * 2 * math.pi
            self._block_at = 0
        i = self._block_at
        self._block_at += n
        return self._block_n[i:i + n], self._block_az[i:i + n]

    def step(self, dt: float, on_ground: bool = False) -> np.ndarray:
        if self.gust_mps > 0 and not on_ground:
            self._frames += dt * TURBULENCE_HZ
            n = int(self._frames)
            self._frames -= n
            if n:
                a, turb = self.IIR, self.gust_mps * 10.0  # SITL's scaling for iir 0.98
                normals, azimuth = self._draws(n)
                gn = ge = gd = 0.0
                for (h_draw, v_draw), az in zip(normals.tolist(), azimuth.tolist()):
                    self._h = self._h * a + turb * h_draw * (1 - a)
                    self._v = self._v * a + turb * v_draw * (1 - a)
                    gn += self._h * math.cos(az)
                    ge += self._h * math.sin(az)
                    gd -= self._v
                self.gust_ned_mps = np.array([gn / n, ge / n, gd / n])  # the frames' mean
        elif on_ground:
            self.gust_ned_mps = np.zeros(3)
        return self.mean_ned_mps + self.gust_ned_mps


class RigidBody:
    """Integrates eq. 19-21 with ground contact at down = 0 (semi-implicit Euler), or on a
    moving pad's surface (``ground``: :class:`vlcli.sim.pad_motion.PadGround`), which carries
    the vehicle resting on it along."""

    def __init__(self, airframe: Airframe = Airframe(), state: State | None = None,
                 ground=None):
        self.airframe = airframe
        self.J = np.diag(airframe.inertia_kgm2)
        self.J_inv = np.linalg.inv(self.J)
        self.state = state if state is not None else State()
        self.ground = ground
        # at each first contact: {"p_ned_m", "speed_mps"}, and with a ground its truth
        # (PadGround.touchdown: the pad then, the error from it, on_pad, contact_speed_mps)
        self.touchdowns: list[dict] = []
        self._steps = 0

    def _contact(self, t_s: float) -> tuple[float, np.ndarray]:
        if self.ground is None:
            return 0.0, None
        down, v, _ = self.ground.contact(self.state.p_ned_m, t_s)
        return down, v

    def step(self, dt: float, thrust_cmd_n: float, torque_nm: np.ndarray,
             wind_ned_mps: np.ndarray, t_s: float = 0.0) -> None:
        """One step of ``dt`` ending at ``t_s`` (the time a moving ground is taken at)."""
        af, s = self.airframe, self.state
        s.thrust_n += (thrust_cmd_n - s.thrust_n) * min(1.0, dt / af.motor_tau_s)
        b3 = s.R_ned_body @ E3
        v_air = s.v_ned_mps - wind_ned_mps
        drag = -af.drag_kg_per_m * norm(v_air) * v_air
        a = G_MPS2 * E3 - (s.thrust_n / af.mass_kg) * b3 + drag / af.mass_kg
        w = s.omega_body_radps
        w_dot = self.J_inv @ (torque_nm - cross(w, self.J @ w))
        if s.on_ground and a[2] >= 0.0:  # pressed onto the ground: the ground pushes back
            self._rest(dt, *self._contact(t_s))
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
        down, v_ground = self._contact(t_s)
        if s.p_ned_m[2] >= down:
            touchdown = {"p_ned_m": s.p_ned_m.copy(), "speed_mps": norm(s.v_ned_mps)}
            if self.ground is not None:
                touchdown.update(self.ground.touchdown(s.p_ned_m, s.v_ned_mps, t_s))
            self.touchdowns.append(touchdown)
            s.on_ground = True
            self._rest(dt, down, v_ground)

    def _rest(self, dt: float, down_m: float = 0.0, v_ground_ned_mps=None) -> None:
        """On the ground: no sinking, friction stops sliding (on a moving surface: it carries
        the vehicle along), the legs level the body."""
        s = self.state
        if v_ground_ned_mps is None or not v_ground_ned_mps.any():
            s.p_ned_m = np.array([s.p_ned_m[0], s.p_ned_m[1], down_m])
            s.v_ned_mps = np.zeros(3)
        else:
            s.p_ned_m = np.array([s.p_ned_m[0] + v_ground_ned_mps[0] * dt,
                                  s.p_ned_m[1] + v_ground_ned_mps[1] * dt,
                                  down_m + v_ground_ned_mps[2] * dt])
            s.v_ned_mps = np.array(v_ground_ned_mps, dtype=float)
        s.omega_body_radps = np.zeros(3)
        s.R_ned_body = rot_z(s.yaw_rad)
        s.on_ground = True


def reorthonormalize(R: np.ndarray) -> np.ndarray:
    u, _, vt = np.linalg.svd(R)
    return u @ vt
