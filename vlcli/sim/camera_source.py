"""Camera source ``sim``: the pad as a body-fixed camera sees it, from a simulator's truth.

A simulator that reports its true pose drives it: SIM_STATE (``vl sim``; ArduPilot SITL when
asked with SET_MESSAGE_INTERVAL) or HIL_STATE_QUATERNION (PX4's SIH), placed in the local NED
frame relative to GPS_GLOBAL_ORIGIN (:mod:`vlcli.frames`); without either, the vehicle's own
estimate (ODOMETRY, LOCAL_POSITION_NED + ATTITUDE), which renders what the EKF believes, not
the truth (:mod:`vlcli.sim.truth_messages` chooses, and :attr:`SimCamera.notes` says which).
The pose is composed with the camera mount and the pad's placement into the camera's pose in
the pad frame, and rendered by :mod:`vlcli.synth`.

Frames are captured on the vehicle's clock at ``rate_hz`` and delivered ``latency_s`` later
(or when the render is done, if later); a frame that cannot keep up is skipped, as a real
camera drops frames. ``exposure_s`` > 0 averages renders across the shutter's open time from
the vehicle's velocity and body rates: motion blur; the scenario's ``camera.effects`` adds a
real camera's noise, softness and vignetting (:mod:`vlcli.synth.effects`).
``Frame.t_capture_s`` is on the vehicle's clock (the ``time_boot_s`` of the link's
telemetry); ``Frame.truth`` holds the true pose and marker corners, and the vehicle's state.
"""

from __future__ import annotations

import dataclasses

import math
import time

import numpy as np

from vlcli.camera import CameraModel
from vlcli.errors import VlError
from vlcli.pad import Pad
from vlcli.frames import CameraMount, Origin, PadPlacement, camera_pose_in_pad
from vlcli.sim import truth_messages
from vlcli.sim.truth_messages import TruePose
from vlcli.synth.capture import SyntheticCamera
from vlcli.synth.effects import AutoExposure, Effects
from vlcli.synth.world import Motion
from vlcli.types import Frame

TRUTH_RATE_HZ = 50.0
ESTIMATE_AFTER_S = 2.0  # without the simulator's truth this long, render the estimate
BLUR_SAMPLES = 5


def true_pose(msg, origin: Origin, time_boot_s: float) -> TruePose:
    """SIM_STATE -> :class:`TruePose` (:func:`vlcli.sim.truth_messages.from_sim_state`)."""
    return truth_messages.from_sim_state(msg, origin, time_boot_s)


def origin_from(msg) -> Origin:
    """GPS_GLOBAL_ORIGIN -> :class:`Origin`."""
    return Origin(msg.latitude * 1e-7, msg.longitude * 1e-7, msg.altitude * 1e-3)


