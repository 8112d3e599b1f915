"""The landing run against one Link: preflight, hand-over, the loop, the result.

Preflight (before anything flies; each failure is one InputError line, exit 2): the
autopilot's precision-landing parameters, a first camera frame of the camera model's size, the
EKF's absolute position. Then either the pilot hands over (armed and airborne), or, only when
told (``arm``/``takeoff_m``), vl arms in GUIDED and takes off. The loop runs every frame through
the pipeline and the controller, sends what the controller asks while the state machine says
vl is in control, and reports everything through the sinks.
"""

from __future__ import annotations

import math
import statistics
import time
from dataclasses import dataclass, field, replace

import numpy as np

from vlcli.errors import InputError, VlError
from vlcli.land import machine as sm
from vlcli.land.clock import wait_until
from vlcli.land.events import Event, Status
from vlcli.land.params import read_params
from vlcli.land.precland import PARAMS, check_params, lag_advice
from vlcli.mavlink.dialect import mavlink
from vlcli.mavlink.modes import GUIDED, mode_name

mav = mavlink()

EKF_POS_HORIZ_ABS = 16  # EKF_STATUS_REPORT flag: an absolute horizontal position
STREAMS_HZ = {"ATTITUDE": 50.0, "LOCAL_POSITION_NED": 20.0, "DISTANCE_SENSOR": 20.0,
              "EXTENDED_SYS_STATE": 5.0, "SYS_STATUS": 1.0, "GLOBAL_POSITION_INT": 5.0,
              "EKF_STATUS_REPORT": 2.0, "RC_CHANNELS": 5.0}
RC_OVERRIDE_US = 100  # a stick this far from where it was at hand-over is the pilot flying


@dataclass(frozen=True)
class LandOptions:
    engage: str = "land"
    arm: bool = False  # arm and take off (only when told so)
    takeoff_m: float | None = None
    limits: sm.Limits = field(default_factory=sm.Limits)
    pipeline_charge_s: float = 0.01  # lockstep: the pipeline's modelled time per frame
    camera_timeout_s: float = 15.0
    ekf_timeout_s: float = 60.0
    handover_timeout_s: float | None = None  # None: wait for the pilot as long as it takes
    max_duration_s: float = 600.0
    status_hz: float = 5.0
    check_params: bool = True


@dataclass
class RunResult:
    state: str
    landed: bool
    frames: int = 0
    fixes: int = 0
    targets_sent: int = 0
    latency_s: list[float] = field(default_factory=list)  # capture -> LANDING_TARGET
    compute_s: list[float] = field(default_factory=list)  # pipeline wall time per frame
    start_t_s: float = 0.0
    end_t_s: float = 0.0
    events: list[Event] = field(default_factory=list)
    lag_s: float | None = None

    @property
    def latency_ms_median(self) -> float | None:
        return statistics.median(self.latency_s) * 1000 if self.latency_s else None

    @property
    def compute_ms_median(self) -> float | None:
        return statistics.median(self.compute_s) * 1000 if self.compute_s else None


