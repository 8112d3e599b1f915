"""Where a moving pad is at each instant: a truck driving straight or round a circle, one that
stops and goes, a boat's deck in a small sea (scenario section ``pad.motion``). Pure: a time on
the vehicle's clock (seconds since boot) in, the pad's pose and velocity out.

The pad stands at ``pad.north_m``/``east_m`` until ``start_s``, then its speed ramps at
``accel_mps2`` to ``speed_mps`` along ``course_deg`` (``circle``: the course turns, the pad's
yaw with it; ``stop-go``: ``go_s`` moving, ``stop_s`` stopped, over and over). A ``deck``
drives straight (``speed_mps`` may be 0) and heaves, rolls and pitches: each a sine near the
swell's ``period_s`` (heave with a second, shorter one), their phases from the scenario's seed,
so that the sea is not one pure tone.

The pad lies on a moving surface (a truck bed, a deck): a square ``surface_m`` wide around its
centre (0: the pad's own extent), the plane the vehicle's feet meet there (:meth:`contact`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vlcli.frames import PadPlacement
from vlcli.geometry import rot_x, rot_y, rot_z

KINDS = ("none", "straight", "circle", "stop-go", "deck")
_H_S = 1e-3  # the central difference's half step for velocities


@dataclass(frozen=True)
class PadPose:
    """The pad at one instant: as :class:`vlcli.frames.PadPlacement` (``origin_ned_m``,
    ``R_ned_pad``, ``yaw_deg``) with its tilt and its velocity."""

    t_s: float
    origin_ned_m: np.ndarray  # the pad's centre on its surface, local NED
    R_ned_pad: np.ndarray  # columns: the pad's x, y, z axes in NED (z up out of the pad)
    v_ned_mps: np.ndarray  # the centre's velocity
    yaw_deg: float  # compass heading of the pad's top edge

    def ned_to_pad(self, points_ned_m) -> np.ndarray:
        return (np.asarray(points_ned_m, dtype=float) - self.origin_ned_m) @ self.R_ned_pad

    @property
    def tilt_deg(self) -> float:
        return math.degrees(math.acos(min(1.0, max(-1.0, -float(self.R_ned_pad[2, 2])))))


def _level_R(yaw_deg: float) -> np.ndarray:
    """A level pad's axes in NED, top edge toward compass ``yaw_deg`` (docs/frames.md)."""
    return PadPlacement(yaw_deg=yaw_deg).R_ned_pad


def _ramp_distance(tau_s: float, speed: float, accel: float) -> float:
    """Distance after ``tau_s`` from standing, speeding up at ``accel`` (0: at once) to
    ``speed``."""
    if tau_s <= 0:
        return 0.0
    if accel <= 0:
        return speed * tau_s
    t_up = speed / accel
    if tau_s < t_up:
        return 0.5 * accel * tau_s ** 2
    return 0.5 * speed * t_up + speed * (tau_s - t_up)


def _leg_distance(x_s: float, go_s: float, speed: float, accel: float) -> float:
    """Distance ``x_s`` into one stop-go leg of ``go_s``: up at ``accel``, on at ``speed``,
    down at ``accel`` to stand at its end (a short leg peaks lower)."""
    x_s = min(max(x_s, 0.0), go_s)
    if accel <= 0:
        return speed * x_s
    t1 = min(speed / accel, go_s / 2)
    peak = accel * t1
    total = accel * t1 ** 2 + peak * (go_s - 2 * t1)
    if x_s <= t1:
        return 0.5 * accel * x_s ** 2
    if x_s <= go_s - t1:
        return 0.5 * accel * t1 ** 2 + peak * (x_s - t1)
    return total - 0.5 * accel * (go_s - x_s) ** 2