class BodyCamera:
    """A camera fixed to the body: captures the pad from a vehicle's true pose (pure but for
    its seeded noise), through :class:`vlcli.synth.capture.SyntheticCamera`."""

    def __init__(self, camera: CameraModel, pad: Pad, placement: PadPlacement,
                 mount: CameraMount = CameraMount(), *, exposure_s: float = 0.0,
                 oversample: int = 2, effects: Effects | None = None, seed: int = 0,
                 draw: bool = True, surface=None, auto_exposure: AutoExposure | None = None,
                 camera_file: CameraModel | None = None, pad_file: Pad | None = None,
                 pad_motion=None):
        """``camera`` and ``pad`` are the truth rendered (a pad as built, its ``surface``
        curl); ``camera_file`` and ``pad_file`` what the estimator is told (default: the
        truth). ``auto_exposure`` sets each frame's exposure from the last one.
        ``pad_motion`` (:class:`vlcli.sim.pad_motion.PadMotion`) moves the pad from
        ``placement`` on the vehicle's clock: each render shows it where it is then."""
        self.camera = camera
        self.pad = pad
        self.camera_file = camera if camera_file is None else camera_file
        self.pad_file = pad if pad_file is None else pad_file
        self.placement = placement
        self.pad_motion = pad_motion if pad_motion is not None and pad_motion.moves else None
        self.mount = mount
        self.exposure_s = exposure_s
        self.effects = Effects.none() if effects is None else effects
        self.synth = SyntheticCamera(camera, pad, oversample=oversample, surface=surface)
        self.rng = np.random.default_rng(seed)
        self.draw = draw
        self.auto_exposure = auto_exposure
        self._blank: np.ndarray | None = None

    def motion_of(self, truth: TruePose, dt_s: float = 1e-3) -> Motion:
        """The camera's velocity (pad frame) and rates (camera frame) at ``truth``."""
        import cv2

        a, b = self.pose_of(truth), self.pose_of(truth.at(dt_s))
        rvec, _ = cv2.Rodrigues(a.R_pad_cam.T @ b.R_pad_cam)
        return Motion(tuple((b.t_pad_cam_m - a.t_pad_cam_m) / dt_s), tuple(rvec.ravel() / dt_s))

    def placement_at(self, t_s: float):
        """The pad at ``t_s`` (vehicle time): ``placement``, or where its motion has it
        (:class:`vlcli.sim.pad_motion.PadPose`, tilted, with its velocity)."""
        if self.pad_motion is None:
            return self.placement
        return self.pad_motion.at(t_s)

    def pose_of(self, truth: TruePose):
        """The camera's pose in the pad frame, the pad where it is at the pose's time."""
        return camera_pose_in_pad(truth.p_ned_m, truth.R_ned_body, self.mount,
                                  self.placement_at(truth.time_boot_s))

    def render(self, truth: TruePose):
        """(uint8 image, :class:`vlcli.synth.capture.Truth` at mid-exposure). With an
        exposure, the poses across it make one image: motion blur. With ``draw`` off the
        image is blank (the truth is exact all the same): for runs that take the target from
        the truth and never look at the pixels."""
        if not self.draw:
            if self._blank is None:
                self._blank = np.zeros((self.camera.height_px, self.camera.width_px), np.uint8)
                self._blank.setflags(write=False)
            return self._blank, self.synth.truth(self.pose_of(truth))
        offsets = [0.0]
        if self.exposure_s > 0:
            offsets = (np.arange(BLUR_SAMPLES) / (BLUR_SAMPLES - 1) - 0.5) * self.exposure_s
        poses = [self.pose_of(truth.at(float(dt))) for dt in offsets]
        effects = self.effects
        if self.auto_exposure is not None:
            effects = effects.with_(exposure=self.auto_exposure.exposure)
        motion = self.motion_of(truth) if effects.rolling_shutter_s > 0 else None
        image, shown = self.synth.capture(poses, effects, self.rng, motion=motion)
        if self.auto_exposure is not None:
            self.auto_exposure.meter(image)
        return image, shown