class Runner:
    def __init__(self, link, camera, pipeline, controller, clock, sinks, options: LandOptions,
                 *, device: str = "", source: str = ""):
        self.link = link
        self.camera = camera  # polling (vlcli.land.sources)
        self.pipeline = pipeline
        self.controller = controller
        self.clock = clock
        self.sinks = sinks
        self.opt = options
        self.device = device
        self.source = source
        self.machine = sm.Machine(engage=options.engage, limits=options.limits)
        self.result = RunResult(state="connect", landed=False)
        self._last_frame_clock_s: float | None = None
        self._last_fix_vehicle_s: float | None = None
        self._last_rx_mark = None
        self._last_heard_s = 0.0
        self._hold_target = None
        self._hold_sent_s = -math.inf
        self._mode_sent: tuple[int, float] | None = None
        self._rc_baseline = None
        self._last_status_s = -math.inf
        self._last_event = None
        self._first_frame = None

    # --- reporting ---

    def _event(self, kind: str, reason: str, **data) -> None:
        self._emit(Event(self._vehicle_now(), kind, reason, data=data))

    def _emit(self, event: Event) -> None:
        self.result.events.append(event)
        self._last_event = event.reason
        self.sinks.event(event)

    def _vehicle_now(self) -> float:
        tel = self.link.telemetry()
        if tel.vehicle_time_s is None:
            return 0.0
        if self.clock.lockstep:
            return self.clock.now_s()
        fitted = self.link.vehicle_time_s()
        if fitted is not None:
            return fitted
        return tel.vehicle_time_s + max(0.0, time.monotonic() - (tel.last_message_t_s or 0))

    # --- preflight ---

    def preflight(self) -> None:
        link = self.link
        self.result.start_t_s = self._vehicle_now()
        self._emit(Event(self._vehicle_now(), "state", f"connected to system "
                         f"{link.target_system} on {self.device or link.spec}", state="connect"))
        link.request_streams(STREAMS_HZ)
        if self.opt.check_params:
            params = read_params(link, self.clock, PARAMS)
            report = check_params(params, self.device)
            self.result.lag_s = report.lag_s
            for note in report.notes:
                self._event("info", note)
        got = wait_until(self.clock, self._try_first_frame, self.opt.camera_timeout_s)
        if not got:
            err = getattr(self.camera, "error", None)
            why = f" ({err})" if err else ""
            raise InputError(f"no frame from the camera within {self.opt.camera_timeout_s:g} s"
                             f"{why}", field=f"--source {self.source}")
        self.pipeline.check_frame_size(self._first_frame, self.source)
        self._event("info", "camera ok: {}x{} px".format(*self._first_frame.image.shape[1::-1]))
        if not self._ekf_ok():
            self._event("info", "waiting for the EKF's absolute position")
            if not wait_until(self.clock, self._ekf_ok, self.opt.ekf_timeout_s):
                raise VlError(f"the autopilot's EKF reported no absolute position within "
                              f"{self.opt.ekf_timeout_s:g} s (GPS fix? EKF origin set?); "
                              "LAND needs one")

    def _try_first_frame(self) -> bool:
        frame = self.camera.poll()
        if frame is not None:
            self._first_frame = frame
            self._last_frame_clock_s = self.clock.now_s()
        return frame is not None

    def _ekf_ok(self) -> bool:
        got = self.link.last("EKF_STATUS_REPORT")
        return got is not None and bool(got.msg.flags & EKF_POS_HORIZ_ABS)

    # --- hand-over ---

    def takeoff(self) -> None:
        link, tel = self.link, self.link.telemetry
        alt = float(self.opt.takeoff_m)
        self._event("info", f"arming in GUIDED and taking off to {alt:g} m (asked to)")
        self._set_mode_blocking(GUIDED)
        link.arm(wait_s=None)
        if not wait_until(self.clock, lambda: tel().armed, 5.0):
            raise VlError("the autopilot refused to arm" + self._last_statustext())
        link.takeoff(alt, wait_s=None)
        home_d = tel().local_position.z_m if tel().local_position else 0.0

        def up() -> bool:
            self._guard_pilot(GUIDED)
            lp = tel().local_position
            return lp is not None and home_d - lp.z_m >= alt - 0.3

        if not wait_until(self.clock, up, 30.0 + alt):
            raise VlError(f"the vehicle did not reach {alt:g} m" + self._last_statustext())

    def _guard_pilot(self, expected: int) -> None:
        mode = self.link.telemetry().mode
        hb = self.link.telemetry().heartbeat
        if hb is not None and hb.custom_mode != expected:
            raise VlError(f"mode changed to {mode} during takeoff (not by vl): vl stops")

    def _set_mode_blocking(self, mode: int) -> None:
        self.link.set_mode(mode, wait_s=None)
        ok = wait_until(self.clock, lambda: self._mode() == mode, 3.0)
        if not ok:
            self.link.set_mode(mode, wait_s=None)
            if not wait_until(self.clock, lambda: self._mode() == mode, 3.0):
                raise VlError(f"the autopilot did not enter {mode_name(mode)}"
                              + self._last_statustext())

    def _mode(self) -> int | None:
        hb = self.link.telemetry().heartbeat
        return None if hb is None else hb.custom_mode

    def _last_statustext(self) -> str:
        texts = self.link.telemetry_store.status_texts()
        return f" (autopilot: {texts[-1].text})" if texts else ""

    def wait_for_pilot(self) -> None:
        self._event("info", "waiting for the pilot: arm, fly over the pad and hold; vl takes "
                    "over once the vehicle is airborne" + (
                        "" if self.opt.engage == "land" else " (switch to LAND to land)"))

        def airborne() -> bool:
            tel = self.link.telemetry()
            return tel.armed and tel.landed_state in ("IN_AIR",)

        timeout = self.opt.handover_timeout_s or 1e9
        if not wait_until(self.clock, airborne, timeout, poll_s=0.05):
            raise VlError("the vehicle never became airborne: nothing to land")

    # --- the loop ---

    def run(self) -> RunResult:
        try:
            self.preflight()
            if self.opt.takeoff_m is not None and self.opt.arm:
                self.takeoff()
            else:
                self.wait_for_pilot()
            self._rc_baseline = self._rc_sticks()
            self._last_heard_s = self.clock.now_s()
            for e in self.machine.start(self._vehicle_now(), self._mode(),
                                        f"vl in control in {mode_name(self._mode() or 0)}: "
                                        "searching for the pad"):
                self._emit(e)
            if self._first_frame is not None:
                self._handle_frame(self._first_frame)
            self._loop()
        finally:
            self.result.state = self.machine.state
            self.result.end_t_s = self._vehicle_now()
        return self.result

    def _loop(self) -> None:
        deadline = self.clock.now_s() + self.opt.max_duration_s
        while self.machine.in_control:
            if self.clock.now_s() > deadline:
                self._emit(Event(self._vehicle_now(), "abort", "run too long: vl stops",
                                 state=sm.RELEASED, previous=self.machine.state))
                self.machine.state = sm.RELEASED
                break
            if self.clock.lockstep:
                self.clock.sleep(0.0)
                frame = self.camera.poll()
            else:
                frame = self.camera.poll(timeout_s=0.01)
            if frame is not None:
                self._handle_frame(frame)
            self._observe()

    def _handle_frame(self, frame) -> None:
        self.result.frames += 1
        self._last_frame_clock_s = self.clock.now_s()
        self.sinks.frame(frame)
        store = self.link.telemetry_store
        att = store.attitude_at(frame.t_capture_s, vehicle_clock=True, max_gap_s=0.1)
        ranged = store.rangefinder_at(frame.t_capture_s, vehicle_clock=True, max_gap_s=0.1)
        rng = ranged.distance_m if ranged is not None and ranged.in_range else None
        tel = self.link.telemetry()
        res = self.pipeline.process(frame, att, rng)
        # what the pipeline was given, so that a replay gets the same numbers (docs/logs.md)
        self.sinks.record("inputs", frame.t_capture_s,
                          {"frame": frame.index, "attitude": att, "rangefinder_m": rng})
        self.result.compute_s.append(res.compute_s)
        self.clock.charge(self.opt.pipeline_charge_s)
        if res.accepted:
            self.result.fixes += 1
            self._last_fix_vehicle_s = frame.t_capture_s
        self.sinks.record("detections", frame.t_capture_s, list(res.detections))
        if res.pose is not None:
            self.sinks.record("estimates", frame.t_capture_s, res.pose)
        if frame.truth:
            self.sinks.record("truth", frame.t_capture_s, frame.truth)
        self.sinks.record("filter", frame.t_capture_s, res.state)
        command = self.controller.step(res.state, replace(tel, attitude=att))
        self.sinks.record("commands", frame.t_capture_s, command)
        if command.kind == "landing_target" and self.machine.sends_targets:
            self.link.send_landing_target(
                angle_x_rad=command.angle_x_rad, angle_y_rad=command.angle_y_rad,
                distance_m=command.distance_m,
                position_m=tuple(float(x) for x in command.position_body_frd_m),
                frame=mav.MAV_FRAME_BODY_FRD, time_usec=int(frame.t_capture_s * 1e6))
            self.result.targets_sent += 1
            self.result.latency_s.append(self._vehicle_now() - frame.t_capture_s)
        self._state = res.state

    def _rc_sticks(self):
        got = self.link.last("RC_CHANNELS")
        if got is None or not getattr(got.msg, "chancount", 0):
            return None
        m = got.msg
        return (m.chan1_raw, m.chan2_raw, m.chan3_raw, m.chan4_raw)

    def _observe(self) -> None:
        tel = self.link.telemetry()
        now = self.clock.now_s()
        mark = tel.last_message_t_s
        if mark != self._last_rx_mark:
            self._last_rx_mark = mark
            self._last_heard_s = now
        vnow = self._vehicle_now()
        state = getattr(self, "_state", None)  # the filter's state at the last frame
        fix_age = math.inf if self._last_fix_vehicle_s is None else vnow - self._last_fix_vehicle_s
        fresh = state is not None and state.valid and fix_age < self.opt.limits.target_lost_s
        height = None
        if fresh:
            height = float(state.position_ned_m[2])
        elif tel.rangefinder is not None and tel.rangefinder.in_range:
            height = tel.rangefinder.distance_m
        elif tel.local_position is not None:
            height = -tel.local_position.z_m
        sigma = None
        if fresh:
            sigma = float(math.sqrt(max(0.0, state.covariance[0, 0] + state.covariance[1, 1])))
        rc = self._rc_sticks()
        override = rc is not None and self._rc_baseline is not None and any(
            abs(a - b) > RC_OVERRIDE_US for a, b in zip(rc, self._rc_baseline))
        camera_age = math.inf if self._last_frame_clock_s is None else \
            now - self._last_frame_clock_s
        obs = sm.Observation(
            t_s=vnow, mode=self._mode(), armed=tel.armed,
            on_ground=tel.landed_state == "ON_GROUND" if tel.landed is not None
            else not tel.armed,
            height_m=height, horizontal_error_m=state.horizontal_error_m if fresh else None,
            target_age_s=fix_age, camera_age_s=camera_age, link_age_s=now - self._last_heard_s,
            locked=self.controller.locked() if hasattr(self.controller, "locked") else fresh,
            sigma_m=sigma, rc_override=override)
        events, actions = self.machine.step(obs)
        for e in events:
            self._emit(e)
        for a in actions:
            self._apply(a, tel)
        self._keep_up(tel, now)
        if now - self._last_status_s >= 1.0 / self.opt.status_hz:
            self._last_status_s = now
            self._status(tel, state if fresh else None, vnow)

    def _apply(self, action: sm.Action, tel) -> None:
        if action.kind == "set_mode":
            self.link.set_mode(action.mode, wait_s=None)
            self._mode_sent = (action.mode, self.clock.now_s())
            self._hold_target = None
        elif action.kind == "resync":
            self._mode_sent = None
            self._hold_target = None
        elif action.kind == "hold":
            lp = tel.local_position
            if lp is not None:
                self._hold_target = (lp.x_m, lp.y_m, lp.z_m - action.climb_m)
                self._hold_sent_s = -math.inf

    def _keep_up(self, tel, now: float) -> None:
        """Re-send a mode change the autopilot has not taken, and the hold target in GUIDED."""
        if not self.machine.in_control:
            return
        if self._mode_sent is not None:
            mode, sent = self._mode_sent
            if self._mode() == mode:
                self._mode_sent = None
            elif now - sent > 1.0:
                self.link.set_mode(mode, wait_s=None)
                self._mode_sent = (mode, now)
        if self._hold_target is not None and self.machine.state == sm.HOLD and \
                self._mode() == GUIDED and now - self._hold_sent_s >= 1.0:
            self.link.send_position_ned(*self._hold_target)
            self._hold_sent_s = now

    def _status(self, tel, state, vnow: float) -> None:
        r = self.result
        sigma = None
        if state is not None:
            sigma = tuple(float(math.sqrt(max(0.0, state.covariance[i, i]))) for i in range(3))
        self.sinks.status(Status(
            t_s=vnow, state=self.machine.state,
            pipeline_hz=None if not r.compute_s else 1.0 / max(1e-6, r.compute_s[-1]),
            latency_ms=r.latency_s[-1] * 1000 if r.latency_s else None,
            position_ned_m=None if state is None else tuple(float(x)
                                                            for x in state.position_ned_m),
            sigma_m=sigma, marker_ids=() if state is None else tuple(state.marker_ids),
            link_ok=self.machine.state != sm.LINK_LOST, mode=tel.mode, armed=tel.armed,
            last_event=self._last_event))

    def finish(self) -> None:
        """After the run: the latency and the PLND_LAG to set."""
        r = self.result
        r.landed = self.machine.state in (sm.LANDED, sm.DISARMED)
        if r.latency_s:
            advice = lag_advice(statistics.median(r.latency_s), r.lag_s)
            self._event("info", f"latency capture to LANDING_TARGET: median "
                        f"{r.latency_ms_median:.0f} ms; pipeline {r.compute_ms_median:.1f} ms "
                        "a frame" + (f"; {advice}" if advice else ""),
                        latency_ms_median=round(r.latency_ms_median, 2),
                        pipeline_ms_median=round(r.compute_ms_median, 2))
