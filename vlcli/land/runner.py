"""The landing run against one Link: preflight, hand-over, the loop, the result.

Preflight (before anything flies; each failure is one InputError line, exit 2): the
autopilot's precision-landing parameters, a first camera frame of the camera model's size (a
source waiting for the vehicle, the sim camera for the EKF origin, is waited for within
``ready_timeout_s``), the EKF's absolute position. Then either the pilot hands over (armed and
airborne), or, only when told (``arm``/``takeoff_m``), vl arms and takes off
(:mod:`vlcli.land.takeoff`). The vehicle's STATUSTEXTs are events while vl waits. The loop runs
every frame through the pipeline and the controller, sends what the controller asks while the
state machine says vl is in control, times each frame's stages (:mod:`vlcli.land.latency`),
and reports everything through the sinks. An exception or a signal once
anything may fly ends in the safe stop (:mod:`vlcli.land.stop`), said and recorded.
"""

from __future__ import annotations

import math
import signal
import statistics
import time
import traceback
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from vlcli.errors import InputError, InternalError, PluginError, VlError
from vlcli.land import PAD_MOVING_MPS
from vlcli.land import autopilot as ap
from vlcli.land import interrupt
from vlcli.land import machine as sm
from vlcli.land import stop
from vlcli.land.clock import wait_until
from vlcli.land.events import Event, Status
from vlcli.land.params import read_params
from vlcli.land.latency import LatencyBudget
from vlcli.land.precland import PARAMS, check_params, lag_advice
from vlcli.land.sources import innermost
from vlcli.land.takeoff import Takeoff
from vlcli.plugin_calls import call, wrong
from vlcli.types import Command
from vlcli.mavlink.dialect import mavlink
from vlcli.mavlink.modes import GUIDED, PX4, PX4_LOITER, PX4_OFFBOARD, PX4_TAKEOFF

mav = mavlink()

EKF_POS_HORIZ_REL, EKF_POS_HORIZ_ABS = 8, 16  # EKF_STATUS_REPORT flags: a horizontal position
STREAMS_HZ = {"ATTITUDE": 50.0, "LOCAL_POSITION_NED": 20.0, "DISTANCE_SENSOR": 20.0,
              "EXTENDED_SYS_STATE": 5.0, "SYS_STATUS": 1.0, "GLOBAL_POSITION_INT": 5.0,
              "EKF_STATUS_REPORT": 2.0, "RC_CHANNELS": 5.0, "GPS_GLOBAL_ORIGIN": 0.2}
RC_OVERRIDE_US = 100  # a stick this far from where it was at hand-over is the pilot flying
WAITS = {  # what the preflight says while the camera source cannot give a frame yet
    "origin_wait": "waiting for the EKF origin (GPS_GLOBAL_ORIGIN): the sim camera places the "
                   "simulator's position with it; ArduPilot SITL sets it ~20 s after it boots",
    "camera_prepare": "the sim camera prepares its renderer (its lens table, once)",
}


@dataclass(frozen=True)
class LandOptions:
    engage: str = "land"
    arm: bool = False  # arm and take off (only when told so)
    takeoff_m: float | None = None
    limits: sm.Limits = field(default_factory=sm.Limits)
    pipeline_charge_s: float = 0.01  # lockstep: the pipeline's modelled time per frame
    camera_timeout_s: float = 15.0  # a silent camera
    # the vehicle's readiness: the EKF origin the sim camera needs, the EKF's position, the
    # pre-arm checks before --arm (a cold ArduPilot SITL has its origin ~20 s after boot)
    ready_timeout_s: float = 60.0
    handover_timeout_s: float | None = None  # None: wait for the pilot as long as it takes
    max_duration_s: float = 600.0
    status_hz: float = 5.0
    check_params: bool = True
    vision_position: bool = False  # stream the vehicle's pose from the pad (no GPS)
    # after vl's control ends (the pilot took over), the vision position keeps streaming while
    # the vehicle is armed, at most this long: it is the autopilot's only position
    stream_after_release_s: float = math.inf
    hold_s: float = 0.0  # hold over the pad this long before vl lands
    autopilot: str = "auto"  # auto (from the heartbeat) | ardupilot | px4
    # a moving pad (docs/land.md): preflight checks the autopilot's moving-target settings and
    # reads the vehicle's maximum horizontal speed (unless max_speed_mps gives it); a pad
    # faster than that less speed_margin_mps (the wind, catching up) ends the landing
    moving_pad: bool = False
    max_speed_mps: float | None = None
    speed_margin_mps: float = 1.0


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
    stop: Event | None = None  # the abort event of a run ended by an error or a signal
    latency_budget_ms: dict[str, float] = field(default_factory=dict)  # vlcli.land.latency

    @property
    def outcome(self) -> str:
        """What happened, in a sentence: the reason of the run's last abort or state change."""
        for e in reversed(self.events):
            if e.kind in ("abort", "state"):
                return e.reason
        return self.state

    @property
    def latency_ms_median(self) -> float | None:
        return statistics.median(self.latency_s) * 1000 if self.latency_s else None

    @property
    def compute_ms_median(self) -> float | None:
        return statistics.median(self.compute_s) * 1000 if self.compute_s else None