class SimCamera:
    """Camera source ``sim``: an iterable of :class:`Frame` rendered from the pose a link
    reports (:mod:`vlcli.sim.truth_messages`: SIM_STATE, HIL_STATE_QUATERNION, or the
    vehicle's estimate, chosen from what arrives); ``close()`` it when done (it closes the link
    too if it owns it). ``notes`` says which message it renders from, :meth:`why_no_frame`
    what it is waiting for."""

    stamps_vehicle_clock = True  # Frame.t_capture_s is on the vehicle's clock already

    def __init__(self, link, view: BodyCamera, *, rate_hz: float = 15.0,
                 latency_s: float = 0.05, origin: Origin | None = None,
                 timeout_s: float = 10.0, owns_link: bool = False):
        self.link = link
        self.view = view
        self.camera = view.camera_file  # what the pipeline is told
        self.pad = view.pad_file
        self.period_s = 1.0 / rate_hz
        self.latency_s = latency_s
        self.origin = origin
        self.timeout_s = timeout_s
        self.owns_link = owns_link
        self.index = 0
        self.pose_kind: str | None = None  # the message rendered from, once chosen
        self.render_s: float | None = None  # the last frame's render, wall-clock seconds
        self.notes: list[str] = []  # for the console and the log: what it renders from
        self._seen: set[str] = set()
        self._first_pose_s: float | None = None  # vehicle time of the first pose message
        self._last_item_s = time.monotonic()
        self._next_capture_s: float | None = None
        self._pending: TruePose | None = None  # poll(): captured, not yet delivered
        self._origin_asked_s: float | None = None
        self._warm = False
        self.preparing = False  # warm_up() is running
        self._sub = link.subscribe(*truth_messages.POSE_KINDS, maxlen=500)
        # SIM_STATE has no time field: ATTITUDE at the same rate dates each one.
        # ATTITUDE first: a simulator sending in the order asked dates each SIM_STATE by the
        # ATTITUDE of the same tick. PX4 sends HIL_STATE_QUATERNION on any link when asked.
        link.request_message_interval("ATTITUDE", TRUTH_RATE_HZ)
        link.request_message_interval("SIM_STATE", TRUTH_RATE_HZ)
        link.request_message_interval("HIL_STATE_QUATERNION", TRUTH_RATE_HZ)

    def __iter__(self):
        return self

    def __next__(self) -> Frame:
        return self.next_frame()

    def close(self) -> None:
        self.link.unsubscribe(self._sub)
        if self.owns_link:
            self.link.close()

    # --- which pose ---

    def _accept(self, item) -> bool:
        """Whether ``item`` is of the kind rendered from, choosing it: the simulator's truth as
        soon as it comes; the vehicle's estimate only after ESTIMATE_AFTER_S without truth."""
        msg = item.msg
        if not truth_messages.usable(msg):
            return False
        kind = msg.get_type()
        t = item.vehicle_time_s or 0.0
        if self._first_pose_s is None:
            self._first_pose_s = t
        self._seen.add(kind)
        best = next(k for k in truth_messages.POSE_KINDS if k in self._seen)
        if best in truth_messages.ESTIMATE_KINDS and t - self._first_pose_s < ESTIMATE_AFTER_S:
            return False
        if best != self.pose_kind:
            self.pose_kind = best
            self.notes.append(f"sim camera: rendering from {truth_messages.DESCRIPTIONS[best]}")
        return kind == best

    def _origin_now(self) -> Origin | None:
        """GPS_GLOBAL_ORIGIN, asked for once a second (vehicle time) until it comes."""
        if self.origin is None:
            got = self.link.last("GPS_GLOBAL_ORIGIN")
            if got is not None:
                self.origin = origin_from(got.msg)
            else:
                now = self.link.telemetry().vehicle_time_s or 0.0
                if self._origin_asked_s is None or now >= self._origin_asked_s + 1.0:
                    self._origin_asked_s = now
                    self.link.request_message("GPS_GLOBAL_ORIGIN")
        return self.origin

    def _pose_of(self, item) -> TruePose | None:
        msg, kind = item.msg, item.msg.get_type()
        if kind in truth_messages.GLOBAL_KINDS:
            origin = self._origin_now()
            if origin is None:
                return None
            if kind == "SIM_STATE":
                if item.vehicle_time_s is None:
                    return None
                return truth_messages.from_sim_state(msg, origin, item.vehicle_time_s)
            return truth_messages.from_hil_state_quaternion(msg, origin)
        if kind == "ODOMETRY":
            return truth_messages.from_odometry(msg)
        att = self.link.telemetry_store.attitude_at(msg.time_boot_ms * 1e-3, vehicle_clock=True,
                                                    max_gap_s=0.1)
        return None if att is None else truth_messages.from_local_position(msg, att)

    def _take(self, item) -> TruePose | None:
        """The pose in ``item`` if it is the next capture's (at or after the camera's next
        capture time on its own grid), else ``None``."""
        self._last_item_s = time.monotonic()
        if not self._accept(item):
            return None
        pose = self._pose_of(item)
        if pose is None:
            return None
        if self._next_capture_s is None:  # the first frame: the first pose from now on
            self._next_capture_s = self.link.telemetry().vehicle_time_s
        start = -math.inf if self._next_capture_s is None else self._next_capture_s
        return pose if pose.time_boot_s + 1e-6 >= start else None

    def why_no_frame(self) -> str:
        """What the camera is waiting for, in words (for "no frame" errors and status lines)."""
        spec = self.link.spec
        if self.preparing:
            return "the sim camera is still preparing its renderer (its lens table, once)"
        if not self._seen:
            return (f"no SIM_STATE, HIL_STATE_QUATERNION, ODOMETRY or LOCAL_POSITION_NED from "
                    f"{spec}: the simulator sends no state to render from")
        if self.pose_kind is None:
            return (f"waiting {ESTIMATE_AFTER_S:g} s for SIM_STATE or HIL_STATE_QUATERNION "
                    "before rendering from the vehicle's estimate")
        if self.pose_kind in truth_messages.GLOBAL_KINDS and self.origin is None:
            return (f"no EKF origin yet (GPS_GLOBAL_ORIGIN, to place {self.pose_kind}'s "
                    "position): ArduPilot SITL sets it ~20 s after it boots")
        silent = time.monotonic() - self._last_item_s
        if silent > 1.0:
            return f"no {self.pose_kind} from {spec} for {silent:.0f} s: the simulator is silent"
        return "the camera is silent"

    @property
    def waiting_for_origin(self) -> bool:
        return self.pose_kind in truth_messages.GLOBAL_KINDS and self.origin is None

    # --- frames ---

    def _next_pose(self) -> TruePose:
        """Blocks for the next capture's pose; the EKF origin as long as it takes (the caller
        times that: vl land's preflight), a silent simulator ``timeout_s``."""
        while True:
            item = self._sub.get(timeout_s=0.1)
            if item is None:
                if self._sub.closed:
                    raise StopIteration
                if time.monotonic() - self._last_item_s > self.timeout_s:
                    raise VlError(f"sim camera: {self.why_no_frame()}")
                continue
            pose = self._take(item)
            if pose is not None:
                return pose

    def _wait_vehicle_time(self, t_s: float) -> None:
        deadline = time.monotonic() + self.timeout_s
        while (self.link.telemetry().vehicle_time_s or 0.0) + 1e-6 < t_s:
            if time.monotonic() > deadline or self._sub.closed:
                return
            time.sleep(0.002)

    def _render(self, truth: TruePose):
        t0 = time.perf_counter()
        out = self.view.render(truth)
        self.render_s = time.perf_counter() - t0
        return out

    def warm_up(self) -> None:
        """One render before the first frame: the renderer's one-time set-up (its lens table:
        seconds at full resolution on a busy machine) must not count as camera latency."""
        if self._warm:
            return
        self.preparing = True
        try:
            p = self.view.placement
            above = np.array([p.origin_ned_m[0], p.origin_ned_m[1], p.origin_ned_m[2] - 2.0])
            self.view.render(TruePose(0.0, above, np.eye(3), np.zeros(3), np.zeros(3)))
        finally:
            self._warm, self.preparing = True, False

    def next_frame(self) -> Frame:
        """The next frame, rendered while the camera's latency passes (as a camera exposes and
        reads out while time goes on): for a thread of its own on the wall clock."""
        self.warm_up()
        truth = self._next_pose()
        image, shown = self._render(truth)
        self._wait_vehicle_time(truth.time_boot_s + self.latency_s)
        now = self.link.telemetry().vehicle_time_s or truth.time_boot_s
        return self._deliver(truth, image, shown, now)

    def poll(self) -> Frame | None:
        """The next frame if the vehicle clock has reached its delivery time, else ``None``;
        never waits (for a lockstep, where rendering takes no simulated time)."""
        while self._pending is None:
            item = self._sub.get(timeout_s=0)
            if item is None:
                return None
            self._pending = self._take(item)
        truth = self._pending
        now = self.link.telemetry().vehicle_time_s or 0.0
        if now + 1e-6 < truth.time_boot_s + self.latency_s:
            return None
        self._pending = None
        image, shown = self._render(truth)
        return self._deliver(truth, image, shown, now)

    def _deliver(self, truth: TruePose, image, shown, now: float) -> Frame:
        t_capture = truth.time_boot_s
        pad = self.view.placement_at(t_capture)
        # The next capture on the camera's own grid; frames it could not keep up with are skipped.
        nxt = t_capture + self.period_s
        if nxt < now:
            nxt += math.ceil((now - nxt) / self.period_s) * self.period_s
        self._next_capture_s = nxt
        frame = Frame(image, t_capture, self.index, truth={
            **shown.as_dict(), "t_vehicle_s": t_capture, "p_ned_m": truth.p_ned_m,
            "v_ned_mps": truth.v_ned_mps, "R_ned_body": truth.R_ned_body,
            "omega_body_radps": truth.omega_body_radps,
            "pad_ned_m": pad.origin_ned_m, "pad_yaw_deg": pad.yaw_deg,
            "pad_R_ned_pad": pad.R_ned_pad,
            "pad_v_ned_mps": getattr(pad, "v_ned_mps", np.zeros(3)),
            "pose_source": self.pose_kind, "render_s": self.render_s,
        })
        self.index += 1
        return frame


