"""The landing's state machine (pure: observations in, events and actions out).

search -> approach -> descend -> final -> landed -> disarmed, with ``hold`` (a climb and a
retry after the target, the camera or the estimate failed above the final height), ``link_lost``
(nothing can be sent: ArduPilot's LAND and failsafes carry on), and two ends: ``released`` (the
pilot took over, or vl gave up holding) and ``disarmed``. Each transition is an Event with its
reason. The runner turns actions into MAVLink and feeds back what the vehicle reports.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from vlcli.land.events import Event
from vlcli.mavlink.modes import GUIDED, LAND, mode_name

HANDOVER = "handover"  # before vl has control: preflight, the take-off or the pilot's hand-over
SEARCH, APPROACH, DESCEND, FINAL = "search", "approach", "descend", "final"
HOLD, LINK_LOST, LANDED, DISARMED, RELEASED = "hold", "link_lost", "landed", "disarmed", "released"
TERMINAL = (DISARMED, RELEASED)
LANDING_MODES = (LAND,)  # vl's own mode changes: LAND, and GUIDED for a hold


@dataclass(frozen=True)
class Limits:
    target_lost_s: float = 1.5  # no fix this long above final_height_m: hold and retry
    camera_stall_s: float = 1.0  # no frame this long: the same
    link_lost_s: float = 2.0
    final_height_m: float = 1.0  # below this a loss does not stop the descent
    over_target_m: float = 0.3  # approach -> descend once the pad is this close horizontally
    diverging_sigma_m: float = 2.0  # a horizontal sigma above this is a diverging estimate
    max_retries: int = 4  # as ArduPilot's PLND_RET_MAX
    climb_m: float = 1.0  # a hold climbs this much (never above max_hold_height_m)
    max_hold_height_m: float = 10.0
    hold_timeout_s: float = 20.0  # a hold without re-acquiring the target gives up
    min_hold_s: float = 2.0  # a hold lasts at least this long before a retry
    search_timeout_s: float = 60.0
    # no target this long in search: climb climb_m to widen the camera's view, again after each
    # further search_climb_s, up to search_height_m (PX4's own precision landing climbs to
    # PLD_SRCH_ALT to search); only where vl flies the hold on its own setpoints
    search_climb_s: float = 3.0
    search_height_m: float = 10.0
    mode_change_s: float = 2.0  # the autopilot has this long to enter a commanded mode
    # a moving pad: faster than this (what the vehicle can follow: its maximum horizontal
    # speed less a margin for the wind) for too_fast_s, vl gives up; with the servo a loss of
    # a pad last seen moving (Observation.pad_moving) climbs and searches along its path
    # below 1 m too, and below moving_final_height_m the servo keeps descending along it
    max_pad_speed_mps: float = math.inf
    max_pad_speed_why: str = ""  # where the limit comes from, for the reason
    too_fast_s: float = 1.0
    moving_final_height_m: float = 0.5  # a moving pad lost below this: on down along its path


@dataclass(frozen=True)
class Observation:
    t_s: float
    mode: int | None
    armed: bool
    on_ground: bool
    height_m: float | None  # above the pad (vision, rangefinder or local position)
    horizontal_error_m: float | None  # None without a fresh target
    target_age_s: float  # since the last accepted fix
    camera_age_s: float  # since the last frame
    link_age_s: float  # since the last message from the vehicle
    locked: bool  # the controller's lock on the target
    sigma_m: float | None = None
    rc_override: bool = False
    pad_speed_mps: float | None = None  # the pad's over ground, when the filter estimates it
    # the pad was last seen moving (faster than the controller's moving_mps, vlcli.land's
    # PAD_MOVING_MPS by default), or drove off from under the servo's touchdown: the runner's
    pad_moving: bool = False


@dataclass(frozen=True)
class Action:
    kind: str  # "set_mode" | "hold" | "send_targets" | "stop_targets"
    mode: int | None = None
    climb_m: float = 0.0


@dataclass
class Machine:
    engage: str = "land"  # "land": vl switches to LAND once locked; "auto": the pilot does
    landing_mode: int = LAND  # the mode vl lands in: LAND (precland), GUIDED (servo)
    velocity: bool = False  # vl flies the landing itself (servo) in landing_mode
    hold_mode: int = GUIDED  # a hold after a loss (vlcli.land.autopilot)
    land_mode: int = LAND  # the autopilot's plain landing
    giveup_mode: int = GUIDED  # where vl leaves the vehicle holding when it gives up
    autopilot: int = 3  # for the mode names (MAV_AUTOPILOT_*)
    hold_climbs: bool = True  # the hold is flown on vl's position target (PX4's Hold: not)
    search_mode: int | None = GUIDED  # a search climbs here on vl's setpoints (None: it waits)
    motors_cut: bool = False  # the servo's cut was sent (a forced disarm)
    limits: Limits = field(default_factory=Limits)
    state: str = HANDOVER
    retries: int = 0
    events: list[Event] = field(default_factory=list)
    _expected_mode: int | None = None  # the mode vl asked for (or found at hand-over)
    commanded_modes: set[int] = field(default_factory=set)  # every mode vl asked for
    _mode_deadline_s: float = -math.inf
    _entered_s: float = 0.0
    _before_link_loss: str | None = None
    _was_airborne: bool = False
    _diverging_since_s: float | None = None
    _regained_s: float = -math.inf
    _search_step_s: float = 0.0  # when search last climbed (or began)
    _told_to_land: bool = False  # --engage auto: the pilot was told to switch to LAND
    _too_fast_since_s: float | None = None

    def start(self, t_s: float, mode: int | None, reason: str) -> list[Event]:
        self._expected_mode = mode
        self._entered_s = t_s
        return self._go(t_s, SEARCH, reason)

    @property
    def in_control(self) -> bool:
        return self.state not in TERMINAL

    def _name(self, mode: int) -> str:
        return mode_name(mode, self.autopilot)

    @property
    def _autoland_modes(self) -> tuple[int, ...]:
        """Modes in which the autopilot lands by itself."""
        return (self.land_mode,) + (() if self.velocity else (self.landing_mode,))

    @property
    def flies_velocity(self) -> bool:
        """vl's velocity setpoints are what the vehicle flies now (servo)."""
        return self.state in (APPROACH, DESCEND, FINAL) and \
            self.velocity and self._expected_mode == self.landing_mode

    @property
    def sends_targets(self) -> bool:
        return self.state not in TERMINAL + (LINK_LOST,)

    def _go(self, t_s: float, state: str, reason: str, kind: str = "state", **data) -> list:
        previous, self.state = self.state, state
        self._entered_s = t_s
        event = Event(t_s, kind, reason, state=state, previous=previous, data=data)
        self.events.append(event)
        return [event]

    def _command_mode(self, t_s: float, mode: int) -> Action:
        self._expected_mode = mode
        self.commanded_modes.add(mode)
        self._mode_deadline_s = t_s + self.limits.mode_change_s
        return Action("set_mode", mode)

    def step(self, o: Observation) -> tuple[list[Event], list[Action]]:
        if not self.in_control:
            return [], []
        L = self.limits
        events: list[Event] = []
        actions: list[Action] = []
        if not o.on_ground:
            self._was_airborne = True

        # The link: without it nothing can be sent or known.
        if self.state == LINK_LOST:
            if o.link_age_s < L.link_lost_s:
                back = self._before_link_loss or SEARCH
                if o.mode in self._autoland_modes and self._expected_mode != o.mode and \
                        back not in (SEARCH,):
                    # the autopilot kept landing while vl could not reach it: go along with it
                    self._expected_mode = o.mode
                    back = DESCEND if back == HOLD else back
                    actions.append(Action("resync"))
                self._regained_s = o.t_s
                events += self._go(o.t_s, back, "link regained: vl resumes in "
                                   f"{self._name(o.mode) if o.mode is not None else '?'}")
            else:
                return events, actions
        elif o.link_age_s >= L.link_lost_s:
            self._before_link_loss = self.state
            events += self._go(o.t_s, LINK_LOST, f"link lost: nothing heard for "
                               f"{o.link_age_s:.1f} s; the autopilot's LAND and failsafes carry "
                               "on, vl sends nothing until it hears the vehicle", kind="abort")
            return events, actions

        # The pilot: a mode vl did not choose, or the sticks, end vl's control at once.
        if o.rc_override:
            events += self._go(o.t_s, RELEASED, "pilot's RC input: vl's control ends; nothing "
                               "more is sent", kind="abort")
            return events, actions
        if self._expected_mode is not None and o.mode is not None and \
                o.mode != self._expected_mode and self.engage == "land":
            if o.t_s > self._mode_deadline_s:
                if self.state in (LANDED,) or not o.armed:
                    pass  # the autopilot leaves LAND itself once disarmed
                else:
                    events += self._go(o.t_s, RELEASED, f"mode changed to {self._name(o.mode)} "
                                       "(not by vl): vl's control ends; nothing more is sent",
                                       kind="abort")
                    return events, actions

        # The ground.
        if self.state != LANDED and self._was_airborne and o.on_ground:
            events += self._go(o.t_s, LANDED, "touchdown: the autopilot reports landed")
            if self.velocity and o.armed and not self.motors_cut:
                # vl's own landing ends in LAND, which disarms on the ground by itself
                actions.append(self._command_mode(o.t_s, self.land_mode))
        if self.state == LANDED:
            if not o.armed:
                events += self._go(o.t_s, DISARMED, "disarmed after landing")
            return events, actions

        landing = o.mode in self._autoland_modes
        fix_ok = o.horizontal_error_m is not None and o.target_age_s < L.target_lost_s
        too_fast = self._too_fast(o)
        if too_fast is not None and self.state in (SEARCH, APPROACH, DESCEND, FINAL, HOLD):
            events += self._give_up(o, too_fast, actions)
            return events, actions
        problem = None
        if o.link_age_s >= 0.5 * L.camera_stall_s:
            pass  # a quiet link silences a sim camera too: the link's verdict comes first
        elif o.camera_age_s >= L.camera_stall_s and o.t_s - self._regained_s >= L.camera_stall_s:
            problem = f"camera stalled: no frame for {o.camera_age_s:.1f} s"
        elif o.target_age_s >= L.target_lost_s and o.t_s - self._regained_s >= L.target_lost_s:
            problem = f"target lost for {o.target_age_s:.1f} s" if \
                math.isfinite(o.target_age_s) else "no target seen"
        elif self._diverging(o):
            problem = f"estimate diverging: sigma {o.sigma_m:.2f} m for {L.target_lost_s:g} s"

        if self.state == SEARCH:
            if o.locked and fix_ok:
                if self.engage == "land":
                    actions.append(self._command_mode(o.t_s, self.landing_mode))
                    events += self._go(o.t_s, APPROACH,
                                       f"target locked: {self._name(self.landing_mode)}")
                elif landing:
                    events += self._go(o.t_s, APPROACH, "target locked and the pilot chose LAND")
                elif not self._told_to_land:
                    self._told_to_land = True
                    events.append(Event(o.t_s, "info", "target locked: switch to "
                                        f"{self._name(self.landing_mode)} to land (--engage "
                                        "auto: vl never changes the mode)"))
            elif o.t_s - self._entered_s > L.search_timeout_s:
                seen = "no target seen" if not math.isfinite(o.target_age_s) else \
                    f"target not seen again (last {o.target_age_s:.0f} s ago)"
                events += self._give_up(o, f"{seen} in {L.search_timeout_s:g} s of searching",
                                        actions)
            else:
                events += self._search_climb(o, actions)
            return events, actions

        if self.state == HOLD:
            if o.locked and fix_ok and problem is None and \
                    o.t_s - self._entered_s >= L.min_hold_s:
                actions.append(self._command_mode(o.t_s, self.landing_mode))
                events += self._go(o.t_s, APPROACH, f"target re-acquired: "
                                   f"{self._name(self.landing_mode)} (retry "
                                   f"{self.retries} of {L.max_retries})")
            elif o.t_s - self._entered_s > L.hold_timeout_s:
                events += self._give_up(o, f"target not re-acquired within "
                                        f"{L.hold_timeout_s:g} s", actions)
            return events, actions

        # approach, descend, final
        low = o.height_m is not None and o.height_m < L.final_height_m
        moving = o.pad_moving and self.velocity
        if problem is not None and moving and o.height_m is not None and \
                o.height_m < L.moving_final_height_m:
            # a moving pad lost in the last half metre: vl's servo keeps descending along its
            # predicted path (the autopilot's LAND would come down where it was, not where it is)
            if self.state != FINAL:
                events += self._go(o.t_s, FINAL, f"{problem} below {L.moving_final_height_m:g} "
                                   "m: vl keeps descending along the moving pad's predicted "
                                   "path")
            return events, actions
        if problem is not None and (not low or moving):
            # a moving pad lost higher up is searched for along its predicted path, as above
            if self.engage == "auto":
                return events, actions  # the pilot flies; the autopilot times the target out
            if self.retries >= L.max_retries:
                events += self._give_up(o, f"{problem} after {self.retries} retries", actions)
                return events, actions
            self.retries += 1
            climb = max(0.0, min(L.climb_m, L.max_hold_height_m - (o.height_m or 0.0))) \
                if self.hold_climbs else 0.0
            actions.append(self._command_mode(o.t_s, self.hold_mode))
            actions.append(Action("hold", climb_m=climb))
            events += self._go(o.t_s, HOLD, f"{problem} at {o.height_m or float('nan'):.1f} m: "
                               f"climb {climb:.1f} m and hold, retry {self.retries} of "
                               f"{L.max_retries}", kind="abort")
            return events, actions
        if problem is not None and low and (self.state != FINAL or (
                self.velocity and self._expected_mode != self.land_mode)):
            if self.velocity:
                actions.append(self._command_mode(o.t_s, self.land_mode))
            events += self._go(o.t_s, FINAL, f"{problem} below {L.final_height_m:g} m: the "
                               "autopilot lands straight down" + (
                                   " (LAND)" if self.velocity else ""))
            return events, actions
        if self.state == APPROACH and fix_ok and o.horizontal_error_m < L.over_target_m:
            events += self._go(o.t_s, DESCEND, f"over the pad ({o.horizontal_error_m:.2f} m)")
        if self.state in (APPROACH, DESCEND) and low:
            events += self._go(o.t_s, FINAL, f"below {L.final_height_m:g} m: final descent")
        return events, actions

    def _search_climb(self, o: Observation, actions: list[Action]) -> list[Event]:
        """Nothing seen for a while: climb a step, so the camera sees more of the ground."""
        L = self.limits
        if self.engage != "land" or self.search_mode is None or o.height_m is None or \
                o.target_age_s < L.search_climb_s or \
                o.t_s - max(self._entered_s, self._search_step_s) < L.search_climb_s:
            return []
        climb = min(L.climb_m, L.search_height_m - o.height_m)
        if climb <= 0.05:
            return []
        self._search_step_s = o.t_s
        if o.mode != self.search_mode:
            actions.append(self._command_mode(o.t_s, self.search_mode))
        actions.append(Action("hold", climb_m=climb))
        event = Event(o.t_s, "info", f"{self._search_words(o)}: climbing {climb:.1f} m to see "
                      f"more of the ground (up to {L.search_height_m:g} m)",
                      data={"climb_m": round(climb, 2)})
        self.events.append(event)
        return [event]

    def _search_words(self, o: Observation) -> str:
        """``no target seen yet (searching 3 s at 8.0 m)`` or ``target last seen 4 s ago
        (searching 12 s at 9.0 m)``: what the search has found, in plain words."""
        searching = f"searching {o.t_s - self._entered_s:.0f} s at {o.height_m:.1f} m"
        if not math.isfinite(o.target_age_s):
            return f"no target seen yet ({searching})"
        return f"target last seen {o.target_age_s:.0f} s ago ({searching})"

    def _too_fast(self, o: Observation) -> str | None:
        """Why the landing cannot go on when the pad has moved faster than the vehicle can
        follow for ``too_fast_s`` (one noisy estimate is not enough); None otherwise."""
        L = self.limits
        if o.pad_speed_mps is None:
            return None
        if o.pad_speed_mps <= L.max_pad_speed_mps:
            self._too_fast_since_s = None
            return None
        if self._too_fast_since_s is None:
            self._too_fast_since_s = o.t_s
        if o.t_s - self._too_fast_since_s < L.too_fast_s:
            return None
        return (f"the pad moves at {o.pad_speed_mps:.1f} m/s, faster than the vehicle can "
                f"follow ({L.max_pad_speed_mps:.1f} m/s"
                + (f": {L.max_pad_speed_why}" if L.max_pad_speed_why else "") + ")")

    def _diverging(self, o: Observation) -> bool:
        """A sigma above the limit on every fix for ``target_lost_s`` (one uncertain frame, a
        single far marker, is not a divergence)."""
        if o.sigma_m is None or o.sigma_m <= self.limits.diverging_sigma_m:
            self._diverging_since_s = None
            return False
        if self._diverging_since_s is None:
            self._diverging_since_s = o.t_s
        return o.t_s - self._diverging_since_s >= self.limits.target_lost_s

    def _give_up(self, o: Observation, why: str, actions: list[Action]) -> list[Event]:
        if self.engage != "land":
            return self._go(o.t_s, RELEASED, f"{why}: vl stops; the pilot flies", kind="abort")
        if o.mode != self.giveup_mode:
            actions.append(self._command_mode(o.t_s, self.giveup_mode))
        actions.append(Action("hold", climb_m=0.0))
        return self._go(o.t_s, RELEASED, f"{why}: holding position in "
                        f"{self._name(self.giveup_mode)}; the pilot takes over", kind="abort")