class Runner:
    def __init__(self, link, camera, pipeline, controller, clock, sinks, options: LandOptions,
                 *, device: str = "", source: str = "", strategy: str | None = None):
        self.link = link
        self.camera = camera  # polling (vlcli.land.sources)
        self.pipeline = pipeline
        self.controller = controller
        self.clock = clock
        self.sinks = sinks
        self.opt = options
        self.device = device
        self.source = source
        self.strategy = strategy
        self.by_velocity = getattr(controller, "wants", "landing_target") == "velocity"
        self.flavour = ap.flavour(3, self.by_velocity)
        self.machine = self._machine()
        self._velocity_sent_s = -math.inf
        self._cut_sent_s = -math.inf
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
        self._started = False  # commands go out only once vl is in control
        self._pad_local_m = None  # where the pad was last seen, local frame (servo's holds)
        self._pad_velocity_xy = None  # a moving pad's velocity then (north, east), m/s
        self._pad_seen_s = None  # ... and when (vehicle clock)
        self._hold_path = None  # a hold that follows a moving pad's predicted path
        self.vision_sent = 0
        self._relayed_text_s = -math.inf
        self._notes_said = 0
        self.latency = LatencyBudget()
        self._timing = (0.0, 0.0, 0.0, None)  # the last frame's arrival, loop, pipeline end

    def _machine(self) -> sm.Machine:
        f = self.flavour
        return sm.Machine(engage=self.opt.engage, limits=self.opt.limits,
                          landing_mode=f.landing_mode, velocity=self.by_velocity,
                          hold_mode=f.hold_mode, land_mode=f.land_mode,
                          giveup_mode=PX4_LOITER if f.is_px4 else GUIDED,
                          autopilot=f.autopilot, hold_climbs=f.hold_takes_setpoints,
                          search_mode=f.search_mode)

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
        autopilot = ap.resolve(self.opt.autopilot, link.autopilot, self.device)
        self.flavour = ap.flavour(autopilot, self.by_velocity)
        self.machine = self._machine()
        self._event("info", f"autopilot: {self.flavour.name}; landing in "
                    f"{self.flavour.mode_name(self.flavour.landing_mode)}")
        link.request_streams(STREAMS_HZ)
        params = self._check_params(autopilot) if self.opt.check_params else {}
        self._follow_limit(autopilot, params)
        self._wait_first_frame()
        self._say_camera_notes()
        self.pipeline.check_frame_size(self._first_frame, self.source)
        self._event("info", "camera ok: {}x{} px".format(*self._first_frame.image.shape[1::-1]))
        if self.opt.vision_position:
            self._event("info", "streaming the vehicle's position from the pad "
                        "(VISION_POSITION_ESTIMATE) at the camera rate")
        if not self._ekf_ok():
            self._event("info", "waiting for the EKF's position" + (
                " (from vl's vision position)" if self.opt.vision_position else
                " (absolute)"))
            if not wait_until(self.clock, lambda: self._pump() or self._relay_statustexts()
                              or self._ekf_ok(), self.opt.ready_timeout_s):
                raise VlError(f"the autopilot's EKF reported no position within "
                              f"{self.opt.ready_timeout_s:g} s " + (
                                  "(does the camera see the pad? EK3_SRC1_POSXY=6, VISO_TYPE=1 "
                                  "/ EKF2_EV_CTRL; docs/land.md)" if self.opt.vision_position
                                  else "(GPS fix? EKF origin set?)") + "; landing needs one")

    def _check_params(self, autopilot: int) -> dict[str, float | None]:
        names = ap.param_names(autopilot, self.by_velocity, self.opt.vision_position)
        if autopilot != PX4 and not self.by_velocity:
            names = PARAMS + names
        if self.opt.moving_pad:
            names = names + ap.moving_pad_param_names(autopilot, self.by_velocity,
                                                      self.opt.max_speed_mps is None)
        if not names:
            return {}
        params = read_params(self.link, self.clock, names)
        notes = []
        if autopilot == PX4 and not self.by_velocity:
            notes += ap.check_px4_precland(params, self.device)
        elif not self.by_velocity:
            report = check_params(params, self.device)
            self.result.lag_s = report.lag_s
            notes += report.notes
        if self.opt.moving_pad:
            ap.check_moving_pad(autopilot, self.by_velocity, params, self.device)
        if self.opt.vision_position:
            ap.check_vision(autopilot, params, self.device)
        for note in notes:
            self._event("info", note)
        return params

    def _follow_limit(self, autopilot: int, params: dict[str, float | None]) -> None:
        """The fastest pad the vehicle can follow (``--max-speed-mps`` or the autopilot's
        maximum horizontal speed, less ``speed_margin_mps``), into the state machine's limits;
        said once. Without --moving-pad nor --max-speed-mps: no limit."""
        o = self.opt
        found = ap.max_speed_mps(autopilot, params) if o.max_speed_mps is None else \
            (o.max_speed_mps, "--max-speed-mps")
        if found is None:
            if o.moving_pad:
                self._event("info", "the vehicle's maximum horizontal speed is unknown (" +
                            ap.speed_param(autopilot) + " not read or absent): give --max-speed-mps for "
                            "vl to refuse a pad too fast to follow")
            return
        speed, source = found
        limit = max(0.0, speed - o.speed_margin_mps)
        why = f"{source} {speed:g} m/s less {o.speed_margin_mps:g} m/s for the wind"
        self.opt = replace(o, limits=replace(o.limits, max_pad_speed_mps=limit,
                                             max_pad_speed_why=why))
        self.machine = self._machine()
        self._event("info", f"a moving pad is followed up to {limit:.1f} m/s ({why})",
                    max_pad_speed_mps=round(limit, 3))

    def _wait_first_frame(self) -> None:
        """The first frame within ``camera_timeout_s`` of the source being able to give one:
        while it waits for the vehicle (the sim camera for the EKF origin) or prepares (its
        renderer's set-up), within ``ready_timeout_s``, each said once in a status line; the
        vehicle's messages shown meanwhile. A failure says why."""
        source = innermost(self.camera)
        t0 = since = self.clock.now_s()
        said: set[str] = set()
        ready_timeout = self.opt.ready_timeout_s
        while not self._try_first_frame():
            self._relay_statustexts()
            now = self.clock.now_s()
            phase = "camera_prepare" if getattr(source, "preparing", False) else \
                "origin_wait" if getattr(source, "waiting_for_origin", False) else None
            if phase is not None:
                since = now
                if phase not in said:
                    said.add(phase)
                    self._event("info", WAITS[phase] + f" (at most {ready_timeout:g} s, "
                                "--ready-timeout-s)", phase=phase)
                if now - t0 >= ready_timeout:
                    raise InputError(f"no frame from the camera within {ready_timeout:g} s "
                                     f"(--ready-timeout-s): {self._why_no_frame(source)}",
                                     field=f"--source {self.source}")
            elif now - since >= self.opt.camera_timeout_s or getattr(self.camera, "ended", False):
                raise InputError(f"no frame from the camera within "
                                 f"{self.opt.camera_timeout_s:g} s: "
                                 f"{self._why_no_frame(source)}", field=f"--source {self.source}")
            self.clock.sleep(0.01)
        if "origin_wait" in said:
            self._event("info", "the EKF origin is known: the sim camera renders",
                        phase="origin_known")

    def _why_no_frame(self, source) -> str:
        """The camera's error, else what the source says it waits for, else silence."""
        err = getattr(self.camera, "error", None)
        if err is not None:
            return str(err)
        why = getattr(source, "why_no_frame", None)
        return why() if why is not None else "the camera delivered nothing (camera silent)"

    def _say_camera_notes(self) -> None:
        """What the camera source says of itself (the sim camera: what it renders from)."""
        notes = getattr(innermost(self.camera), "notes", ())
        for note in notes[self._notes_said:]:
            self._event("info", note)
        self._notes_said = len(notes)

    def _try_first_frame(self) -> bool:
        frame = self.camera.poll()
        if frame is not None:
            self._first_frame = frame
            self._last_frame_clock_s = self.clock.now_s()
        return frame is not None

    def _ekf_ok(self) -> bool:
        if self.flavour.is_px4:  # PX4 sends no EKF_STATUS_REPORT; LOCAL_POSITION_NED stops
            lp = self.link.telemetry().local_position  # without a position
            now = self.link.telemetry().vehicle_time_s
            return lp is not None and lp.time_boot_s is not None and now is not None and \
                now - lp.time_boot_s < 1.0
        got = self.link.last("EKF_STATUS_REPORT")
        # from vision alone the EKF knows where it is relative to the pad, not on the globe
        need = EKF_POS_HORIZ_ABS | (EKF_POS_HORIZ_REL if self.opt.vision_position else 0)
        return got is not None and bool(got.msg.flags & need)

    def _pump(self) -> bool:
        """While waiting (preflight, take-off, hand-over, the hold): with --vision-position,
        frames keep flowing so the autopilot keeps its position. Returns False (a predicate
        helper)."""
        if self.opt.vision_position:
            frame = self.camera.poll() if self.clock.lockstep else self.camera.poll(0.0)
            if frame is not None:
                self._handle_frame(frame)
        return False

    # --- hand-over ---

    def takeoff(self) -> None:
        """Arm and take off, only when told to (vlcli.land.takeoff)."""
        Takeoff(self).run(float(self.opt.takeoff_m))

    def _guard_pilot(self, allowed: tuple[int, ...]) -> None:
        mode = self.link.telemetry().mode
        hb = self.link.telemetry().heartbeat
        if hb is not None and hb.custom_mode not in allowed:
            raise VlError(f"mode changed to {mode} during takeoff (not by vl): vl stops")

    def _set_mode_blocking(self, mode: int) -> None:
        self.link.set_mode(mode, wait_s=None)
        ok = wait_until(self.clock, lambda: self._mode() == mode, 3.0)
        if not ok:
            self.link.set_mode(mode, wait_s=None)
            if not wait_until(self.clock, lambda: self._mode() == mode, 3.0):
                raise VlError(f"the autopilot did not enter {self.flavour.mode_name(mode)}"
                              + self._last_statustext())

    def _mode(self) -> int | None:
        hb = self.link.telemetry().heartbeat
        return None if hb is None else hb.custom_mode

    def _last_statustext(self, since_host_s: float | None = None) -> str:
        """The vehicle's newest STATUSTEXT (since host time ``since_host_s``), as a reason."""
        texts = [t for t in self.link.telemetry_store.status_texts()
                 if since_host_s is None or t.t_s >= since_host_s]
        return f" (autopilot: {texts[-1].text})" if texts else ""

    def _relay_statustexts(self) -> bool:
        """While vl waits: each STATUSTEXT the vehicle sends, on the console and in the log.
        Returns False (a predicate helper)."""
        for text in self.link.telemetry_store.status_texts():
            if text.t_s > self._relayed_text_s:
                self._relayed_text_s = text.t_s
                self._event("info", f"vehicle: {text.text}", statustext=text.text,
                            severity=text.severity)
        return False

    def wait_for_pilot(self) -> None:
        self._event("info", "waiting for the pilot: arm, fly over the pad and hold; vl takes "
                    "over once the vehicle is airborne" + (
                        "" if self.opt.engage == "land" else " (switch to LAND to land)"))

        def airborne() -> bool:
            self._pump()
            self._relay_statustexts()
            tel = self.link.telemetry()
            return tel.armed and tel.landed_state in ("IN_AIR",)

        timeout = self.opt.handover_timeout_s or 1e9
        if not wait_until(self.clock, airborne, timeout, poll_s=0.05):
            raise VlError("the vehicle never became airborne: nothing to land")

    def hold_over_pad(self) -> None:
        """Hold over the pad for ``hold_s`` before landing: a position target over where the
        pad was last seen, at the current height, re-sent at 5 Hz (ArduPilot GUIDED, PX4
        OFFBOARD entered with the stream already running). Without GPS the autopilot flies it
        on vl's vision position. The pilot's mode change or sticks end it."""
        start_mode = self._mode()
        hold = PX4_OFFBOARD if self.flavour.is_px4 else GUIDED
        lp = self.link.telemetry().local_position
        down_m = lp.z_m if lp is not None else 0.0
        self._event("info", f"flying over the pad to hold there {self.opt.hold_s:g} s in "
                    f"{self.flavour.mode_name(hold)}")
        sent = [-math.inf]
        t0 = self.clock.now_s()

        def pilot() -> bool:
            self._pump()
            now = self.clock.now_s()
            if now - sent[0] >= 0.2:
                here = self.link.telemetry().local_position
                xy = self._pad_local_m or ((here.x_m, here.y_m) if here else (0.0, 0.0))
                self.link.send_position_ned(xy[0], xy[1], down_m)
                sent[0] = now
                if self._mode() != hold and now - t0 >= 0.5 and \
                        (self._mode_sent is None or now - self._mode_sent[1] > 1.0):
                    self.link.set_mode(hold, wait_s=None)
                    self._mode_sent = (hold, now)
            rc = self._rc_sticks()
            if self._mode() not in (start_mode, hold) or (
                    rc is not None and self._rc_baseline is not None and any(
                        abs(a - b) > RC_OVERRIDE_US for a, b in zip(rc, self._rc_baseline))):
                raise VlError("the pilot took over during the hold: vl stops")
            return False

        def over_pad() -> bool:
            pilot()
            state = getattr(self, "_state", None)
            return state is not None and state.valid and state.stale_s < 0.2 and \
                state.horizontal_error_m < 0.1

        wait_until(self.clock, over_pad, 30.0)  # the take-off may have drifted in the wind
        self._event("info", f"holding over the pad for {self.opt.hold_s:g} s",
                    phase="hold_start")
        wait_until(self.clock, pilot, self.opt.hold_s)
        self._mode_sent = None
        self._event("info", "hold done: landing", phase="hold_end")

    # --- the loop ---

    def run(self) -> RunResult:
        """The whole run. An exception or a signal once anything may fly ends in the safe stop
        (:meth:`_stop`), said and recorded, then propagates (a signal as
        :class:`~vlcli.land.interrupt.Interrupted`, anything unexpected as InternalError)."""
        try:
            with interrupt.flight():
                try:
                    self._fly()
                except BaseException as exc:
                    ended = self._ended_by(exc)
                    if ended is exc:
                        raise
                    raise ended from exc
        finally:
            self.result.state = self.machine.state
            self.result.end_t_s = self._vehicle_now()
        return self.result

    def _fly(self) -> None:
        self.preflight()
        if self.opt.takeoff_m is not None and self.opt.arm:
            self.takeoff()
        else:
            self.wait_for_pilot()
        self._rc_baseline = self._rc_sticks()
        if self.opt.hold_s > 0:
            self.hold_over_pad()
        self._last_heard_s = self.clock.now_s()
        self._started = True
        for e in self.machine.start(self._vehicle_now(), self._mode(),
                                    "vl in control in "
                                    f"{self.flavour.mode_name(self._mode())}: searching "
                                    "for the pad"):
            self._emit(e)
        if self._first_frame is not None:
            self._handle_frame(self._first_frame)
        self._loop()
        if self.opt.vision_position:
            self._stream_after_release()

    # --- an error or a signal ---

    def _ended_by(self, exc: BaseException) -> BaseException:
        """What ``exc`` ends the run with, after the safe stop if anything may be flying."""
        signum = exc.signum if isinstance(exc, interrupt.Interrupted) else \
            signal.SIGINT if isinstance(exc, KeyboardInterrupt) else None
        if signum is not None:
            why = interrupt.signal_name(signum) + (" (Ctrl-C)" if signum ==
                                                    signal.SIGINT else "")
            cause, data = "signal", {"signal": interrupt.signal_name(signum)}
        elif isinstance(exc, interrupt.Aborted):
            why, cause, data = str(exc), "abort", {}
        elif isinstance(exc, VlError):
            why, cause = str(exc), "internal_error" if isinstance(exc, PluginError) else "error"
            data = {"error": why, **_traceback(exc.__cause__)}
        elif isinstance(exc, Exception):
            why, cause = f"internal error: {type(exc).__name__}: {exc}{_where(exc)}", \
                "internal_error"
            data = {"error": why, **_traceback(exc)}
        else:
            return exc  # SystemExit and the like: not vl's to judge
        try:
            airborne = self._started or self.link.telemetry().armed
        except Exception:  # a broken link: act as if the vehicle may be flying
            airborne = True
        if not airborne:  # nothing was commanded: an ordinary refusal or error
            return exc if isinstance(exc, VlError) else InternalError(why)
        says = self._stop(stop.SIGNAL if signum is not None else stop.ABORT if cause == "abort"
                          else stop.INTERNAL_ERROR, why, cause, data)
        if signum is not None:
            ended = interrupt.Interrupted(signum, f"stopped by {why}: {says}")
        elif cause == "internal_error":
            ended = InternalError(f"{why}; {says}")
        else:
            exc.args = (f"{why}; {says}",)
            ended = exc
        ended.recorded = True  # the abort event is in the log (vlcli.land.request)
        return ended

    def _stop(self, cause: str, why: str, kind: str, data: dict) -> str:
        """Stop commanding and leave the vehicle as :func:`vlcli.land.stop.plan` says; say so
        and record it. Never raises; returns what was done."""
        phase = self.machine.state
        try:
            tel = self.link.telemetry()
            mode, armed = self._mode(), tel.armed
        except Exception:  # a broken link: nothing to command through it
            mode, armed = None, True
        plan = stop.plan(cause, phase, mode=mode, vl_has_mode=self._vl_has_mode(mode),
                         armed=armed, flavour=self.flavour,
                         vision_position=self.opt.vision_position)
        if self.machine.in_control:
            self.machine.state = sm.RELEASED
        self._started = False  # nothing more from the loop
        failed = self._command_stop(plan)
        says = plan.says + (f" (could not send: {failed})" if failed else "")
        target = None if plan.mode is None else self.flavour.mode_name(plan.mode)
        event = Event(self._safe_now(), "abort", f"{why}: {says}", state=sm.RELEASED,
                      previous=phase, data={"cause": kind, **data, "phase": phase,
                                            "mode": target or self.flavour.mode_name(mode)})
        self.result.stop = event
        self._emit_safely(event)
        if plan.mode is not None and not failed:
            confirmed = self._confirm_mode(plan)
            self._emit_safely(Event(self._safe_now(), "info" if confirmed else "warning",
                                    f"the vehicle is in {target}" if confirmed else
                                    f"the autopilot did not confirm {target} within 3 s: take "
                                    "over", data={"mode": self.flavour.mode_name(self._mode())}))
        return says

    def _command_stop(self, plan: stop.StopPlan) -> str | None:
        try:
            if plan.zero_velocity:
                self.link.send_velocity_ned(0.0, 0.0, 0.0, 0.0)
            if plan.mode is not None:
                self.link.set_mode(plan.mode, wait_s=None)
        except Exception as exc:
            return f"{type(exc).__name__}: {exc}"
        return None

    def _confirm_mode(self, plan: stop.StopPlan, timeout_s: float = 3.0) -> bool:
        """Lets the autopilot take the stop's mode (re-sent each second), sending nothing
        else."""
        sent = [self.clock.now_s()]

        def entered() -> bool:
            if self._mode() == plan.mode:
                return True
            if self.clock.now_s() - sent[0] >= 1.0:
                self._command_stop(plan)
                sent[0] = self.clock.now_s()
            return False

        try:
            return wait_until(self.clock, entered, timeout_s)
        except BaseException:  # a signal during the wait, a closed simulator: stop waiting
            return self._mode() == plan.mode

    def _vl_has_mode(self, mode: int | None) -> bool:
        """Whether vl put the vehicle in ``mode`` (else the pilot did); unknown counts as vl's."""
        if mode is None:
            return True
        px4 = self.flavour.is_px4
        mine = set(self.machine.commanded_modes)
        if self.opt.arm:
            mine |= {PX4_LOITER, PX4_TAKEOFF} if px4 else {GUIDED}
        if self.opt.hold_s > 0:
            mine.add(PX4_OFFBOARD if px4 else GUIDED)
        return mode in mine

    def _safe_now(self) -> float:
        try:
            return self._vehicle_now()
        except Exception:
            return 0.0

    def _emit_safely(self, event: Event) -> None:
        """An event that must reach every sink that still works (a broken one is skipped)."""
        self.result.events.append(event)
        self._last_event = event.reason
        for sink in getattr(self.sinks, "sinks", [self.sinks]):
            try:
                sink.event(event)
            except Exception:
                pass

    def _loop(self) -> None:
        deadline = self.clock.now_s() + self.opt.max_duration_s
        while self.machine.in_control:
            interrupt.check()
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

    def _stream_after_release(self) -> None:
        tel = self.link.telemetry
        if not tel().armed or self.opt.stream_after_release_s <= 0:
            return
        self._event("info", "vl's control has ended; the vision position keeps streaming "
                    "while the vehicle is armed (the autopilot's only position)")
        wait_until(self.clock, lambda: self._pump() or not tel().armed,
                   self.opt.stream_after_release_s)

    def _handle_frame(self, frame) -> None:
        self.result.frames += 1
        self._last_frame_clock_s = self.clock.now_s()
        t_loop = self._vehicle_now()
        t_arrival = self._arrival_vehicle_s(t_loop)
        self.sinks.frame(frame)
        store = self.link.telemetry_store
        att = store.attitude_at(frame.t_capture_s, vehicle_clock=True, max_gap_s=0.1)
        ranged = store.rangefinder_at(frame.t_capture_s, vehicle_clock=True, max_gap_s=0.1)
        rng = ranged.distance_m if ranged is not None and ranged.in_range else None
        tel = self.link.telemetry()
        velocity = _velocity(tel.local_position, frame.t_capture_s)
        res = self.pipeline.process(frame, att, rng, velocity)
        # what the pipeline was given, so that a replay gets the same numbers (docs/logs.md)
        self.sinks.record("inputs", frame.t_capture_s,
                          {"frame": frame.index, "attitude": att, "rangefinder_m": rng,
                           "velocity_ned_mps": velocity})
        self.result.compute_s.append(res.compute_s)
        self.clock.charge(self.opt.pipeline_charge_s)
        self._timing = (t_arrival, t_loop, self._vehicle_now(), frame.truth.get("render_s"))
        if res.accepted:
            self.result.fixes += 1
            self._last_fix_vehicle_s = frame.t_capture_s
            lp = tel.local_position
            if lp is not None and res.state.valid:
                p = res.state.position_ned_m
                self._pad_local_m = (lp.x_m + float(p[0]), lp.y_m + float(p[1]))
                self._pad_seen_s = frame.t_capture_s
                self._pad_velocity_xy = _pad_velocity_xy(res.state)
        self.sinks.record("detections", frame.t_capture_s, list(res.detections))
        if res.pose is not None:
            self.sinks.record("estimates", frame.t_capture_s, res.pose)
        if frame.truth:
            self.sinks.record("truth", frame.t_capture_s, frame.truth)
        self.sinks.record("filter", frame.t_capture_s, res.state)
        if self.opt.vision_position:
            self._send_vision(res, att)
        self._state = res.state
        if not self._started:
            return
        command = call("controller", self.strategy, "step", self.controller.step, res.state,
                       replace(tel, attitude=att))
        if not isinstance(command, Command):
            raise wrong("controller", self.strategy, "step", command, "a Command")
        self.sinks.record("commands", frame.t_capture_s, command)
        self._send(command, frame)

    def _send(self, command, frame) -> None:
        if command.kind == "landing_target" and self.machine.sends_targets and \
                self.flavour.is_px4:
            target = self._target_local_ned(command, frame.t_capture_s)
            if target is not None:
                self.link.send_landing_target(
                    distance_m=command.distance_m, position_m=target,
                    frame=mav.MAV_FRAME_LOCAL_NED, time_usec=int(frame.t_capture_s * 1e6))
                self.result.targets_sent += 1
                self._sent(frame)
        elif command.kind == "landing_target" and self.machine.sends_targets:
            self.link.send_landing_target(
                angle_x_rad=command.angle_x_rad, angle_y_rad=command.angle_y_rad,
                distance_m=command.distance_m,
                position_m=tuple(float(x) for x in command.position_body_frd_m),
                frame=mav.MAV_FRAME_BODY_FRD, time_usec=int(frame.t_capture_s * 1e6))
            self.result.targets_sent += 1
            self._sent(frame)
        elif command.kind == "velocity" and self.machine.flies_velocity:
            self._send_velocity(command)
            self._sent(frame)
        elif command.kind == "disarm" and self.machine.flies_velocity:
            self._cut(command)

    def _arrival_vehicle_s(self, t_loop_s: float) -> float:
        """When the frame the loop now holds reached vl, on the vehicle's clock."""
        host = getattr(self.camera, "arrival_host_s", None)
        if self.clock.lockstep or host is None:
            return t_loop_s
        fitted = self.link.vehicle_time_s(host)
        return t_loop_s if fitted is None else min(t_loop_s, fitted)

    def _sent(self, frame) -> None:
        """A message sent for ``frame``: its capture-to-message latency, stage by stage."""
        t_sent = self._vehicle_now()
        self.result.latency_s.append(t_sent - frame.t_capture_s)
        t_arrival, t_loop, t_pipeline_end, render_s = self._timing
        self.latency.add(t_capture_s=frame.t_capture_s, t_arrival_s=t_arrival, t_loop_s=t_loop,
                         t_pipeline_end_s=t_pipeline_end, t_sent_s=t_sent, render_s=render_s)

    def _target_local_ned(self, command, t_capture_s: float):
        """PX4: the pad's absolute position in the local frame, from the vehicle's local
        position carried back to the capture time."""
        lp = self.link.telemetry().local_position
        state = getattr(self, "_state", None)
        if lp is None or state is None or lp.time_boot_s is None:
            return None
        dt = lp.time_boot_s - t_capture_s
        p = state.position_ned_m
        return (lp.x_m - lp.vx_mps * dt + float(p[0]), lp.y_m - lp.vy_mps * dt + float(p[1]),
                lp.z_m - lp.vz_mps * dt + float(p[2]))

    def _send_vision(self, res, att) -> None:
        """VISION_POSITION_ESTIMATE: the vehicle from the pad centre in north-east-down axes,
        only for a frame whose fix the filter accepted (a lost pad sends nothing: no stale
        positions). Attitude from the autopilot's own at capture; covariance from the filter."""
        state = res.state
        if not (res.accepted and state.valid and state.stale_s == 0.0) or att is None:
            return
        p = -np.asarray(state.position_ned_m, dtype=float)
        P = np.asarray(state.covariance, dtype=float)
        cov = [0.0] * 21  # upper triangle of x, y, z, roll, pitch, yaw
        cov[0], cov[1], cov[6] = P[0, 0], P[0, 1], P[1, 1]
        cov[11], cov[15], cov[18], cov[20] = P[2, 2], 1e-4, 1e-4, 1e-3
        self.link.send_vision_position_estimate(
            int(res.t_capture_s * 1e6), float(p[0]), float(p[1]), float(p[2]),
            att.roll_rad, att.pitch_rad, att.yaw_rad, covariance=[float(c) for c in cov])
        self.vision_sent += 1

    def _send_velocity(self, command) -> None:
        v = command.velocity_ned_mps
        self.link.send_velocity_ned(float(v[0]), float(v[1]), float(v[2]),
                                    command.yaw_rate_radps)
        self.result.targets_sent += 1
        self._velocity_sent_s = self.clock.now_s()

    def _cut(self, command) -> None:
        """Seed 002's motor cut: a forced disarm, only on the controller's word."""
        now = self.clock.now_s()
        if now - self._cut_sent_s < 0.5:
            return
        if self._cut_sent_s == -math.inf:
            self._event("info", f"{command.reason}: motors off (forced disarm)")
        self._cut_sent_s = now
        self.machine.motors_cut = True
        self.link.disarm(force=True, wait_s=None)

    def _rc_sticks(self):
        got = self.link.last("RC_CHANNELS")
        if got is None or not getattr(got.msg, "chancount", 0):
            return None
        m = got.msg
        return (m.chan1_raw, m.chan2_raw, m.chan3_raw, m.chan4_raw)

    def _observe(self) -> None:
        self._say_camera_notes()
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
        pad_v = _pad_velocity_xy(state) if fresh else None
        obs = sm.Observation(
            t_s=vnow, mode=self._mode(), armed=tel.armed,
            pad_speed_mps=None if pad_v is None else float(math.hypot(*pad_v)),
            pad_moving=self._moving(),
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
        if action.kind == "set_mode" and action.mode == PX4_OFFBOARD and self.flavour.is_px4:
            lp = tel.local_position  # the stream must run before the switch: one more now
            if self.machine.state == sm.HOLD and lp is not None:
                self.link.send_position_ned(lp.x_m, lp.y_m, lp.z_m)
            else:
                self.link.send_velocity_ned(0.0, 0.0, 0.0, 0.0)
        if action.kind == "set_mode":
            self.link.set_mode(action.mode, wait_s=None)
            self._mode_sent = (action.mode, self.clock.now_s())
            self._hold_target = None
        elif action.kind == "resync":
            self._mode_sent = None
            self._hold_target = None
        elif action.kind == "hold":
            lp = tel.local_position
            self._hold_path = None
            if lp is not None:
                self._hold_target = (lp.x_m, lp.y_m, lp.z_m - action.climb_m)
                if self.by_velocity and self._pad_local_m is not None and action.climb_m > 0:
                    # vl flew itself off the pad (a link loss flies the last setpoint for
                    # 3 s): the hold goes back over where the pad was last seen
                    self._hold_target = (*self._pad_local_m, lp.z_m - action.climb_m)
                if self._moving() and action.climb_m > 0 and self.machine.state == sm.HOLD:
                    # a moving pad lost: climb and search along its predicted path
                    # at least MOVING_SEARCH_HEIGHT_M up: the prediction is metres out after
                    # seconds blind, and the camera sees more of the ground up there
                    down = max(-self.opt.limits.max_hold_height_m,
                               min(lp.z_m - action.climb_m, -MOVING_SEARCH_HEIGHT_M))
                    self._hold_path = (self._pad_local_m, self._pad_velocity_xy,
                                       self._pad_seen_s, down)
                    if self._driven_off():
                        self._event("info", "the pad drove off from under the touchdown: "
                                    "searching along its predicted path, speeding up as it "
                                    "did")
                    else:
                        self._event("info", "the pad moves at {:.1f} m/s: searching along "
                                    "its predicted path".format(
                                        math.hypot(*self._pad_velocity_xy)),
                                    pad_velocity_ne_mps=[round(float(v), 3)
                                                         for v in self._pad_velocity_xy])
                self._hold_sent_s = -math.inf

    def _moving(self) -> bool:
        """The pad was last seen moving (its speed above the controller's moving_mps, by
        default PAD_MOVING_MPS), or driving off from under the servo's touchdown."""
        v = self._pad_velocity_xy
        threshold = getattr(self.controller, "moving_mps", PAD_MOVING_MPS)
        return v is not None and self._pad_local_m is not None and (
            math.hypot(*v) > threshold or self._driven_off())

    def _driven_off(self) -> bool:
        """The servo saw the pad drive off from under its touchdown (its prediction, speeding
        up, is then the hold's path: the filter's last velocity lags it)."""
        return bool(getattr(self.controller, "driven_off", False))

    def _predicted_hold(self, vnow: float) -> tuple[float, float, float]:
        """The hold target on a moving pad's predicted path now (at most hold_timeout_s
        ahead of when it was last seen), led by HOLD_LEAD_S: a position controller follows a
        moving target behind it by its speed over its position gain (ArduPilot's
        PSC_POSXY_P, 1/s), so the target runs that far ahead for the vehicle to be over the
        pad. The servo predicts the path (turning as the pad was, or speeding up as one that
        drove off from under the touchdown did; docs/land.md) and, but for a drive-off, the
        target runs its view_lead_s further ahead (a leaning vehicle's camera looks back);
        otherwise a straight line at the pad's last velocity."""
        (x, y), (vx, vy), t_seen, down = self._hold_path
        t_ahead = min(self.opt.limits.hold_timeout_s, max(0.0, vnow - t_seen)) + HOLD_LEAD_S
        if getattr(self.controller, "follows_pad", lambda: False)():
            lead = 0.0 if self._driven_off() else self.controller.view_lead_s
            predicted = self.controller.predicted_pad_local_m(t_seen + t_ahead + lead)
            if predicted is not None:
                return (float(predicted[0]), float(predicted[1]), down)
        return (x + vx * t_ahead, y + vy * t_ahead, down)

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
        if self.machine.flies_velocity and now - self._velocity_sent_s >= 0.5:
            # no frame for half a second: hold and climb, never less than 2 Hz (servo)
            height = None if tel.local_position is None else -tel.local_position.z_m
            self._send_velocity(self.controller.lost_command(self._vehicle_now(), height,
                                                             "no frame: hold and climb", tel))
        if self.flavour.is_px4 and self.opt.engage == "land" and \
                self.machine.state == sm.SEARCH and self._hold_target is None and \
                now - self._velocity_sent_s >= 0.25:
            # PX4 enters OFFBOARD only with a setpoint stream already running: hover setpoints
            # from the start (ignored in any other mode)
            self.link.send_velocity_ned(0.0, 0.0, 0.0, 0.0)
            self._velocity_sent_s = now
        searching = self.machine.state == sm.SEARCH
        steer_mode = self.flavour.search_mode if searching else self.flavour.hold_mode
        if self._hold_target is not None and self.machine.state in (sm.HOLD, sm.SEARCH) and \
                (searching or self.flavour.hold_takes_setpoints) and \
                self._mode() in (steer_mode, None) and now - self._hold_sent_s >= 0.3:
            if self._hold_path is not None and self.machine.state == sm.HOLD:
                self._hold_target = self._predicted_hold(self._vehicle_now())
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
            advice = None if self.by_velocity else lag_advice(statistics.median(r.latency_s),
                                                              r.lag_s)
            sent = "velocity setpoint" if self.by_velocity else "LANDING_TARGET"
            if not self.clock.lockstep:
                self.latency.set_clock(self.link.clock_fit())
            budget = self.latency.text()
            r.latency_budget_ms = self.latency.medians_ms()
            self._event("info", f"latency capture to {sent}: median "
                        f"{r.latency_ms_median:.0f} ms" + (f" = {budget}" if budget else "")
                        + f"; pipeline {r.compute_ms_median:.1f} ms a frame (wall)"
                        + (f"; {advice}" if advice else ""),
                        latency_ms_median=round(r.latency_ms_median, 2),
                        pipeline_ms_median=round(r.compute_ms_median, 2),
                        latency_budget_ms=r.latency_budget_ms)


VELOCITY_MAX_AGE_S = 0.5  # LOCAL_POSITION_NED comes at 20 Hz: older, it no longer says
PAD_VELOCITY_MAX_SIGMA_MPS = 0.5  # a pad velocity less sure than this is not acted on
HOLD_LEAD_S = 1.0  # 1 / PSC_POSXY_P (ArduPilot's default 1/s; PX4's MPC_XY_P is 0.95)
MOVING_SEARCH_HEIGHT_M = 3.5  # a moving pad's search flies at least this high (local frame)


def _pad_velocity_xy(state) -> tuple[float, float] | None:
    """The pad's horizontal velocity over ground from the filter, when it estimates it surely
    enough; None otherwise."""
    v = getattr(state, "pad_velocity_ned_mps", None)
    sigma = getattr(state, "pad_velocity_sigma_mps", None)
    if v is None or sigma is None or max(float(sigma[0]), float(sigma[1])) > \
            PAD_VELOCITY_MAX_SIGMA_MPS or not all(math.isfinite(float(x)) for x in v[:2]):
        return None
    return float(v[0]), float(v[1])


def _velocity(lp, t_capture_s: float) -> tuple[float, float, float] | None:
    """The vehicle's velocity (local NED, m/s) at a frame's capture for the rolling shutter's
    correction, from the latest LOCAL_POSITION_NED; None when there is none near that time."""
    if lp is None or lp.time_boot_s is None \
            or abs(lp.time_boot_s - t_capture_s) > VELOCITY_MAX_AGE_S:
        return None
    v = (float(lp.vx_mps), float(lp.vy_mps), float(lp.vz_mps))
    return v if all(math.isfinite(x) for x in v) else None


def _where(exc: BaseException) -> str:
    """`` (file.py:123 in function)``: where ``exc`` was raised."""
    frames = traceback.extract_tb(exc.__traceback__)
    if not frames:
        return ""
    last = frames[-1]
    return f" ({Path(last.filename).name}:{last.lineno} in {last.name})"


def _traceback(exc: BaseException | None) -> dict:
    if exc is None:
        return {}
    return {"traceback": "".join(traceback.format_exception(type(exc), exc,
                                                            exc.__traceback__))}