def sim_camera_from_scenario(link, scenario, *, camera: CameraModel | None = None,
                             owns_link: bool = False, timeout_s: float = 10.0,
                             draw: bool = True) -> SimCamera:
    """The camera a scenario describes (its ``camera`` and ``pad`` sections); ``draw``: see
    :class:`BodyCamera`."""
    from vlcli.pad.resolve import resolve_pad
    from vlcli.sim.pad_motion import from_scenario

    c = scenario.camera
    camera = camera if camera is not None else scenario_camera(scenario)
    p = scenario.pad
    placement = PadPlacement(p.north_m, p.east_m, scenario.vehicle.gear_height_m, p.yaw_deg)
    mount = CameraMount(c.roll_deg, c.pitch_deg, c.yaw_deg, c.forward_m, c.right_m, c.down_m)
    effects = scenario_effects(scenario)
    pad = resolve_pad(p.name)
    world = {}
    if scenario.real_world.enabled:
        world = real_world(scenario, camera, pad)
        effects = effects.with_(**world.pop("effects"))
    view = BodyCamera(camera, world.pop("pad", pad), placement, mount, exposure_s=c.exposure_s,
                      oversample=c.oversample, effects=effects,
                      seed=np.random.SeedSequence([scenario.seed, 1]).generate_state(1)[0],
                      draw=draw, pad_motion=from_scenario(scenario, pad), **world)
    return SimCamera(link, view, rate_hz=c.rate_hz, latency_s=c.latency_s, owns_link=owns_link,
                     timeout_s=timeout_s)


