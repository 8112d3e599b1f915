"""PX4's precision landing mode (navigator/precland.cpp, AUTO.PRECLAND), as a pure state
machine: the landing target's absolute position in the local frame (``landing_target_pose``,
from LANDING_TARGET in MAV_FRAME_LOCAL_NED or the IR-LOCK path) in, the position setpoint
(a position, or a landing at a horizontal position) out.

Start -> HorizontalApproach (fly to the target at the current height) -> DescendAboveTarget
(after being within PLD_HACC_RAD on each axis for 2 s) -> FinalApproach (below PLD_FAPPR_ALT);
a target older than PLD_BTOUT is lost: hold, Start again, then Search (climb to PLD_SRCH_ALT for
PLD_SRCH_TOUT) and Fallback (a plain landing where the vehicle is).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

STATE_TIMEOUT_S = 10.0  # any state, horizontal approach in practice
REACHED_HOLD_S = 2.0
SEARCH_SETTLE_S = 1.0
ACCEPTANCE_RADIUS_M = 2.0  # NAV_ACC_RAD, multicopter

START, HORIZONTAL_APPROACH, DESCEND_ABOVE_TARGET, FINAL_APPROACH, SEARCH, FALLBACK, DONE = (
    "start", "horizontal approach", "descend above target", "final approach", "search",
    "fallback", "done")


@dataclass
class TargetPose:
    t_s: float  # when it was measured
    ned_m: np.ndarray  # x_abs, y_abs, z_abs


class Px4PrecLand:
    """``PrecLand``; ``say(text, severity)`` reports what PX4 logs (PX4_WARN / PX4_INFO)."""

    def __init__(self, params, say):
        self.p = params  # vlcli.sim.px4.Px4Params
        self.say = say
        self.target: TargetPose | None = None
        self._updated = False
        self.state = DONE
        self.history: list[tuple[float, str]] = []

    def on_target(self, pose: TargetPose) -> None:
        self.target = pose
        self._updated = True

    # --- on_activation / on_active ---

    def activate(self, t_s: float, nav_p: np.ndarray, acceptance_m: float = ACCEPTANCE_RADIUS_M):
        self.search_cnt = 0
        self.acceptance_m = acceptance_m
        self.sp = np.array(nav_p, dtype=float)  # the current setpoint: where it was
        self.sp_land = False
        self.approach_z = float(nav_p[2])
        self.point_reached_s: float | None = None
        self.target_acquired_s: float | None = None
        self._slew_t: float | None = None
        self._slew_prev = self._slew_prev2 = np.zeros(2)
        self.state_start_s = t_s
        self.state = START
        if not self._to_start(t_s):
            self._to_fallback(t_s, nav_p)

    def run(self, t_s: float, nav_p: np.ndarray, nav_v: np.ndarray, landed: bool):
        """One navigator cycle: returns ("position", x, y, z) or ("land", x, y)."""
        self.t_s, self.nav_p, self.nav_v = t_s, np.asarray(nav_p, dtype=float), nav_v
        self.valid = self.target is not None and t_s - self.target.t_s <= self.p.pld_btout_s
        if landed:
            self._set(DONE, t_s)
        handler = {START: self._run_start, HORIZONTAL_APPROACH: self._run_horizontal,
                   DESCEND_ABOVE_TARGET: self._run_descend, SEARCH: self._run_search}.get(
            self.state)
        if handler is not None:
            handler(t_s)
        self._updated = False
        if self.sp_land:
            return ("land", float(self.sp[0]), float(self.sp[1]))
        return ("position", float(self.sp[0]), float(self.sp[1]), float(self.sp[2]))

    def _set(self, state: str, t_s: float) -> None:
        self.state, self.state_start_s = state, t_s
        self.history.append((t_s, state))

    def _hold_here(self) -> None:
        self.sp = self.nav_p.copy()
        self.sp_land = False

    # --- the states ---

    def _run_start(self, t_s: float) -> None:
        if self._to_horizontal(t_s):
            return
        if math.hypot(*(self.sp[:2] - self.nav_p[:2])) < self.acceptance_m:
            if self.point_reached_s is None:
                self.point_reached_s = t_s
            if self.p.pld_srch_tout_s > 0:
                if t_s - self.point_reached_s > REACHED_HOLD_S:
                    self._to_search(t_s)
            else:
                self._to_fallback(t_s, self.nav_p)

    def _run_horizontal(self, t_s: float) -> None:
        if not self._cond_horizontal():
            self.say("Lost landing target while landing (horizontal approach).", 4)
            self._hold_here()
            if not self._to_start(t_s):
                self._to_fallback(t_s, self.nav_p)
            return
        if self._cond_descend():
            if self.point_reached_s is None:
                self.point_reached_s = t_s
            if t_s - self.point_reached_s > REACHED_HOLD_S and self._to_descend(t_s):
                return
        if t_s - self.state_start_s > STATE_TIMEOUT_S:
            self.say("Precision landing took too long during horizontal approach phase.", 3)
            self._to_fallback(t_s, self.nav_p)
            return
        x, y = self._slewrate(float(self.target.ned_m[0]), float(self.target.ned_m[1]), t_s)
        self.sp = np.array([x, y, self.approach_z])
        self.sp_land = False

    def _run_descend(self, t_s: float) -> None:
        if not self._cond_descend():
            if not self._to_final(t_s):
                self.say("Lost landing target while landing (descending).", 4)
                self._hold_here()
                if not self._to_start(t_s):
                    self._to_fallback(t_s, self.nav_p)
            return
        self.sp = np.array([self.target.ned_m[0], self.target.ned_m[1], self.nav_p[2]])
        self.sp_land = True

    def _run_search(self, t_s: float) -> None:
        if self._cond_horizontal():
            if self.target_acquired_s is None:
                self.target_acquired_s = t_s  # stop climbing, with a metre's margin
                self.sp[2] = max(self.nav_p[2] - 1.0, self.sp[2])
        if self.target_acquired_s is not None and t_s - self.target_acquired_s > \
                SEARCH_SETTLE_S and self._to_horizontal(t_s):
            return
        if t_s - self.state_start_s > self.p.pld_srch_tout_s:
            self.say("Search timed out", 4)
            self._to_fallback(t_s, self.nav_p)

    # --- switching (switch_to_state_*) ---

    def _to_start(self, t_s: float) -> bool:
        if self.search_cnt > self.p.pld_max_srch:  # check_state_conditions(Start)
            return False
        self.sp_land = False
        self.search_cnt += 1
        self.point_reached_s = None
        self._set(START, t_s)
        return True

    def _to_horizontal(self, t_s: float) -> bool:
        if not self._cond_horizontal():
            return False
        self.approach_z = float(self.nav_p[2])
        self.point_reached_s = None
        self._set(HORIZONTAL_APPROACH, t_s)
        return True

    def _to_descend(self, t_s: float) -> bool:
        if not self._cond_descend():
            return False
        self._set(DESCEND_ABOVE_TARGET, t_s)
        return True

    def _to_final(self, t_s: float) -> bool:
        if not self._cond_final():
            return False
        self._set(FINAL_APPROACH, t_s)
        return True

    def _to_search(self, t_s: float) -> None:
        self.say("Climbing to search altitude.", 6)
        self.sp[2] = -self.p.pld_srch_alt_m  # the local origin's altitude + PLD_SRCH_ALT
        self.sp_land = False
        self.target_acquired_s = None
        self._set(SEARCH, t_s)

    def _to_fallback(self, t_s: float, nav_p: np.ndarray) -> None:
        self.say("Falling back to normal land.", 4)
        self.sp = np.array(nav_p, dtype=float)
        self.sp_land = True
        self._set(FALLBACK, t_s)

    # --- check_state_conditions ---

    def _within_hacc(self) -> bool:
        r = self.p.pld_hacc_rad_m
        d = self.target.ned_m[:2] - self.nav_p[:2]
        return abs(d[0]) < r and abs(d[1]) < r

    def _cond_horizontal(self) -> bool:
        if self.target is None:
            return False
        if self.state == HORIZONTAL_APPROACH:
            # seen during the approach: keep going to where it was; there and not seen: lost
            return self.valid if self._within_hacc() else True
        return self._updated and self.valid

    def _cond_descend(self) -> bool:
        if self.target is None:
            return False
        if self.state == DESCEND_ABOVE_TARGET:
            if self._cond_final():
                return self.t_s - self.target.t_s < 0.5
            return self.valid
        return self._updated and self._within_hacc()

    def _cond_final(self) -> bool:
        return self.valid and (self.target.ned_m[2] - self.nav_p[2]) < self.p.pld_fappr_alt_m

    def _slewrate(self, x: float, y: float, t_s: float) -> tuple[float, float]:
        """PrecLand::slewrate: the setpoint moves within MPC_XY_CRUISE and MPC_ACC_HOR."""
        cur = np.array([x, y])
        if self._slew_t is None:
            dt = 0.05
            self._slew_prev = self.sp[:2].copy()
            self._slew_prev2 = self._slew_prev - self.nav_v[:2] * dt
        else:
            dt = t_s - self._slew_t
            if dt <= 0:
                return float(self._slew_prev[0]), float(self._slew_prev[1])
        self._slew_t = t_s
        vmax, amax = self.p.mpc_xy_cruise_mps, self.p.mpc_acc_hor_mps2
        vel = (cur - self._slew_prev) / dt
        if np.linalg.norm(vel) > vmax:
            cur = self._slew_prev + vel / np.linalg.norm(vel) * vmax * dt
        acc = (cur - 2 * self._slew_prev + self._slew_prev2) / (dt * dt)
        if np.linalg.norm(acc) > amax:
            cur = 2 * self._slew_prev - self._slew_prev2 + acc / np.linalg.norm(acc) * amax * dt * dt
        stop = math.sqrt(amax * np.linalg.norm(self._slew_prev - np.array([x, y])))
        vel = (cur - self._slew_prev) / dt
        if np.linalg.norm(vel) > stop:
            cur = self._slew_prev + (vel / np.linalg.norm(vel) * stop * dt if stop > 0 else 0)
        self._slew_prev2, self._slew_prev = self._slew_prev, cur
        return float(cur[0]), float(cur[1])