class PadMotion:
    """The pad's motion from a scenario's ``pad`` section (see :func:`from_scenario`)."""

    def __init__(self, north_m: float = 0.0, east_m: float = 0.0, down_m: float = 0.0,
                 yaw_deg: float = 0.0, *, kind: str = "none", speed_mps: float = 0.0,
                 course_deg: float = 0.0, radius_m: float = 10.0, clockwise: bool = True,
                 accel_mps2: float = 1.0, start_s: float = 0.0, go_s: float = 8.0,
                 stop_s: float = 4.0, heave_m: float = 0.0, roll_deg: float = 0.0,
                 pitch_deg: float = 0.0, period_s: float = 6.0,
                 bounds_m: tuple[float, float, float, float] = (-0.5, -0.5, 0.5, 0.5),
                 seed: int = 0):
        if kind not in KINDS:
            raise ValueError(f"pad motion {kind!r} is not one of {', '.join(KINDS)}")
        self.kind = kind
        self.rest = np.array([north_m, east_m, down_m], dtype=float)
        self.yaw_deg = float(yaw_deg)
        self.speed_mps, self.accel_mps2 = float(speed_mps), float(accel_mps2)
        self.course_rad = math.radians(course_deg)
        self.radius_m, self.clockwise = float(radius_m), bool(clockwise)
        self.start_s, self.go_s, self.stop_s = float(start_s), float(go_s), float(stop_s)
        self.heave_m = float(heave_m)
        self.roll_rad, self.pitch_rad = math.radians(roll_deg), math.radians(pitch_deg)
        self.omega_radps = 2 * math.pi / float(period_s)
        self.bounds_m = tuple(float(b) for b in bounds_m)  # surface xmin, ymin, xmax, ymax
        self.phases = np.random.default_rng(np.random.SeedSequence([seed, 22])).uniform(
            0, 2 * math.pi, 4)
        self._still = PadPose(0.0, self.rest, _level_R(self.yaw_deg), np.zeros(3), self.yaw_deg)

    @property
    def moves(self) -> bool:
        return self.kind != "none" and (self.speed_mps > 0 or (
            self.kind == "deck" and (self.heave_m > 0 or self.roll_rad > 0 or
                                     self.pitch_rad > 0)))

    # --- the path ---

    def distance_m(self, t_s: float) -> float:
        """How far along its path the pad has gone by ``t_s``."""
        tau = t_s - self.start_s
        if tau <= 0 or self.speed_mps <= 0:
            return 0.0
        if self.kind != "stop-go":
            return _ramp_distance(tau, self.speed_mps, self.accel_mps2)
        cycle = self.go_s + self.stop_s
        legs = math.floor(tau / cycle)
        leg = _leg_distance(self.go_s, self.go_s, self.speed_mps, self.accel_mps2)
        return legs * leg + _leg_distance(tau - legs * cycle, self.go_s, self.speed_mps,
                                          self.accel_mps2)

    def _place(self, t_s: float) -> tuple[np.ndarray, float]:
        """(centre NED, heading change rad) at ``t_s``, before the sea's heave."""
        d = self.distance_m(t_s)
        c = self.course_rad
        if self.kind != "circle" or d == 0.0:
            return self.rest + d * np.array([math.cos(c), math.sin(c), 0.0]), 0.0
        r, sign = self.radius_m, 1.0 if self.clockwise else -1.0
        centre = self.rest[:2] + r * np.array([math.cos(c + sign * math.pi / 2),
                                               math.sin(c + sign * math.pi / 2)])
        turn = sign * d / r
        h = c + turn
        p = centre + r * np.array([math.cos(h - sign * math.pi / 2),
                                   math.sin(h - sign * math.pi / 2)])
        return np.array([p[0], p[1], self.rest[2]]), turn

    def _sea(self, t_s: float) -> tuple[float, float, float]:
        """(heave up m, roll rad, pitch rad) of the deck at ``t_s``."""
        if self.kind != "deck":
            return 0.0, 0.0, 0.0
        w, ph = self.omega_radps, self.phases
        heave = self.heave_m * (0.8 * math.sin(w * t_s + ph[0])
                                + 0.2 * math.sin(1.7 * w * t_s + ph[1]))
        return (heave, self.roll_rad * math.sin(1.13 * w * t_s + ph[2]),
                self.pitch_rad * math.sin(0.87 * w * t_s + ph[3]))

    def _origin_R(self, t_s: float) -> tuple[np.ndarray, np.ndarray, float]:
        p, turn = self._place(t_s)
        yaw = self.yaw_deg + math.degrees(turn)
        R = _level_R(yaw)
        heave, roll, pitch = self._sea(t_s)
        if heave or roll or pitch:
            heading = rot_z(self.course_rad)  # the boat's axes: roll about its course
            R = heading @ rot_x(roll) @ rot_y(pitch) @ heading.T @ R
            p = p - np.array([0.0, 0.0, heave])
        return p, R, yaw

    def at(self, t_s: float, velocity: bool = True) -> PadPose:
        """The pad's pose and velocity (unless ``velocity`` is off: zero) at ``t_s`` (vehicle
        time since boot)."""
        if not self.moves:
            return PadPose(t_s, self._still.origin_ned_m, self._still.R_ned_pad,
                           self._still.v_ned_mps, self.yaw_deg)
        p, R, yaw = self._origin_R(t_s)
        v = np.zeros(3)
        if velocity:
            v = (self._origin_R(t_s + _H_S)[0] - self._origin_R(t_s - _H_S)[0]) / (2 * _H_S)
        return PadPose(t_s, p, R, v, yaw)

    # --- the surface the vehicle meets ---

    def highest_down_m(self) -> float:
        """No point of the moving surface is ever above this (down, m): below it, no contact
        is possible (a cheap test before :meth:`contact`)."""
        xmin, ymin, xmax, ymax = self.bounds_m
        reach = math.hypot(max(-xmin, xmax), max(-ymin, ymax))
        tilt = self.roll_rad + self.pitch_rad if self.kind == "deck" else 0.0
        return float(self.rest[2]) - (self.heave_m if self.kind == "deck" else 0.0) \
            - reach * math.sin(min(tilt, math.pi / 2)) - 1e-6

    def surface_point(self, north_m: float, east_m: float, t_s: float
                      ) -> tuple[float, np.ndarray, np.ndarray] | None:
        """Where the vertical through (north, east) meets the moving surface at ``t_s``:
        (down m, the surface point's velocity NED, its pad-frame x, y), or ``None`` off it."""
        pose = self.at(t_s, velocity=False)
        n = pose.R_ned_pad[:, 2]
        if abs(n[2]) < 1e-6:
            return None
        o = pose.origin_ned_m
        down = o[2] - (n[0] * (north_m - o[0]) + n[1] * (east_m - o[1])) / n[2]
        q = pose.ned_to_pad([north_m, east_m, down])
        xmin, ymin, xmax, ymax = self.bounds_m
        if not (xmin <= q[0] <= xmax and ymin <= q[1] <= ymax):
            return None
        if not self.moves:
            return down, np.zeros(3), q[:2]
        ahead, behind = self.at(t_s + _H_S, False), self.at(t_s - _H_S, False)
        v = (ahead.origin_ned_m + ahead.R_ned_pad @ q
             - behind.origin_ned_m - behind.R_ned_pad @ q) / (2 * _H_S)
        return down, v, q[:2]


