"""Controller ``servo``: vl flies the landing itself with GUIDED velocity setpoints
(SET_POSITION_TARGET_LOCAL_NED, velocity only) from the filter's target state.

Two laws (``law``): ``p``, seed 001's proportional visual servo (v = k e on every axis, the
descent proportional to the height), and ``pid``, seed 002's cascade (an outer PI position loop
giving the velocity wanted, an inner PI velocity loop on top of it; both integrators clamped and
frozen while the output saturates). Common to both: yaw turns to the pad's orientation, the
descent runs only while the pad is inside a cone narrowing with height (slower near the ground),
a lost target gives a hold and a slow climb; the touchdown band: once the feet are below
``commit_height_m`` with the pad within ``commit_radius_m``, vl commits to the touchdown and
descends at ``touchdown_mps`` without stopping, through the last centimetres where a tilted
camera loses the pad (a loss there keeps going down, as the autopilots' LAND does); seed 002's
cut: the motors are cut (a forced disarm) when the height is under ``cut_height_m`` and the
horizontal error under ``cut_radius_m``, and only then. The cascade's integrators work only
within ``i_zone_m`` of the pad; its inner loop takes the filter's velocity, or the autopilot's.

A moving pad (docs/land.md, "moving pad"), when the filter estimates the pad's velocity over
ground (``kf`` with the vehicle's velocity): that velocity is the command's feed-forward (the
laws correct the position relative to the pad on top of it, at most ``max_speed_mps``, the
whole at most ``max_ground_speed_mps``); the descent runs only while the vehicle keeps up (its
speed relative to the pad under ``rel_speed_mps`` widening by ``rel_speed_slope`` per metre of
height); a lost pad is followed along its predicted path (its last position and velocity)
while the vehicle climbs; a pad that drives off from under a touchdown committed to while it
stood still ends the commitment (a committed descent would land where it was): the vehicle
climbs and chases it, predicted speeding up as it did, and lands once over it again; on a
moving pad's surface the vehicle never steers back over the centre. A heaving deck (the pad's
height over ground swinging by more than ``deck_heave_m`` within ``deck_window_s``): the
vehicle waits ``deck_wait_m`` above the deck's highest point, riding its heave, until the deck
has just passed that top and starts down, then commits and descends at
``deck_touchdown_mps`` relative to the deck, so that it never meets the deck on its way up.

Signs: ``state.position_ned_m`` is the pad minus the vehicle, so the vehicle flies along it.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, fields

import numpy as np

from vlcli.errors import InputError
from vlcli.land import PAD_MOVING_MPS
from vlcli.types import Command, TargetState

LAWS = ("p", "pid")
VELOCITY_KNOWN_VAR = 1e2  # (m/s)^2: a filter's velocity variance above this is "not estimated"
# a lost pad's turn is predicted on for as long as it had been seen turning (one way, faster
# than TURN_SEEN_RADPS: a truck on a circle, not a lane change), at most a full turn
MAX_TURN_RAD = 2 * math.pi
TURN_SEEN_RADPS = 0.05
TURN_MIN_SPEED_MPS = 1.0  # ... and only when it moves faster than this
DRIVE_OFF_MAX_ACCEL_MPS2 = 3.0  # a pad driving off is predicted speeding up at most this hard
DRIVE_OFF_S = 3.0  # ... for at most this long after it was last seen
# the hold's search flies this far ahead of a lost moving pad, in seconds of its velocity: a
# vehicle leaning into the chase tilts its body-fixed camera back, at the ground behind it
VIEW_LEAD_S = 0.25


@dataclass(frozen=True)
class ServoConfig:
    law: str = "pid"
    # seed 001: v = kp * e
    kp: float = 0.8  # 1/s, horizontal
    kp_z: float = 0.4  # 1/s, descent per metre of height
    # seed 002: outer position PI, inner velocity PI
    kp_pos: float = 0.9  # 1/s
    ki_pos: float = 0.15  # 1/s^2
    kp_vel: float = 0.3  # velocity-error feedback on top of the wanted velocity
    ki_vel: float = 0.2  # 1/s
    i_limit_mps: float = 0.5  # anti-windup: each integrator's contribution at most this ...
    i_zone_m: float = 0.3  # ... and they integrate only this close to the pad (not on the way)
    max_speed_mps: float = 1.5  # horizontal
    # the descent
    max_descent_mps: float = 0.8
    min_descent_mps: float = 0.15  # the slowest descent (near the ground)
    cone_radius_m: float = 0.06  # horizontal error allowed for descent at the pad ...
    cone_slope: float = 0.2  # ... widening by this many metres per metre of height
    climb_mps: float = 0.3  # target lost: hold horizontally and climb this fast ...
    final_height_m: float = 1.0  # ... but below this keep going straight down, slowly
    # the touchdown band: below commit_height_m (feet) and centred within commit_radius_m, go
    # down at touchdown_mps without stopping: lower, a tilted camera loses the pad, and hovering
    # blind there drifts with the wind (the autopilots' LAND keeps descending too)
    commit_height_m: float = 0.3
    commit_radius_m: float = 0.05
    touchdown_mps: float = 0.4
    max_height_m: float = 10.0  # never climbs above this when lost
    # yaw to the pad's orientation (the image top, the nose, toward the pad's top edge)
    k_yaw: float = 1.0  # 1/s
    max_yaw_rate_dps: float = 45.0
    # seed 002's motor cut, on the height of the feet: the estimate's height (the vehicle's
    # centre) less gear_height_m, the centre's height when standing on the pad
    gear_height_m: float = 0.1
    cut_height_m: float = 0.08
    cut_radius_m: float = 0.1
    lock_fixes: int = 3
    max_stale_s: float = 0.5  # older states count as lost
    # a moving pad (the filter's pad velocity over ground)
    max_ground_speed_mps: float = 10.0  # the whole horizontal command (the vehicle's limit)
    ff_max_sigma_mps: float = 0.5  # the pad's velocity is fed forward once this sure of it
    moving_mps: float = PAD_MOVING_MPS  # faster, the pad counts as moving (a loss follows it)
    moving_commit_s: float = 0.025  # a moving pad's touchdown band is wider by its speed x this
    rel_speed_mps: float = 0.3  # descend only while the speed relative to the pad is below
    rel_speed_slope: float = 0.15  # ... this plus this much per metre of height, m/s per m
    ff_lead_s: float = 0.6  # a turning or braking pad: its velocity this far ahead is fed
    accel_window_s: float = 0.6  # ... its acceleration from this long of its velocity
    # a pad committed to standing still (slower than moving_mps) whose velocity then changes
    # by more than this drives off: the commitment ends, the vehicle climbs (to
    # final_height_m) chasing it, and comes down again once over it and keeping up
    drive_off_mps: float = 0.15
    # a heaving deck
    deck_heave_m: float = 0.1  # half the swing of the pad's height that makes it a deck
    deck_window_s: float = 10.0  # the deck's swing is measured over this long
    deck_wait_m: float = 0.4  # feet this far above the deck's highest point until the commit
    deck_touchdown_mps: float = 0.6  # the committed descent, relative to the deck


def servo_config(options: dict | None) -> ServoConfig:
    """A ServoConfig from ``{name: value}`` (text or numbers); one InputError naming the bad
    one."""
    names = {f.name: f for f in fields(ServoConfig)}
    values = {}
    for key, raw in (options or {}).items():
        if key not in names:
            raise InputError(f"unknown servo option {key!r} (known: {', '.join(names)})",
                             field="--servo")
        if key == "law":
            if str(raw) not in LAWS:
                raise InputError(f"law={raw!r} is not one of {', '.join(LAWS)}",
                                 field="--servo")
            values[key] = str(raw)
            continue
        try:
            value = int(raw) if key == "lock_fixes" else float(raw)
        except (TypeError, ValueError):
            raise InputError(f"{key}={raw!r} is not a number", field="--servo") from None
        top = _servo_maximum(key)
        if not math.isfinite(value) or not 0 <= value <= top:
            raise InputError(f"{key}={raw!r} must be a finite number >= 0 and at most {top:g}",
                             field="--servo")
        values[key] = value
    config = ServoConfig(**values)
    if config.max_descent_mps < config.min_descent_mps:
        raise InputError(f"max_descent_mps={config.max_descent_mps:g} is below "
                         f"min_descent_mps={config.min_descent_mps:g}", field="--servo")
    return config


def _servo_maximum(name: str) -> float:
    """The largest value a servo option may take, by its unit: speeds 10 m/s, lengths the
    highest vl flies, rates a turn a second, gains and the rest 1000."""
    from vlcli.land import MAX_HEIGHT_M

    for suffix, top in (("_mps", 10.0), ("_m", MAX_HEIGHT_M), ("_dps", 360.0)):
        if name.endswith(suffix):
            return top
    return 1000.0


def _rotate(v: np.ndarray, theta: float) -> np.ndarray:
    """``v`` (north, east) turned by ``theta`` from north toward east."""
    c, s = math.cos(theta), math.sin(theta)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])


def _clamp(v: np.ndarray, limit: float) -> np.ndarray:
    """``v`` shortened to at most ``limit`` long."""
    n = float(np.hypot(*v))
    return v * (limit / n) if n > limit else v


_ON_SURFACE = "on the pad's surface: no steering (its own velocity, the surface's), on down"


def wrap_pi(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


class ServoController:
    """``step(state, telemetry) -> Command`` ("velocity", or "disarm" for the cut)."""

    wants = "velocity"  # the runner flies it in GUIDED (PX4: OFFBOARD)
    view_lead_s = VIEW_LEAD_S  # the hold's search runs this far ahead of a lost moving pad

    def __init__(self, config: dict | ServoConfig | None = None):
        self.config = config if isinstance(config, ServoConfig) else servo_config(config)
        self._fixes = 0
        self._last_fix_t_s: float | None = None
        self._last_t_s: float | None = None
        self._i_pos = np.zeros(2)
        self._i_vel = np.zeros(2)
        self._last_height_m: float | None = None
        self.committed = False  # in the touchdown band: down at touchdown_mps, come what may
        self._pad_local_m: np.ndarray | None = None  # the pad in the autopilot's local frame
        self._pad_seen_t_s: float | None = None  # ... at this time
        self._pad_velocity: np.ndarray | None = None  # (3,) over ground, when estimated
        self._deck: deque[tuple[float, float]] = deque()  # (t, the pad's down over ground)
        self.deck_committed = False  # a heaving deck's touchdown: down, come what may
        self._pad_velocities: deque[tuple[float, np.ndarray]] = deque()  # (t, v_xy)
        self._pad_accel = np.zeros(2)
        self._turning_since: tuple[float, float] | None = None  # (t, sign) seen turning since
        self._turn_seen_s = 0.0  # ... this long, when last seen
        self._deck_down_m: float | None = None  # the pad's down over ground, smoothed
        self._last_deck = None  # the deck's last (down, top, heave, sinking)
        self._commit_pad_v: np.ndarray | None = None  # a still pad's velocity at the commit
        self._commit_t_s = 0.0  # ... and when
        self._drive_off_accel = np.zeros(2)  # a pad driving off: its speeding up since then
        self.driven_off = False  # the pad drove off under the commitment: climb and chase
        self._seen_moving = False  # the pad moved (faster than moving_mps) in this landing
        self._sinking = False  # the committed descent under way (sinking onto the pad)
        self.on_surface = False  # ... and then stopped: the feet are on the pad's surface

    @property
    def moving_mps(self) -> float:
        """Faster than this the pad counts as moving, for the runner and the state machine
        too (one threshold)."""
        return self.config.moving_mps

    def locked(self) -> bool:
        return self._fixes >= self.config.lock_fixes

    def reset(self) -> None:
        self._i_pos[:] = 0.0
        self._i_vel[:] = 0.0
        self._last_t_s = None

    def lost_command(self, t_s: float, height_m: float | None, reason: str,
                     telemetry=None) -> Command:
        """Hold horizontally and climb slowly (not above ``max_height_m``); last seen below
        ``final_height_m``: straight down at the slowest descent, as an autopilot's LAND; in
        the touchdown band: on down at ``touchdown_mps``, steering onto where the pad was last
        seen in the autopilot's local frame (its own odometry carries the vehicle through the
        blind centimetres)."""
        c = self.config
        last = self._last_height_m
        self.reset()
        if height_m is not None and height_m - c.gear_height_m > c.commit_height_m + 0.1 and \
                not self.deck_committed:
            self.committed = False
        follow = self._follow_velocity(t_s)
        lp = getattr(telemetry, "local_position", None)
        if self.committed or self.deck_committed:
            v_xy = self._onto_predicted_pad(t_s, follow, lp)
            sinking = 0.0 if self._pad_velocity is None else float(self._pad_velocity[2])
            down = c.touchdown_mps if not self.deck_committed else \
                c.deck_touchdown_mps + max(0.0, sinking)
            words = "touchdown, on down over where the pad was last seen" + (
                " (moving: where it is now by its velocity)" if follow is not None else "")
            if self._touching(lp, down):
                v_xy, words = np.array([lp.vx_mps, lp.vy_mps]), _ON_SURFACE
            return Command("velocity", t_s, velocity_ned_mps=np.array(
                [*_clamp(v_xy, c.max_ground_speed_mps), down]), yaw_rate_radps=0.0,
                reason=reason.replace("hold and climb", words))
        if self.driven_off:
            # the pad drove off under the touchdown and is out of sight: not down blind where
            # it was, but up (the camera sees more) and after it, along its predicted path
            v_xy = self._onto_predicted_pad(t_s, follow, lp)
            return Command("velocity", t_s, velocity_ned_mps=np.array(
                [*_clamp(v_xy, c.max_ground_speed_mps), -self._drive_off_climb(
                    height_m if height_m is not None else last)]), yaw_rate_radps=0.0,
                reason=reason.replace("hold and climb", "the pad drove off under the "
                                      "touchdown: climb and follow its predicted path"))
        if last is not None and last < c.final_height_m:
            v_xy = np.zeros(2) if follow is None else follow
            return Command("velocity", t_s, velocity_ned_mps=np.array(
                [v_xy[0], v_xy[1], c.min_descent_mps]), yaw_rate_radps=0.0,
                reason=reason.replace("hold and climb", "straight down" + (
                    " along the pad's predicted path" if follow is not None else "")))
        climb = c.climb_mps if height_m is None or height_m < c.max_height_m else 0.0
        if follow is not None:  # a moving pad: climb and follow its predicted path
            return Command("velocity", t_s, velocity_ned_mps=np.array(
                [follow[0], follow[1], -climb]), yaw_rate_radps=0.0,
                reason=reason.replace("hold and climb", "climb and follow the pad's predicted "
                                      f"path ({float(np.hypot(*follow)):.1f} m/s)"))
        return Command("velocity", t_s, velocity_ned_mps=np.array([0.0, 0.0, -climb]),
                       yaw_rate_radps=0.0, reason=reason)

    def _onto_predicted_pad(self, t_s: float, follow: np.ndarray | None, lp) -> np.ndarray:
        """Unseen: the pad's predicted velocity (``follow``, none for a still pad) and a pull
        onto where it is predicted to be, from the autopilot's odometry (``lp``)."""
        v_xy = np.zeros(2) if follow is None else follow.copy()
        pad = self.predicted_pad_local_m(t_s)
        if lp is not None and pad is not None:
            c = self.config
            v_xy += _clamp(c.kp_pos * (pad - np.array([lp.x_m, lp.y_m])), c.max_speed_mps)
        return v_xy

    def _follow_velocity(self, t_s: float | None = None) -> np.ndarray | None:
        """A moving pad's horizontal velocity at ``t_s`` as predicted from when it was last
        seen (its last velocity, turned at its last turn rate: a truck on a circle; one
        driving off from under the touchdown speeding up as it did, for at most DRIVE_OFF_S),
        None for a still one (or without an estimate): what a loss follows."""
        v = self._pad_velocity
        if v is not None and self.driven_off:
            return _clamp(v[:2] + self._drive_off_accel * min(DRIVE_OFF_S, self._blind_s(t_s)),
                          self.config.max_ground_speed_mps)
        if v is None or float(np.hypot(v[0], v[1])) < self.config.moving_mps:
            return None
        v = _clamp(np.array(v[:2], dtype=float), self.config.max_ground_speed_mps)
        most = self._max_turn_rad()
        return _rotate(v, max(-most, min(most, self._turn_rate() * self._blind_s(t_s))))

    def _track_turning(self, t_s: float) -> None:
        """How long the pad has been seen turning one way (its turn rate above
        TURN_SEEN_RADPS): a lost pad's turn is predicted on that long at most."""
        w = self._turn_rate()
        sign = math.copysign(1.0, w)
        if abs(w) < TURN_SEEN_RADPS:
            self._turning_since = None
        elif self._turning_since is None or self._turning_since[1] != sign:
            self._turning_since = (t_s, sign)
        self._turn_seen_s = 0.0 if self._turning_since is None else t_s - self._turning_since[0]

    def _max_turn_rad(self) -> float:
        """The most a lost pad is predicted to turn: as much as it turned while seen turning
        (at its last rate), at most MAX_TURN_RAD."""
        return min(MAX_TURN_RAD, abs(self._turn_rate()) * self._turn_seen_s)

    def _blind_s(self, t_s: float | None) -> float:
        if t_s is None or self._pad_seen_t_s is None:
            return 0.0
        return max(0.0, t_s - self._pad_seen_t_s)

    def _turn_rate(self) -> float:
        """The pad's turn rate (rad/s, from north toward east) from its velocity and its
        acceleration across it."""
        v, a = self._pad_velocity[:2], self._pad_accel
        n2 = float(v @ v)
        if n2 < TURN_MIN_SPEED_MPS**2:  # slow (braking, starting): its noise is no turn
            return 0.0
        return float(v[0] * a[1] - v[1] * a[0]) / n2

    def predicted_pad_local_m(self, t_s: float) -> np.ndarray | None:
        """Where the pad is at ``t_s`` in the autopilot's local frame (north, east): where it
        was last seen, moved on along its last velocity turning at its last turn rate (for as
        long as it had been seen turning, at most a full turn), then straight on, when it
        moves."""
        if self._pad_local_m is None:
            return None
        if self.driven_off and self._pad_velocity is not None:
            dt = self._blind_s(t_s)
            tau = min(dt, DRIVE_OFF_S)  # speeding up this long, then on at that speed
            return self._pad_local_m + _clamp(self._pad_velocity[:2], self.config.
                                              max_ground_speed_mps) * dt + \
                self._drive_off_accel * (0.5 * tau * tau + tau * (dt - tau))
        v0 = self._follow_velocity()
        if v0 is None or self._pad_seen_t_s is None:
            return self._pad_local_m.copy()
        dt, w = self._blind_s(t_s), self._turn_rate()
        turning = min(dt, self._max_turn_rad() / abs(w)) if abs(w) > 1e-6 else 0.0
        if turning > 0:  # the integral of the turning velocity: an arc
            th = w * turning
            arc = np.array([[math.sin(th), math.cos(th) - 1.0],
                            [1.0 - math.cos(th), math.sin(th)]]) @ v0 / w
        else:
            arc = np.zeros(2)
        return self._pad_local_m + arc + _rotate(v0, w * turning) * (dt - turning)

    def follows_pad(self) -> bool:
        """A moving pad is followed along its predicted path (predicted_pad_local_m) when
        lost: for the state machine's hold too."""
        return self._pad_local_m is not None and (
            self.driven_off or self._follow_velocity() is not None)

    def step(self, state: TargetState, telemetry) -> Command:
        c = self.config
        fresh = state.valid and state.stale_s <= c.max_stale_s
        if not fresh:
            self._fixes = 0
            return self.lost_command(state.t_s, None, "target lost: hold and climb", telemetry)
        if state.stale_s == 0.0 and state.t_s != self._last_fix_t_s:
            self._fixes += 1
            self._last_fix_t_s = state.t_s
        p = np.asarray(state.position_ned_m, dtype=float)
        self._remember_pad(state, p, telemetry)
        lp = getattr(telemetry, "local_position", None)
        reason = ""
        pad = self.predicted_pad_local_m(state.t_s)
        if (self.committed or self.deck_committed or self.driven_off) and state.stale_s > 0.0 \
                and lp is not None and pad is not None:
            # a stale fix in the touchdown band: the pad from the autopilot's odometry
            p = np.array([*(pad - np.array([lp.x_m, lp.y_m])), p[2]])
            reason = f"the pad drove off: fix {state.stale_s:.2f} s old, chasing its " \
                "predicted path" if self.driven_off else f"touchdown band: fix " \
                f"{state.stale_s:.2f} s old, on down over where the pad was last seen"
        height = float(p[2]) - c.gear_height_m
        self._last_height_m = height
        error = float(math.hypot(p[0], p[1]))
        if height < c.cut_height_m and error < c.cut_radius_m:
            return Command("disarm", state.t_s, reason=f"motor cut: height {height:.3f} m, "
                           f"{error:.3f} m from the centre")
        dt = 0.0 if self._last_t_s is None else min(0.5, max(0.0, state.t_s - self._last_t_s))
        self._last_t_s = state.t_s
        ff = self._feed_forward(state)
        if ff is not None and self.driven_off and state.stale_s > 0.0:
            ff = np.array([*self._follow_velocity(state.t_s), ff[2]])  # speeding up, unseen
        if c.law == "p":
            v_xy = c.kp * p[:2]
        else:
            v_xy = self._cascade(p[:2], self._vehicle_velocity(state, telemetry, ff), dt)
        v_xy = _clamp(v_xy, c.max_speed_mps)
        if ff is not None:
            accel = self._pad_turn(state)
            if self.driven_off:  # speeding up from a standstill: led by it from the start
                accel = self._pad_accel
            lead = accel * c.ff_lead_s  # where its velocity is heading
            v_xy = _clamp(v_xy + ff[:2] + lead, c.max_ground_speed_mps)
        rel_speed = self._relative_speed(state, ff)
        deck = None if ff is None else self._deck_state(state, p, telemetry)
        if height > c.commit_height_m + 0.1 and not self.deck_committed:
            self.committed = False  # back above the band (a hold climbed)
            if self.driven_off and state.stale_s == 0.0 and rel_speed is not None and \
                    rel_speed < c.rel_speed_mps and error < self.allowed_radius_m(height):
                self.driven_off = False  # over it again and keeping up: down as on any pad
        elif deck is None and height < c.commit_height_m and error < self._commit_radius_m() \
                and (rel_speed is None or rel_speed < c.rel_speed_mps) and not self.driven_off:
            if not self.committed:
                self._commit_pad_v = None if ff is None or self._follow_velocity() is not None \
                    else ff[:2].copy()
                self._commit_t_s = state.t_s
            self.committed = True
        self._track_drive_off(state, ff)
        if not (self.committed or self.deck_committed):
            self._sinking = self.on_surface = False
        if self.driven_off:
            v_down = -self._drive_off_climb(height)
            reason = reason or "the pad drove off under the touchdown: climb and chase it"
        elif deck is not None and not self.committed:
            v_down, reason = self._deck_descent(height, error, rel_speed, deck, ff)
        elif self.committed:
            v_down = c.touchdown_mps
            reason = reason or f"touchdown band: down at {c.touchdown_mps:g} m/s"
        else:
            v_down = self._descent(height, error)
            if rel_speed is not None:
                v_down *= self._keeping_up(height, rel_speed)
                if v_down == 0.0 and error < self.allowed_radius_m(height):
                    reason = f"not keeping up with the pad ({rel_speed:.2f} m/s relative): " \
                        "no descent"
        if (self.committed or self.deck_committed) and self._touching(lp, v_down):
            v_xy, reason = np.array([lp.vx_mps, lp.vy_mps]), _ON_SURFACE
        return Command("velocity", state.t_s,
                       velocity_ned_mps=np.array([v_xy[0], v_xy[1], v_down]),
                       yaw_rate_radps=self._yaw_rate(state, telemetry), reason=reason)

    # --- a moving pad ---

    def _track_drive_off(self, state: TargetState, ff: np.ndarray | None) -> None:
        """A pad committed to as still (its speed under ``moving_mps``) whose fresh velocity
        estimate has since changed by more than ``drive_off_mps`` drives off (or is pushed)
        from under the touchdown: a committed descent would land where it was. The commitment
        ends, and its speeding up since the commit (the filter's velocity lags it) is kept for
        the chase: unseen, the pad is predicted speeding up so."""
        if self._commit_pad_v is None or ff is None or state.stale_s > 0.0 or \
                not (self.committed or self.driven_off):
            return
        change = ff[:2] - self._commit_pad_v
        if self.committed and float(np.hypot(*change)) > self.config.drive_off_mps:
            self.committed, self.driven_off, self._seen_moving = False, True, True
        if self.driven_off:
            self._drive_off_accel = _clamp(change / max(0.1, state.t_s - self._commit_t_s),
                                           DRIVE_OFF_MAX_ACCEL_MPS2)

    def _drive_off_climb(self, height_m: float | None) -> float:
        """The climb after the pad drove off: fast, to ``final_height_m`` (the camera sees
        more of the ground), then level."""
        c = self.config
        return c.max_descent_mps if height_m is None or height_m < c.final_height_m else 0.0

    def _touching(self, lp, down_mps: float) -> bool:
        """Under the committed descent, once the pad has been seen moving: the vehicle sank
        (at half the commanded rate, relative to the pad's own vertical motion) and then
        stopped sinking (under a tenth of it): its feet are on the pad. From then on its
        horizontal command is its own velocity (the surface's): it never steers back over
        the centre while standing on a moving deck. A still pad's landing is left as it was."""
        if lp is None or not self._seen_moving or down_mps <= 0.0:
            return False
        pad_down = 0.0 if self._pad_velocity is None else float(self._pad_velocity[2])
        sink = float(lp.vz_mps) - pad_down
        if sink >= 0.5 * down_mps:
            self._sinking = True
        elif self._sinking and sink < 0.1 * down_mps:
            self.on_surface = True
        return self.on_surface

    def _commit_radius_m(self) -> float:
        """The touchdown band's radius: a moving pad's is wider by ``moving_commit_s`` times
        its speed (a turning truck is followed a little behind; in the blind centimetres its
        path is predicted)."""
        c = self.config
        v = self._follow_velocity()
        return c.commit_radius_m + (0.0 if v is None else c.moving_commit_s * float(np.hypot(*v)))

    def _feed_forward(self, state: TargetState) -> np.ndarray | None:
        """The pad's velocity over ground (3,) when the filter estimates it surely enough."""
        v, sigma = state.pad_velocity_ned_mps, state.pad_velocity_sigma_mps
        if v is None or sigma is None:
            self._pad_velocity = None
            return None
        v = np.asarray(v, dtype=float)
        if not np.all(np.isfinite(v)) or max(float(sigma[0]), float(sigma[1])) > \
                self.config.ff_max_sigma_mps:
            return None
        if state.stale_s == 0.0:
            self._pad_velocity = v.copy()
            self._seen_moving |= float(np.hypot(v[0], v[1])) >= self.config.moving_mps
        return v

    def _pad_turn(self, state: TargetState) -> np.ndarray:
        """The pad's horizontal acceleration (a truck turning, braking): the change of its
        velocity estimate over the last ``accel_window_s``; 0 for a still pad."""
        c = self.config
        v = self._pad_velocity
        if v is None or state.stale_s > 0.0:
            return self._pad_accel
        self._pad_velocities.append((state.t_s, v[:2].copy()))
        while self._pad_velocities[0][0] < state.t_s - c.accel_window_s:
            self._pad_velocities.popleft()
        t0, v0 = self._pad_velocities[0]
        if state.t_s - t0 < 0.5 * c.accel_window_s:
            return self._pad_accel
        self._pad_accel = (v[:2] - v0) / (state.t_s - t0)
        self._track_turning(state.t_s)
        if float(np.hypot(*v[:2])) < c.moving_mps:
            return np.zeros(2)
        return self._pad_accel

    @staticmethod
    def _relative_speed(state: TargetState, ff: np.ndarray | None) -> float | None:
        """The vehicle's horizontal speed relative to the pad (the filter's), when the pad's
        own velocity is known (else the rate is the vehicle's own, not the pad's)."""
        if ff is None:
            return None
        return float(np.hypot(*np.asarray(state.velocity_ned_mps, dtype=float)[:2]))

    def _keeping_up(self, height_m: float, rel_speed_mps: float) -> float:
        """The descent's factor for the relative speed: 1 well under the limit, fading to 0
        at it (the limit widens with the height)."""
        c = self.config
        limit = c.rel_speed_mps + c.rel_speed_slope * max(0.0, height_m)
        return max(0.0, min(1.0, 2.0 * (1.0 - rel_speed_mps / limit)))

    def _deck_state(self, state: TargetState, p: np.ndarray, telemetry):
        """``(deck_down_m, top_down_m, heave_m, sinking)`` of a heaving deck (the pad's
        height over ground from the local position), or None for a pad that does not heave."""
        c = self.config
        lp = getattr(telemetry, "local_position", None)
        if lp is None or state.stale_s > 0.0:
            return self._last_deck if self.deck_committed else None
        dt = 0.0 if lp.time_boot_s is None else max(0.0, min(0.5, lp.time_boot_s - state.t_s))
        raw = float(lp.z_m - lp.vz_mps * dt + p[2])  # the pad's down over ground
        # smoothed over ~0.3 s: a frame's height noise is no heave
        prev = self._deck_down_m
        down = raw if prev is None else prev + 0.1 * (raw - prev)
        self._deck_down_m = down
        self._deck.append((state.t_s, down))
        while self._deck and self._deck[0][0] < state.t_s - c.deck_window_s:
            self._deck.popleft()
        downs = [d for _, d in self._deck]
        heave = 0.5 * (max(downs) - min(downs))
        if heave < c.deck_heave_m:
            self._last_deck = None
            return None
        v = self._pad_velocity
        sinking = v is not None and float(v[2]) >= 0.0
        self._last_deck = (down, min(downs), heave, sinking)
        return self._last_deck

    def _deck_descent(self, height_m: float, error_m: float, rel_speed: float | None, deck,
                      ff: np.ndarray | None) -> tuple[float, str]:
        """A heaving deck: down toward ``deck_wait_m`` above its highest point (riding the
        heave there), then, centred, keeping up, and with the deck just past its top, the
        committed descent at ``deck_touchdown_mps`` relative to the deck."""
        c = self.config
        down, top, heave, sinking = deck
        heave_rate = 0.0 if ff is None else float(ff[2])
        above_top = height_m - (down - top)  # the feet above the deck's highest point
        near_top = down - top < 0.5 * heave
        steady = rel_speed is None or rel_speed < c.rel_speed_mps
        if self.deck_committed and above_top > c.deck_wait_m + 0.5:
            self.deck_committed = False  # a hold climbed it out: wait for the top again
        if not self.deck_committed and above_top <= c.deck_wait_m + 0.1 and sinking and \
                near_top and error_m < self.allowed_radius_m(height_m) and steady:
            self.deck_committed = True
        if self.deck_committed:
            return c.deck_touchdown_mps + max(0.0, heave_rate), \
                f"deck past its top: down at {c.deck_touchdown_mps:g} m/s onto it"
        # ride the heave (the deck's rate as feed-forward), closing on the waiting height
        approach = self._descent(above_top - c.deck_wait_m, error_m) \
            if above_top > c.deck_wait_m else c.kp_z * (above_top - c.deck_wait_m)
        if rel_speed is not None:
            approach *= self._keeping_up(height_m, rel_speed) if approach > 0 else 1.0
        return approach + heave_rate, f"deck heaving {2 * heave:.2f} m: waiting " \
            f"{c.deck_wait_m:g} m above its top for it to pass"

    def _remember_pad(self, state: TargetState, p: np.ndarray, telemetry) -> None:
        """The pad in the local frame: the vehicle's local position carried back to the fix's
        capture time, plus the fix."""
        lp = getattr(telemetry, "local_position", None)
        if lp is None or state.stale_s > 0.0:
            return
        dt = 0.0 if lp.time_boot_s is None else max(0.0, min(0.5, lp.time_boot_s - state.t_s))
        self._pad_local_m = np.array([lp.x_m - lp.vx_mps * dt + p[0],
                                      lp.y_m - lp.vy_mps * dt + p[1]])
        self._pad_seen_t_s = state.t_s

    def _vehicle_velocity(self, state: TargetState, telemetry,
                          pad_velocity: np.ndarray | None = None) -> np.ndarray | None:
        """The inner loop's feedback, the vehicle's velocity relative to the pad: minus the
        filter's rate when it estimates one, else the autopilot's own (LOCAL_POSITION_NED)
        less the pad's velocity (if known); None without either (the inner loop then adds
        nothing: integrating the wanted velocity with no feedback would wind up into a slow
        orbit)."""
        P = np.asarray(state.covariance, dtype=float)
        if P.shape == (6, 6) and max(P[3, 3], P[4, 4]) < VELOCITY_KNOWN_VAR:
            return -np.asarray(state.velocity_ned_mps[:2], dtype=float)
        lp = getattr(telemetry, "local_position", None)
        if lp is not None:
            own = np.array([lp.vx_mps, lp.vy_mps])
            return own if pad_velocity is None else own - pad_velocity[:2]
        return None

    def _cascade(self, e_m: np.ndarray, v_vehicle_mps: np.ndarray | None,
                 dt: float) -> np.ndarray:
        c = self.config
        lim = c.i_limit_mps
        v_want = c.kp_pos * e_m + self._i_pos
        # anti-windup: integrate only near the pad (an approach from metres away would leave
        # the integrator pushing off the pad for many seconds) and while not saturated
        near = float(np.hypot(*e_m)) < c.i_zone_m
        saturated = float(np.hypot(*v_want)) >= c.max_speed_mps
        if near and not saturated:
            self._i_pos = np.clip(self._i_pos + c.ki_pos * e_m * dt, -lim, lim)
        v_want = c.kp_pos * e_m + self._i_pos
        e_v = np.zeros(2) if v_vehicle_mps is None else v_want - v_vehicle_mps
        out = v_want + c.kp_vel * e_v + self._i_vel
        if near and float(np.hypot(*out)) < c.max_speed_mps:
            self._i_vel = np.clip(self._i_vel + c.ki_vel * e_v * dt, -lim, lim)
        return v_want + c.kp_vel * e_v + self._i_vel

    def allowed_radius_m(self, height_m: float) -> float:
        c = self.config
        return c.cone_radius_m + c.cone_slope * max(0.0, height_m)

    def _descent(self, height_m: float, error_m: float) -> float:
        """Down speed: proportional to the height (slower near the ground), only inside the
        cone, fading toward its edge."""
        c = self.config
        radius = self.allowed_radius_m(height_m)
        if error_m >= radius:
            return 0.0
        speed = min(c.max_descent_mps, max(c.min_descent_mps, c.kp_z * height_m))
        return speed * min(1.0, 2.0 * (1.0 - error_m / radius))

    def _yaw_rate(self, state: TargetState, telemetry) -> float:
        c = self.config
        attitude = getattr(telemetry, "attitude", None)
        if state.yaw_pad_rad is None or attitude is None:
            return 0.0
        error = wrap_pi(state.yaw_pad_rad - attitude.yaw_rad)
        limit = math.radians(c.max_yaw_rate_dps)
        return float(min(limit, max(-limit, c.k_yaw * error)))