def scenario_effects(scenario) -> Effects:
    """The camera section's imperfections (before the real world's, when it is on)."""
    c = scenario.camera
    return (Effects() if c.effects else Effects.none()).with_(
        background=c.floor or c.background, background_seed=scenario.seed,
        exposure=c.exposure_gain,
        **{name: value for name, value in (("noise_sigma", c.noise_sigma),
                                           ("blur_sigma_px", c.blur_sigma_px))
           if not math.isnan(value)})


def real_world(scenario, camera: CameraModel, pad: Pad) -> dict:
    """A scenario's ``real_world`` section as :class:`BodyCamera`'s arguments (and the effects
    under ``"effects"``): the pad as built from the pad file and the scenario's seed, the
    pipeline told the pad file ``vl make-pad`` writes for that print (its ``tolerance_mm``
    from the tiling) and a calibration of ``camera`` from the same seed, the sun's bearing
    turned into the pad frame."""
    from vlcli.synth.as_built import build, printed_pad_file
    from vlcli.synth.calibration_error import calibration_of

    w = scenario.real_world
    built = build(pad, seed=scenario.seed, page=w.pad_page, sheet_sigma_mm=w.pad_joint_mm,
                  sheet_sigma_deg=w.pad_joint_deg, scale_sigma=w.pad_scale,
                  curl_mm=w.pad_curl_mm)
    calibrated = calibration_of(camera, scenario.seed, centre_sigma_px=w.calibration_centre_px,
                                focal_sigma=w.calibration_focal,
                                radial_sigma_px=w.calibration_radial_px)
    if w.rolling_shutter_ms > 0:  # its camera file states the readout, as a user's would
        calibrated = dataclasses.replace(calibrated, metadata={
            **calibrated.metadata, "rolling_shutter_ms": float(w.rolling_shutter_ms)})
    # The pad's top edge (+y) faces compass pad.yaw_deg, +x faces 90 degrees clockwise of it.
    sun_pad_deg = 90.0 - (w.sun_azimuth_deg - scenario.pad.yaw_deg)
    effects = {"rolling_shutter_s": w.rolling_shutter_ms / 1000, "light_level": w.light_level,
               "shadow_depth": w.shadow_depth, "glare_level": w.glare_level,
               "glare_width_deg": w.glare_width_deg, "sun_elevation_deg": w.sun_elevation_deg,
               "sun_azimuth_deg": sun_pad_deg}
    return {"pad": built.pad, "surface": built.height_m if w.pad_curl_mm > 0 else None,
            "auto_exposure": AutoExposure() if w.auto_exposure else None,
            "camera_file": calibrated, "pad_file": printed_pad_file(pad, w.pad_page),
            "effects": effects}


def scenario_camera(scenario) -> CameraModel:
    """The camera model of a scenario's ``camera`` section (its preset, at its image size)."""
    from vlcli.camera.file import load_camera

    c = scenario.camera
    camera = load_camera(c.model)
    if c.width_px and c.height_px:
        camera = camera.scaled(c.width_px, c.height_px)
    return camera