_STILL = np.zeros(3)


class PadGround:
    """What the vehicle's centre of mass comes to rest on (:class:`vlcli.sim.dynamics.RigidBody`):
    the plane down = 0 (the ground, the sea), or over the moving surface that surface
    ``gear_height_m`` lower; with whether a contact there is on the pad itself."""

    def __init__(self, motion: PadMotion, gear_height_m: float,
                 pad_bounds_m: tuple[float, float, float, float]):
        self.motion = motion
        self.gear_height_m = float(gear_height_m)
        self.pad_bounds_m = tuple(float(b) for b in pad_bounds_m)
        self._highest = min(motion.highest_down_m() - self.gear_height_m, 0.0) - 0.01

    def contact(self, p_ned_m, t_s: float) -> tuple[float, np.ndarray, bool]:
        """(down m where the centre of mass rests, the surface's velocity NED, over the
        moving surface) below ``p_ned_m`` at ``t_s``."""
        if p_ned_m[2] < self._highest:
            return 0.0, _STILL, False  # far above anything it could touch
        return self.below(p_ned_m, t_s)

    def below(self, p_ned_m, t_s: float) -> tuple[float, np.ndarray, bool]:
        """:meth:`contact` from any height (a rangefinder's view down)."""
        hit = self.motion.surface_point(float(p_ned_m[0]), float(p_ned_m[1]), t_s)
        if hit is None:
            return 0.0, _STILL, False
        return hit[0] - self.gear_height_m, hit[1], True

    def touchdown(self, p_ned_m, v_ned_mps, t_s: float) -> dict:
        """The truth of a first contact at ``p_ned_m``: the pad's centre then, the horizontal
        error from it, on the pad or not, the vertical speed relative to the surface."""
        pad = self.motion.at(t_s)
        hit = self.motion.surface_point(float(p_ned_m[0]), float(p_ned_m[1]), t_s)
        xmin, ymin, xmax, ymax = self.pad_bounds_m
        on_pad = hit is not None and xmin <= hit[2][0] <= xmax and ymin <= hit[2][1] <= ymax
        v_surface = hit[1] if hit is not None else _STILL
        offset = np.asarray(p_ned_m[:2], dtype=float) - pad.origin_ned_m[:2]
        return {"t_s": float(t_s), "pad_ned_m": pad.origin_ned_m.copy(),
                "offset_ne_m": offset, "error_m": float(np.hypot(*offset)),
                "on_pad": bool(on_pad),
                "contact_speed_mps": float(v_ned_mps[2] - v_surface[2])}


def from_scenario(scenario, pad=None) -> PadMotion:
    """The motion of a scenario's pad; ``pad`` (default: resolved from ``pad.name``) gives
    the surface's extent when ``pad.motion.surface_m`` is 0. The pad's surface lies at
    ``vehicle.gear_height_m`` below the centre of mass of a vehicle at rest on the ground."""
    p, m = scenario.pad, scenario.pad.motion
    if m.surface_m > 0:
        h = m.surface_m / 2
        bounds = (-h, -h, h, h)
    else:
        if pad is None:
            from vlcli.pad.resolve import resolve_pad

            pad = resolve_pad(p.name)
        bounds = tuple(pad.bounds_m)
    return PadMotion(p.north_m, p.east_m, scenario.vehicle.gear_height_m, p.yaw_deg,
                     kind=m.kind, speed_mps=m.speed_mps, course_deg=m.course_deg,
                     radius_m=m.radius_m, clockwise=m.clockwise, accel_mps2=m.accel_mps2,
                     start_s=m.start_s, go_s=m.go_s, stop_s=m.stop_s, heave_m=m.heave_m,
                     roll_deg=m.roll_deg, pitch_deg=m.pitch_deg, period_s=m.period_s,
                     bounds_m=bounds, seed=scenario.seed)
